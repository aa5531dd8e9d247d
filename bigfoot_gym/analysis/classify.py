"""Gait classification from the sequence of Poincaré-section returns of one run.

A run crosses the section once per stride (two steps); at the k-th crossing we have the section
state ξ_k = (θ1, θ2, ψ, θ̇1, θ̇2, φ̇, ψ̇) (rad, rad/s; see
:data:`bigfoot_gym.analysis.poincare.SECTION_LABELS`) and the forward position x_k (m).
:func:`classify` turns the sequence and the run's final status into a :class:`GaitClass`. The
tests are applied in this order and the first that applies decides:

1. **Status.** ``"fell"`` → ``fell``; ``"stalled"`` → ``stalled``;
   ``"failed"`` → ``failed``. Only ``"ok"`` goes on. (The inputs are validated before this:
   non-finite or mismatched arrays raise ``ValueError`` whatever the status.)
2. **Transient.** The first ``transient`` returns are discarded (an ``int`` count, or a ``float``
   fraction f in [0, 1): the first ⌊f·n⌋ of n). If fewer than ``min_returns`` remain →
   ``transient``.
3. **Direction.** With m kept returns, if x_{m-1} − x_0 < −``backward_step``·(m − 1), i.e. the
   robot went backwards by more than ``backward_step`` (m) per return on average → ``backward``,
   whatever the periodicity (``period`` holds k if the backward gait is period-k, else 0).
4. **Period-k.** Every kept component c not in ``drop`` gets the scale
   s_c = ``atol`` + ``rtol``·max_j |ξ_j[c]|. The return error at lag k is
   e_k = max_j max_c |ξ_{j+k}[c] − ξ_j[c]| / s_c over all pairs of kept returns. The gait is
   period-k for the smallest k in 1..``k_max`` with e_k ≤ 1; a lag k is only tested when the kept
   returns cover at least two full periods (m ≥ 2k). If no k ≤ ``k_max`` passes but some could
   not be tested for lack of returns → ``transient``.
5. **Long period.** If the kept returns repeat within tolerance at a longer lag, the smallest
   such q (k_max < q ≤ m/2, e_q ≤ 1) is found. With q < :data:`MIN_CURVE_POINTS` →
   ``non-periodic`` (a long period; the detail names q). Otherwise the q distinct returns
   z_0..z_{q−1} go to the invariant-curve test below in place of the whole sequence: a curve
   only some tens of tolerances across comes back within tolerance after a few hundred returns,
   and a long periodic orbit round a closed curve (a resonant torus) is, at this resolution, a
   torus.
6. **Invariant curve.** Without a repeat, fewer than :data:`MIN_CURVE_POINTS` kept returns →
   ``transient``. Otherwise :func:`invariant_curve_test` decides between ``quasi-periodic`` and
   ``non-periodic``. An orbit on a closed invariant curve is carried round it by an
   orientation-preserving circle map, which keeps the cyclic order of the orbit's points; a
   chaotic orbit scrambles that order, and a chaotic band is not a curve. In tolerance units
   (z_j[c] = ξ_j[c] / s_c) the kept returns are projected onto their two leading principal axes
   (about their centroid) and ranked by angle round the centroid (ties by index), which gives
   ranks r_j in 0..m−1. The returns lie on a closed invariant curve when all of

   a. **plane:** the RMS of the second principal coordinate exceeds 1 (one tolerance): the
      points are not on a line or at a point;
   b. **order:** at least :data:`ORDER_FRACTION` of the rank steps s_j = (r_{j+1} − r_j) mod m
      lie within :data:`ORDER_SLACK` (cyclically) of the most common step. For any orbit of a
      circle homeomorphism with irrational rotation number ρ the steps take just the two
      values ⌊mρ⌋ and ⌊mρ⌋ + 1; the slack lets neighbours swap under noise or where the
      projection folds slightly;
   c. **curve:** the closed polygon through all kept returns in angle order is at most
      :data:`POLYGON_RATIO` times as long (Euclidean, in z) as the one through the first half
      of them. On a curve the polygon's length converges as points are added; through a band
      of positive width (or a spiral into a focus) it grows with the number of points.

   hold. If they fail for the whole sequence, the q interleaved sub-sequences z_i, z_{i+q}, ...
   (i < q) are tested in turn for q = 2..``k_max`` while each has :data:`MIN_CURVE_POINTS`
   returns: the orbit visits q closed curves in turn (a torus born from a period-q gait) if every
   sub-sequence passes and the curves lie apart, i.e. the smallest distance between points of
   two sub-sequences exceeds the longest polygon edge of any of them. The detail gives the
   rotation number ρ up to orientation (ρ ↔ 1 − ρ) as min(s̄/m, 1 − s̄/m), s̄ the mean rank step.
7. Anything else is ``non-periodic``; the detail says which check failed.

Components in ``drop`` are ignored by every test on ξ (4 to 6): callers drop the heading ψ
(index 2) for turning gaits, whose ψ drifts by a constant amount per stride.

All criteria are deterministic (no random numbers) and need no long record: lag k needs 2k
returns, the curve test :data:`MIN_CURVE_POINTS` per curve. The tolerance is the resolution:
a curve only a few tolerances across cannot be told from a long periodic orbit, nor a weakly
chaotic band thinner than the spacing of the points from a curve.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BACKWARD_STEP",
    "KINDS",
    "MIN_CURVE_POINTS",
    "ORDER_FRACTION",
    "ORDER_SLACK",
    "POLYGON_RATIO",
    "STATUSES",
    "CurveTest",
    "GaitClass",
    "classify",
    "invariant_curve_test",
    "return_map",
]

#: The values of :attr:`GaitClass.kind`.
KINDS: tuple[str, ...] = (
    "period-k",
    "quasi-periodic",
    "non-periodic",
    "backward",
    "fell",
    "stalled",
    "failed",
    "transient",
)
#: The run statuses :func:`classify` accepts.
STATUSES: tuple[str, ...] = ("ok", "fell", "stalled", "failed")

#: Default backward threshold (m per return): mean backward progress beyond it is ``backward``.
BACKWARD_STEP = 1e-4
#: Fewest returns on one closed curve for the invariant-curve test.
MIN_CURVE_POINTS = 32
#: Fewest fraction of rank steps near the most common step for a preserved cyclic order.
ORDER_FRACTION = 0.9
#: Largest cyclic distance (in ranks) of a rank step from the most common one that still counts.
ORDER_SLACK = 2
#: Largest ratio of the polygon lengths through all returns and through the first half of them.
POLYGON_RATIO = 1.15

_STATUS_KIND = {"fell": "fell", "stalled": "stalled", "failed": "failed"}
_STATUS_WHY = {
    "fell": "the robot fell",
    "stalled": "the robot stopped walking",
    "failed": "the simulation failed",
}


@dataclass(frozen=True)
class GaitClass:
    """The class of a gait, as decided by :func:`classify`.

    Attributes:
        kind: one of :data:`KINDS`.
        period: k for ``"period-k"`` (k ≥ 1); for ``"backward"`` the period of the backward gait
            (0 if it has none up to ``k_max``); 0 otherwise.
        detail: the numbers the decision was based on, in words.
    """

    kind: str
    period: int = 0
    detail: str = ""

    def __post_init__(self) -> None:
        """Check that the kind is known and the period fits it."""
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        if isinstance(self.period, bool) or not isinstance(self.period, numbers.Integral):
            raise ValueError(f"period must be an int, got {self.period!r}")
        if self.kind == "period-k" and self.period < 1:
            raise ValueError(f"a period-k gait needs period >= 1, got {self.period}")
        if self.kind == "backward" and self.period < 0:
            raise ValueError(f"period must be >= 0, got {self.period}")
        if self.kind not in ("period-k", "backward") and self.period != 0:
            raise ValueError(f"a {self.kind!r} gait has period 0, got {self.period}")

    @property
    def label(self) -> str:
        """Short name: ``"period-3"`` for a period-3 gait, else the kind (``"quasi-periodic"``)."""
        if self.kind == "period-k":
            return f"period-{self.period}"
        return self.kind


@dataclass(frozen=True)
class CurveTest:
    """Outcome of :func:`invariant_curve_test` on one sequence of returns.

    Attributes:
        passed: all three checks passed.
        spread: RMS of the second principal coordinate (tolerance units; must exceed 1).
        order: fraction of rank steps within :data:`ORDER_SLACK` of the most common step.
        polygon: ratio of the polygon lengths through all points and through the first half.
        rotation: rotation number up to orientation, in [0, 0.5] (nan if not computed).
        edge: longest edge of the polygon through all points (tolerance units; nan if not
            computed).
        reason: the first check that failed ("" if it passed).
    """

    passed: bool
    spread: float
    order: float
    polygon: float
    rotation: float
    edge: float
    reason: str

    def describe(self) -> str:
        """The numbers of the test in words."""
        return (
            f"second-axis RMS {self.spread:.3g} (> 1), cyclic order kept by "
            f"{self.order:.3f} of the steps (>= {ORDER_FRACTION}), polygon ratio "
            f"{self.polygon:.3f} (<= {POLYGON_RATIO}), rotation number {self.rotation:.4f}"
        )


def _as_sections(sections: np.ndarray, name: str = "sections") -> np.ndarray:
    """A finite float array of shape (n, d), d >= 1, or ValueError."""
    a = np.asarray(sections, dtype=float)
    if a.ndim != 2 or a.shape[1] < 1:
        raise ValueError(f"{name} must have shape (n_returns, n_components), got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name} must be finite; return {bad[0]}, component {bad[1]} is not")
    return a


def _check_tolerance(name: str, value: float, positive: bool) -> float:
    """A finite float >= 0 (> 0 if ``positive``), or ValueError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        raise ValueError(f"{name} must be finite and {'>' if positive else '>='} 0, got {value!r}")
    return v


def _check_int(name: str, value: int, low: int) -> int:
    """An int >= low, or ValueError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{name} must be an int >= {low}, got {value!r}")
    return int(value)


def _transient_count(transient: int | float, n: int) -> int:
    """Number of leading returns to discard: an int count or a float fraction in [0, 1)."""
    if isinstance(transient, bool):
        raise ValueError(f"transient must be an int count or a float fraction, got {transient!r}")
    if isinstance(transient, numbers.Integral):
        if transient < 0:
            raise ValueError(f"transient must be >= 0 returns, got {transient}")
        return int(transient)
    if isinstance(transient, numbers.Real):
        f = float(transient)
        if not (0.0 <= f < 1.0):
            raise ValueError(f"a fractional transient must lie in [0, 1), got {transient!r}")
        return math.floor(f * n)
    raise ValueError(f"transient must be an int count or a float fraction, got {transient!r}")


def _return_errors(z: np.ndarray, k_max: int) -> list[float]:
    """e_k = max_j max_c |z_{j+k} − z_j| for k = 1.. while 2k <= len(z) and k <= k_max."""
    m = len(z)
    return [float(np.max(np.abs(z[k:] - z[:-k]))) for k in range(1, min(k_max, m // 2) + 1)]


def _long_period(z: np.ndarray, k_min: int, k_last: int) -> int:
    """Smallest lag k in k_min..min(k_last, len(z)//2) with e_k <= 1 (0 if none).

    Lags whose first pair already differs by more than the tolerance are skipped without
    computing the rest.
    """
    k_last = min(k_last, len(z) // 2)
    if k_min > k_last:
        return 0
    lags = np.arange(k_min, k_last + 1)
    first = np.max(np.abs(z[lags] - z[0]), axis=1)
    for k in lags[first <= 1.0]:
        if np.max(np.abs(z[k:] - z[:-k])) <= 1.0:
            return int(k)
    return 0


def _angle_order(uv: np.ndarray) -> np.ndarray:
    """Indices that sort planar points by their angle around the origin (ties by index)."""
    return np.argsort(np.arctan2(uv[:, 1], uv[:, 0]), kind="stable")


def _closed_polygon_edges(w: np.ndarray) -> np.ndarray:
    """Edge lengths of the closed polygon through the rows of w, in order."""
    return np.linalg.norm(np.diff(w, axis=0, append=w[:1]), axis=1)


def invariant_curve_test(z: np.ndarray) -> CurveTest:
    """Test whether returns lie on a closed invariant curve that the map rotates round.

    The three checks are those of item 6 of the module docstring: the second principal axis
    varies beyond the tolerance, the map keeps the cyclic (angle) order of the points, and the
    polygon through them in angle order does not lengthen as points are added.

    Args:
        z: returns in tolerance units (ξ[c] / s_c), shape (p, d), p >= 4, finite.

    Returns:
        The outcome and its numbers.

    Raises:
        ValueError: if z has the wrong shape, too few rows or non-finite entries.
    """
    z = _as_sections(z, "z")
    p = len(z)
    if p < 4:
        raise ValueError(f"the invariant-curve test needs at least 4 returns, got {p}")
    nan = math.nan
    c = z - z.mean(axis=0)
    # Principal axes: eigenvectors of the (d, d) scatter matrix, largest eigenvalue first.
    eigval, eigvec = np.linalg.eigh(c.T @ c)
    spread = math.sqrt(max(float(eigval[-2]), 0.0) / p) if len(eigval) > 1 else 0.0
    if spread <= 1.0:
        return CurveTest(False, spread, nan, nan, nan, nan, "the returns do not span a plane")
    axes = eigvec[:, [-1, -2]]
    order = _angle_order(c @ axes)
    rank = np.empty(p, dtype=np.int64)
    rank[order] = np.arange(p)
    steps = (rank[1:] - rank[:-1]) % p
    mode = int(np.argmax(np.bincount(steps, minlength=p)))
    off = np.abs(steps - mode)
    kept = float(np.mean(np.minimum(off, p - off) <= ORDER_SLACK))
    mean_step = float(np.mean(steps)) / p
    rotation = min(mean_step, 1.0 - mean_step)
    half = c[: (p + 1) // 2]
    edges = _closed_polygon_edges(c[order])
    length_all = float(np.sum(edges))
    length_half = float(np.sum(_closed_polygon_edges(half[_angle_order(half @ axes)])))
    polygon = length_all / length_half if length_half > 0.0 else math.inf
    reason = ""
    if kept < ORDER_FRACTION:
        reason = "the map does not keep the cyclic order of the returns"
    elif polygon > POLYGON_RATIO:
        reason = "the returns fill a band, not a curve"
    return CurveTest(not reason, spread, kept, polygon, rotation, float(np.max(edges)), reason)


def _min_distance(a: np.ndarray, b: np.ndarray, block: int = 1 << 22) -> float:
    """Smallest Euclidean distance between a row of a and a row of b.

    Computed in row blocks of a, each with at most about ``block`` entries of the distance
    matrix, so the memory stays bounded for long runs.
    """
    b2 = np.einsum("ij,ij->i", b, b)
    rows = max(1, block // max(len(b), 1))
    best = math.inf
    for i in range(0, len(a), rows):
        ai = a[i : i + rows]
        d2 = np.einsum("ij,ij->i", ai, ai)[:, None] + b2[None, :] - 2.0 * (ai @ b.T)
        best = min(best, float(np.min(d2)))
    return math.sqrt(max(best, 0.0))


def _on_closed_curves(z: np.ndarray, k_max: int) -> tuple[bool, str]:
    """Whether returns lie on one closed invariant curve, or on q <= k_max visited in turn.

    Returns:
        ``(True, numbers)`` if they do, else ``(False, the failed check and its numbers)``.
    """
    m = len(z)
    first = invariant_curve_test(z)
    if first.passed:
        return True, f"one closed curve: {first.describe()}"
    for q in range(2, k_max + 1):
        if m // q < MIN_CURVE_POINTS:
            break
        subs = [z[i::q] for i in range(q)]
        tests = []
        for w in subs:
            tests.append(invariant_curve_test(w))
            if not tests[-1].passed:
                break
        if not tests[-1].passed:
            continue
        # Distinct curves: one curve cut into q interleaved sub-sequences would have passed
        # with q = 1, so the q curves must be farther apart than their own longest edges.
        edge = max(t.edge for t in tests)
        gap = min(_min_distance(subs[i], subs[j]) for i in range(q) for j in range(i + 1, q))
        if gap > edge:
            worst = min(tests, key=lambda t: t.order)
            return True, (
                f"{q} closed curves visited in turn, {gap:.3g} apart (> longest edge "
                f"{edge:.3g}): {worst.describe()}"
            )
    return False, f"{first.reason}: {first.describe()}"


def _aperiodic(z: np.ndarray, k_max: int) -> tuple[str, str]:
    """Kind and detail of kept returns with no period <= k_max (items 5 to 7)."""
    m = len(z)
    long = _long_period(z, k_max + 1, m // 2)
    if long:
        repeats = f"returns within tolerance after {long} > k_max = {k_max} returns"
        if long < MIN_CURVE_POINTS:
            return "non-periodic", f"{repeats}: too few distinct points for a curve"
        on_curve, why = _on_closed_curves(z[:long], k_max)
        return ("quasi-periodic" if on_curve else "non-periodic"), f"{repeats}; {why}"
    if m < MIN_CURVE_POINTS:
        return "transient", (
            f"{m} returns are too few for the invariant-curve test (needs {MIN_CURVE_POINTS})"
        )
    on_curve, why = _on_closed_curves(z, k_max)
    return ("quasi-periodic" if on_curve else "non-periodic"), why


def classify(
    sections: np.ndarray,
    x: np.ndarray,
    status: str = "ok",
    *,
    transient: int | float = 0.5,
    k_max: int = 8,
    rtol: float = 1e-4,
    atol: float = 1e-6,
    min_returns: int = 16,
    drop: tuple[int, ...] = (),
    backward_step: float = BACKWARD_STEP,
) -> GaitClass:
    """Classify a gait from its Poincaré-section returns and its final status.

    The criteria, applied in order, are listed in the module docstring.

    Args:
        sections: section states ξ_k, shape (n, d) (d = 7 for Big Foot; rad and rad/s).
        x: forward position at each return (m), shape (n,).
        status: the run's final status, one of :data:`STATUSES`.
        transient: leading returns to discard: an int count (>= 0) or a float fraction in
            [0, 1) of the n returns (⌊f·n⌋ are discarded).
        k_max: largest period tested (>= 1).
        rtol: relative tolerance of the return test (>= 0), times max |ξ[c]| per component.
        atol: absolute tolerance of the return test (> 0), in each component's unit.
        min_returns: fewest kept returns (>= 2) for any verdict but the status ones.
        drop: component indices ignored by every test (e.g. ``(2,)`` drops ψ for turning gaits).
        backward_step: mean backward progress per return (m, >= 0) beyond which the gait is
            ``backward``.

    Returns:
        The gait class; its ``detail`` gives the numbers behind the decision.

    Raises:
        ValueError: on non-finite or wrongly shaped inputs, mismatched lengths, an unknown
            status or an invalid option.
    """
    xi = _as_sections(sections)
    xs = np.asarray(x, dtype=float)
    if xs.ndim != 1:
        raise ValueError(f"x must have shape (n_returns,), got {xs.shape}")
    if len(xs) != len(xi):
        raise ValueError(f"sections has {len(xi)} returns but x has {len(xs)}")
    if not np.all(np.isfinite(xs)):
        raise ValueError(f"x must be finite; return {int(np.argmax(~np.isfinite(xs)))} is not")
    if status not in STATUSES:
        raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
    n, d = xi.shape
    skip = _transient_count(transient, n)
    k_max = _check_int("k_max", k_max, 1)
    min_returns = _check_int("min_returns", min_returns, 2)
    rtol = _check_tolerance("rtol", rtol, positive=False)
    atol = _check_tolerance("atol", atol, positive=True)
    backward_step = _check_tolerance("backward_step", backward_step, positive=False)
    drop = tuple(drop)
    for c in drop:
        if isinstance(c, bool) or not isinstance(c, numbers.Integral) or not 0 <= c < d:
            raise ValueError(f"drop must hold component indices in 0..{d - 1}, got {c!r}")
    keep = [c for c in range(d) if c not in drop]
    if not keep:
        raise ValueError(f"drop={drop} leaves no component to test")

    if status != "ok":
        return GaitClass(_STATUS_KIND[status], 0, f"run status {status!r}: {_STATUS_WHY[status]}")

    y = xi[skip:, keep]
    xk = xs[skip:]
    m = len(y)
    kept = f"{m} of {n} returns kept"
    if m < min_returns:
        return GaitClass("transient", 0, f"{kept}, fewer than min_returns = {min_returns}")

    scale = atol + rtol * np.max(np.abs(y), axis=0)
    z = y / scale
    errors = _return_errors(z, k_max)
    period = next((k for k, e in enumerate(errors, start=1) if e <= 1.0), 0)
    errs = ", ".join(f"e_{k} = {e:.3g}" for k, e in enumerate(errors, start=1))
    if period:
        periodicity = f"period {period} ({errs}; tolerance 1)"
    else:
        periodicity = f"no period <= {len(errors)} ({errs}; tolerance 1)"

    progress = float(xk[-1] - xk[0])
    limit = backward_step * (m - 1)
    if progress < -limit:
        return GaitClass(
            "backward",
            period,
            f"{kept}; net progress {progress:.4g} m < -{limit:.4g} m; {periodicity}",
        )
    if period:
        return GaitClass("period-k", period, f"{kept}; {periodicity}")
    if len(errors) < k_max:
        return GaitClass(
            "transient",
            0,
            f"{kept}; {periodicity}; periods {len(errors) + 1}..{k_max} need {2 * k_max} returns",
        )
    kind, why = _aperiodic(z, k_max)
    return GaitClass(kind, 0, f"{kept}; {periodicity}; {why}")


def return_map(sections: np.ndarray, component: int) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (ξ_k[c], ξ_{k+1}[c]) of successive returns, for plotting a return map.

    Args:
        sections: section states ξ_k, shape (n, d), finite.
        component: the component index c, in 0..d−1 (negative indices are not accepted).

    Returns:
        ``(a, b)``, each of shape (n − 1,): a[k] = ξ_k[c] and b[k] = ξ_{k+1}[c].

    Raises:
        ValueError: on non-finite or wrongly shaped sections or an invalid component.
    """
    xi = _as_sections(sections)
    d = xi.shape[1]
    if isinstance(component, bool) or not isinstance(component, numbers.Integral):
        raise ValueError(f"component must be an int, got {component!r}")
    if not 0 <= component < d:
        raise ValueError(f"component must lie in 0..{d - 1}, got {component}")
    col = xi[:, int(component)]
    return col[:-1].copy(), col[1:].copy()
