"""Small dense linear algebra for the kernels (no allocation, no LAPACK call)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def cholesky_factor(A, n):
    """Overwrite the lower triangle of a symmetric n x n A by L with A = L Lᵀ. False if not SPD."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    return True


@njit(cache=True)
def cholesky_apply(L, b, n, x):
    """Solve L Lᵀ x = b with the factor of `cholesky_factor` (x may be b itself)."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def cholesky_solve(A, b, n, x):
    """Solve A x = b for a symmetric positive-definite n x n A (overwrites A). False if not SPD."""
    if not cholesky_factor(A, n):
        return False
    cholesky_apply(A, b, n, x)
    return True


@njit(cache=True)
def gauss_solve(A, b, n, x):
    """Solve A x = b for a general n x n A by elimination with partial pivoting.

    Overwrites A and b. False if A is singular (a pivot of exactly 0 or not finite).
    """
    for j in range(n):
        piv = j
        big = abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > big:
                big = abs(A[i, j])
                piv = i
        if not big > 0.0 or not math.isfinite(big):
            return False
        if piv != j:
            for k in range(n):
                A[j, k], A[piv, k] = A[piv, k], A[j, k]
            b[j], b[piv] = b[piv], b[j]
        for i in range(j + 1, n):
            r = A[i, j] / A[j, j]
            if r != 0.0:
                for k in range(j, n):
                    A[i, k] -= r * A[j, k]
                b[i] -= r * b[j]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    return True
