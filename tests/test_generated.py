"""The generated kernels are up to date and equal the sympy expressions they came from."""

from __future__ import annotations

import re

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from bigfoot_gym._generated import kernels as gk  # noqa: E402
from bigfoot_gym.derivation import codegen  # noqa: E402
from bigfoot_gym.derivation import model as sym  # noqa: E402
from bigfoot_gym.model.params import PARAM_NAMES, BigFootParams  # noqa: E402


def test_generated_code_is_not_stale():
    """The hash in the generated file's header matches the derivation sources."""
    text = codegen.GENERATED.read_text()
    m = re.search(r"^# source-hash: ([0-9a-f]{64})$", text, re.M)
    assert m, "generated file has no source-hash header"
    assert m.group(1) == codegen.source_hash(), (
        "bigfoot_gym/_generated/kernels.py is stale: run `python -m bigfoot_gym.derivation`"
    )
    assert gk.SOURCE_HASH == codegen.source_hash()
    assert text.startswith("# DO NOT EDIT")


@pytest.fixture(scope="module")
def derivation():
    return sym.derive()


@pytest.fixture(scope="module")
def specs(derivation):
    return codegen.kernel_specs(derivation)


def _args(spec, rng, p):
    q = np.concatenate([rng.uniform(-1.2, 1.2, 4), rng.uniform(-0.01, 0.01, 3)])
    qd = np.concatenate([rng.uniform(-3, 3, 4), rng.uniform(-0.01, 0.01, 3)])
    beta = rng.uniform(-0.3, 0.3)
    b = rng.uniform(-1e-5, 1e-5, 3)
    values = {"q": q, "qd": qd, "p": p, "beta": beta, "b": b}
    scalars = {"phi": q[2], "psi": q[3], "bx": b[0], "by": b[1], "bz": b[2]}
    return [values[a] if a in values else scalars[a] for a in spec.args], values


def _subs_symbols(values):
    out = {}
    for i, n in enumerate(codegen.Q_NAMES):
        out[sp.Symbol(n, real=True)] = values["q"][i]
    for i, n in enumerate(codegen.QD_NAMES):
        out[sp.Symbol(n, real=True)] = values["qd"][i]
    return out


def test_every_kernel_equals_lambdify(specs):
    """Each numba kernel equals `sympy.lambdify` of its expression at random points."""
    rng = np.random.default_rng(0)
    params = BigFootParams()
    p = params.to_array()
    psyms = [sym.P[n] for n in PARAM_NAMES]
    qsyms = list(sym.Q)
    qdsyms = list(sym.QD)
    assert len(specs) >= 20
    for spec in specs:
        f = sp.lambdify(
            [qsyms, qdsyms, psyms, sym.beta, [sym.bx, sym.by, sym.bz]],
            spec.expr,
            modules="numpy",
            cse=True,
        )
        kernel = getattr(gk, spec.name)
        for _ in range(3):
            args, values = _args(spec, rng, p)
            expected = np.asarray(
                f(values["q"], values["qd"], p[: len(PARAM_NAMES)], values["beta"], values["b"]),
                dtype=float,
            )
            if spec.kind == "scalar":
                got = np.array([[kernel(*args)]])
            elif spec.kind == "tuple":
                got = np.array(kernel(*args), dtype=float).reshape(spec.expr.shape)
            else:
                got = np.empty(spec.expr.shape)
                kernel(*args, got.reshape(-1) if spec.expr.cols == 1 else got)
            scale = np.max(np.abs(expected)) + 1e-300
            np.testing.assert_allclose(
                got, expected.reshape(got.shape), rtol=1e-9, atol=1e-12 * scale, err_msg=spec.name
            )


def test_fused_dynamics_equal_the_projected_equations():
    """dyn_s = (Bᵀ M B)⁻¹ Bᵀ (Q − h − M Ḃu), evaluated from the array kernels."""
    rng = np.random.default_rng(1)
    p = BigFootParams().to_array()
    for k, state in enumerate((*sym.STATE_NAMES, "ds")):
        for _ in range(5):
            q, u4, Q4, beta, B, bu, qd, A, f = _projected(state, rng, p)
            ud = np.linalg.solve(A, f)
            qdd = B @ ud + bu
            r = gk.dyn(k, *q[:4], *u4, p, beta, *Q4)
            assert r[0] == 1.0
            np.testing.assert_allclose(r[1:5], qdd[:4], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(r[5:8], qd[4:7], rtol=1e-9, atol=1e-15)
            np.testing.assert_allclose(r[8:11], qdd[4:7], rtol=1e-9, atol=1e-12)


def _projected(state, rng, p):
    """A random point of a contact state and its projected system, from the array kernels."""
    q = np.concatenate([rng.uniform(-1, 1, 4), np.zeros(3)])
    if state == "ds":
        q[2] = 0.0
    u4 = rng.uniform(-3, 3, 4)
    Q4 = rng.uniform(-1e-6, 1e-6, 4)
    beta = rng.uniform(-0.2, 0.2)
    M = np.empty((7, 7))
    gk.mass_matrix(q, p, M)
    if state == "ds":
        B = np.empty((7, 2))
        gk.ds_map(q, p, B)
        qd = B @ u4[:2]
        bu = np.empty(7)
        gk.ds_bias(q, qd, p, bu)
    else:
        V = np.empty((3, 4))
        getattr(gk, f"stance_map_{state}")(q, p, V)
        B = np.vstack([np.eye(4), V])
        qd = B @ u4
        bu3 = np.empty(3)
        getattr(gk, f"stance_bias_{state}")(q, qd, p, bu3)
        bu = np.concatenate([np.zeros(4), bu3])
    h = np.empty(7)
    gk.bias(q, qd, p, beta, h)
    Q = np.concatenate([Q4, np.zeros(3)])
    A = B.T @ M @ B
    f = B.T @ (Q - h - M @ bu)
    return q, u4, Q4, beta, B, bu, qd, A, f


def test_fused_system_equals_the_projected_equations():
    """sys_s returns Bᵀ M B (upper triangle), Bᵀ (Q − h − M Ḃu), and B, Ḃu, q̇ for X, Y, Z."""
    rng = np.random.default_rng(2)
    p = BigFootParams().to_array()
    upper = [(a, c) for a in range(4) for c in range(a, 4)]
    for k, state in enumerate(sym.STATE_NAMES):
        for _ in range(5):
            q, u4, Q4, beta, B, bu, qd, A, f = _projected(state, rng, p)
            r = np.array(gk.sys(k, *q[:4], *u4, p, beta, *Q4))
            np.testing.assert_allclose(r[:10], [A[a, c] for a, c in upper], rtol=1e-9, atol=1e-15)
            np.testing.assert_allclose(r[10:14], f, rtol=1e-9, atol=1e-12)
            rows = np.hstack([bu[4:, None], B[4:]]).ravel()
            np.testing.assert_allclose(r[14:29], rows, rtol=1e-9, atol=1e-15)
            np.testing.assert_allclose(r[29:32], qd[4:], rtol=1e-9, atol=1e-15)


def test_mass_bias_equals_the_array_kernels():
    """mass_bias gives the entries of mass_matrix and bias (which ignores Ẋ, Ẏ, Ż) from the
    angles, the sines and cosines of φ and ψ, and the angular rates."""
    rng = np.random.default_rng(3)
    p = BigFootParams().to_array()
    names = [n for n, _ in codegen._mass_bias_names(sym.derive())]
    for _ in range(5):
        q = np.concatenate([rng.uniform(-1.2, 1.2, 4), np.zeros(3)])
        qd = np.concatenate([rng.uniform(-3, 3, 4), rng.uniform(-0.01, 0.01, 3)])
        beta = rng.uniform(-0.3, 0.3)
        M = np.empty((7, 7))
        h = np.empty(7)
        gk.mass_matrix(q, p, M)
        gk.bias(q, qd, p, beta, h)
        trig = (np.cos(q[2]), np.sin(q[2]), np.cos(q[3]), np.sin(q[3]))
        got = gk.mass_bias(q[0], q[1], *trig, *qd[:4], p, beta)
        expected = [M[int(n[2]), int(n[4])] if n.startswith("M_") else h[int(n[2])] for n in names]
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-15)
        assert all(
            M[i, j] == 0.0 for i in range(7) for j in range(i, 7) if f"M_{i}_{j}" not in names
        )


@pytest.mark.slow
def test_regeneration_reproduces_the_file(tmp_path):
    """`python -m bigfoot_gym.derivation` writes exactly the committed file (same sympy)."""
    text = codegen.GENERATED.read_text()
    m = re.search(r"^# sympy: (\S+)$", text, re.M)
    if m is None or m.group(1) != sp.__version__:
        pytest.skip("generated with another sympy version")
    out = tmp_path / "kernels.py"
    assert codegen.generate(out) == text
