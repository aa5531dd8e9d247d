"""Poincaré map of the heel-strike gait, its fixed points and Floquet multipliers.

Section (the paper's): φ = 0 with φ̇ < 0, i.e. the stance switch from leg A onto leg B. We take
the state **just after** the impact (standing on B's inner edge). With the heel-strike scheme a
pulse starts exactly there, so the map is autonomous. One return is one stride (two steps).

Section coordinates ξ = (θ1, θ2, ψ, θ̇1, θ̇2, φ̇, ψ̇) (rad, rad/s): the paper's state without φ,
which is 0 on the section. Positions x, y are cyclic and not part of ξ.

With lagging coils (``coil_cutoff_hz`` finite) the coils' field at the section is state as
well: the maps then carry it, as three more components (divided by k_m), and their Jacobians
and multipliers are those of the robot with its coils.

Floquet multipliers are the eigenvalues of the Jacobian of the map at a fixed point; stability
means every |λ| < 1 (we use |λ|, as the paper's algorithm does, not |Re λ|). Two estimates:

* `floquet` — sound: central differences with small absolute per-component perturbations.
* `floquet_paper` — the paper's algorithm as printed: each component scaled by (1 + δ) and
  one-sided differences, for δ from 0.01 to 0.1, the largest multiplier averaged over δ. A
  component that is zero at the fixed point is not perturbed by a relative δ; its column is
  then left at zero and reported in ``unperturbed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.drive import drive
from bigfoot_gym.sim.stepper import Stepper

SECTION_LABELS = ("theta1", "theta2", "psi", "dtheta1", "dtheta2", "dphi", "dpsi")
_SECTION_IDX = (
    core.I_TH1,
    core.I_TH2,
    core.I_PSI,
    core.I_DTH1,
    core.I_DTH2,
    core.I_DPHI,
    core.I_DPSI,
)


def to_section(y: np.ndarray) -> np.ndarray:
    """Section coordinates ξ (7,) of an internal state y (10,) or paper state (8,)."""
    return np.asarray(y, dtype=float)[list(_SECTION_IDX)].copy()


def from_section(xi: np.ndarray) -> np.ndarray:
    """Internal state y (10,) on the section: φ = 0, at the origin."""
    xi = np.asarray(xi, dtype=float).reshape(-1)
    if xi.shape != (7,):
        raise ValueError(f"a section state has 7 components, got {xi.shape[0]}")
    y = np.zeros(core.N_Y)
    y[list(_SECTION_IDX)] = xi
    return y


def _back_on_the_section(event: str, robot) -> bool:
    """The stance switch onto B that closes a stride (φ = 0, rolling onto B)."""
    return event == "impact" and robot.mode == core.MODE_B


@dataclass
class Return:
    """One application of the Poincaré map.

    Attributes:
        xi: the section state after one stride (None if the gait did not return), with the
            coils' field when they lag (`PoincareMap.dim`).
        time: stride duration (s). dx, dy: displacement of the shaft centre over the stride (m).
        steps: stance switches in the stride (2 for a regular stride).
        status: "ok" or why no return came ("fell", "no return", "failed").
    """

    xi: np.ndarray | None
    time: float
    dx: float
    dy: float
    steps: int
    status: str


def lagging(params: BigFootParams) -> bool:
    """Whether the coils lag (``coil_cutoff_hz`` finite): the maps' state then holds them too."""
    return math.isfinite(params.coil_cutoff_hz)


def _coil_part(params: BigFootParams, stepper: Stepper) -> np.ndarray:
    """The coils' field of the map's state: ``stepper.coil`` / k_m (the dimensionless P j)."""
    return stepper.coil / params.k_m


@dataclass
class PoincareMap:
    """The stride-to-stride map ξ_k -> ξ_{k+1} of a heel-strike scheme.

    Args:
        scheme: a schedule that restarts its pulse at every stance switch (``HeelStrike``);
            it is reset and told of a stance switch onto B at t = 0 of every evaluation.
        params: model parameters. slope: β (rad).
        t_max: longest stride (s) before the return counts as lost.
        solver_opts: passed to `Stepper` (rtol, atol, ...).

    With lagging coils (``coil_cutoff_hz`` finite) the coils' field at the section is state
    too, carried from stride to stride: the map's state then has 10 components (`dim`), ξ and
    the coils' field divided by k_m (the dimensionless P j_m in the coils' axes).
    """

    scheme: object
    params: BigFootParams = field(default_factory=BigFootParams)
    slope: float = 0.0
    t_max: float = 2.0
    solver_opts: dict = field(default_factory=lambda: {"rtol": 1e-10, "atol": 1e-12})

    def __post_init__(self):
        """Build the stepper."""
        self._stepper = Stepper(self.params, self.slope, **self.solver_opts)
        self.lag = lagging(self.params)
        #: the map's dimension: ξ (7), and the coils' field (3 more) with lagging coils
        self.dim = 10 if self.lag else 7

    def __call__(self, xi: np.ndarray) -> Return:
        """Integrate one stride from the section state ξ (and the coils' field, `dim`)."""
        st = self._stepper
        x = np.asarray(xi, dtype=float).reshape(-1)
        if x.shape != (self.dim,):
            raise ValueError(
                f"a section state of this map has {self.dim} components, got {x.shape[0]}"
            )
        y0 = from_section(x[:7])
        if not np.all(np.isfinite(x)):
            return Return(None, 0.0, 0.0, 0.0, 0, "failed")
        if not y0[core.I_DPHI] < 0.0:
            raise ValueError("on the section φ̇ must be < 0 (the robot rolls onto leg B)")
        coil = self.params.k_m * x[7:] if self.lag else None
        st.set_state(y0, core.MODE_B, 0.0, coil)
        sched = self.scheme
        sched.reset()
        sched.notify("impact", 0.0, st.y, st.mode)
        log = drive(st, sched, self.t_max, until=_back_on_the_section)
        if log.status == "stopped":
            x, y = -float(st.y[core.I_X]), -float(st.y[core.I_Y])
            xi_new = to_section(st.y)
            if self.lag:
                xi_new = np.concatenate([xi_new, _coil_part(self.params, st)])
            return Return(xi_new, st.t, x, y, log.steps, "ok")
        status = "no return" if log.status == "ok" else log.status
        return Return(None, st.t, 0.0, 0.0, log.steps, status)

    def iterate(self, xi: np.ndarray, n: int) -> list[Return]:
        """Apply the map n times from ξ (stops early when the gait is lost)."""
        out = []
        for _ in range(n):
            r = self(xi)
            out.append(r)
            if r.xi is None:
                break
            xi = r.xi
        return out

    # ---------------------------------------------------------------- derivatives
    def jacobian(self, xi: np.ndarray, delta: float = 1e-6) -> np.ndarray:
        """∂P/∂ξ by central differences (see `_central_jacobian`)."""
        return _central_jacobian(self, xi, delta)


def _central_jacobian(fmap, x: np.ndarray, delta: float) -> np.ndarray:
    """Jacobian of a section map by central differences with absolute steps δ·max(1, |x_n|).

    Raises ArithmeticError where the map is not smooth: a perturbed start does not return, or
    the two perturbations take different numbers of steps (a switching surface lies between).
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    J = np.empty((n, n))
    for k in range(n):
        h = delta * max(1.0, abs(x[k]))
        e = np.zeros(n)
        e[k] = h
        rp, rm = fmap(x + e), fmap(x - e)
        if rp.xi is None or rm.xi is None:
            raise ArithmeticError(f"the map is undefined near the point (component {k})")
        if rp.steps != rm.steps:
            raise ArithmeticError(f"the map is not smooth near the point (component {k})")
        J[:, k] = (rp.xi - rm.xi) / (2.0 * h)
    return J


@dataclass
class FixedPoint:
    """Result of `find_fixed_point`: the point, residual, Jacobian and multipliers."""

    xi: np.ndarray
    residual: float
    iterations: int
    converged: bool
    jacobian: np.ndarray | None = None
    multipliers: np.ndarray | None = None
    stride: Return | None = None

    @property
    def max_multiplier(self) -> float:
        """The largest |λ| (nan if unknown)."""
        if self.multipliers is None:
            return math.nan
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        """Every Floquet multiplier inside the unit circle."""
        return self.max_multiplier < 1.0


def _newton(pmap, x0: np.ndarray, *, tol: float, max_iter: int, delta: float) -> FixedPoint:
    """Newton iteration on P(x) − x = 0 for a map with ``__call__`` and ``jacobian``.

    The step is damped (halved up to 8 times) when it does not reduce the residual. The
    returned Jacobian is that of P at the final point, and ``multipliers`` its eigenvalues.
    """
    x = np.asarray(x0, dtype=float).copy()
    n = len(x)
    r = pmap(x)
    if r.xi is None:
        return FixedPoint(x, math.inf, 0, False, stride=r)
    F = r.xi - x
    res = float(np.max(np.abs(F)))
    it = 0
    while it < max_iter and res > tol:
        it += 1
        J = pmap.jacobian(x, delta)
        try:
            step = np.linalg.solve(J - np.eye(n), -F)
        except np.linalg.LinAlgError:
            break
        lam = 1.0
        for _ in range(9):
            cand = x + lam * step
            rc = pmap(cand)
            if rc.xi is not None:
                Fc = rc.xi - cand
                rc_res = float(np.max(np.abs(Fc)))
                if rc_res < res:
                    x, F, res, r = cand, Fc, rc_res, rc
                    break
            lam *= 0.5
        else:
            break
    J = pmap.jacobian(x, delta)
    return FixedPoint(x, res, it, res <= tol, J, np.linalg.eigvals(J), r)


def find_fixed_point(
    pmap: PoincareMap,
    xi0: np.ndarray,
    *,
    tol: float = 1e-9,
    max_iter: int = 20,
    delta: float = 1e-6,
) -> FixedPoint:
    """Fixed point of the stride map by Newton's method from ξ0 (see `_newton`)."""
    return _newton(pmap, xi0, tol=tol, max_iter=max_iter, delta=delta)


def floquet(pmap: PoincareMap, xi_star: np.ndarray, delta: float = 1e-6) -> np.ndarray:
    """Floquet multipliers (complex eigenvalues) from the central-difference Jacobian."""
    return np.linalg.eigvals(pmap.jacobian(xi_star, delta))


@dataclass
class PaperFloquet:
    """The paper's estimate: the largest |λ| for each δ and their average."""

    deltas: np.ndarray
    max_multipliers: np.ndarray
    average: float
    unperturbed: tuple[int, ...]


def floquet_paper(
    pmap: PoincareMap, xi_star: np.ndarray, deltas=(0.01, 0.025, 0.05, 0.075, 0.1)
) -> PaperFloquet:
    """The paper's algorithm: S_n(0) -> (1 + δ) S_n(0); A[:, n] = (S* − S(t_f)) / (δ S_n(0)).

    S(t_f) is the return of the perturbed state and S* the fixed point, as printed; the sign
    of the columns does not change the eigenvalues' moduli.
    """
    if getattr(pmap, "lag", False):
        raise ValueError(
            "floquet_paper is the paper's algorithm on its 7-component section: it needs ideal "
            "coils (with lagging ones the map's state holds the coils' field too; use floquet)"
        )
    xi_star = np.asarray(xi_star, dtype=float)
    zero = tuple(int(n) for n in np.nonzero(xi_star == 0.0)[0])
    maxima = []
    for d in deltas:
        A = np.zeros((7, 7))
        for n in range(7):
            if n in zero:
                continue
            pert = xi_star.copy()
            pert[n] = (1.0 + d) * xi_star[n]
            r = pmap(pert)
            if r.xi is None:
                A[:, n] = np.nan
                continue
            A[:, n] = (xi_star - r.xi) / (d * xi_star[n])
        if np.all(np.isfinite(A)):
            maxima.append(float(np.max(np.abs(np.linalg.eigvals(A)))))
        else:
            maxima.append(math.nan)
    m = np.array(maxima)
    return PaperFloquet(np.asarray(deltas, dtype=float), m, float(np.nanmean(m)), zero)


# ------------------------------------------------------------------------------- wave period
@dataclass
class StroboscopicMap:
    """The period map of the constant pulse wave, from one wave period's start to the next.

    The wave does not sense heel strikes, so its flow is not autonomous; adding the wave's
    phase to the section (sampling at phase 0, a rising edge of the A pulse) makes the map
    well defined. State: the paper's 8 components (θ1, θ2, φ, ψ, θ̇1, θ̇2, φ̇, ψ̇); the contact
    state follows from φ (and from φ̇ at φ = 0) as in `simulate`.

    Args:
        scheme: a `ConstantPulseWave` (its ``t0`` is the phase origin).
        params: model parameters.
        slope: β (rad).
        solver_opts: passed to `Stepper`.

    With lagging coils the state has 11 components (`dim`): the paper's 8 and the coils'
    field at phase 0 divided by k_m.
    """

    scheme: object
    params: BigFootParams = field(default_factory=BigFootParams)
    slope: float = 0.0
    solver_opts: dict = field(default_factory=lambda: {"rtol": 1e-10, "atol": 1e-12})

    def __post_init__(self):
        """Build the stepper."""
        self._stepper = Stepper(self.params, self.slope, **self.solver_opts)
        self.lag = lagging(self.params)
        #: the map's dimension: the paper's 8, and the coils' field (3 more) when they lag
        self.dim = 11 if self.lag else 8

    def __call__(self, s: np.ndarray) -> Return:
        """Integrate one wave period from the state s (at phase 0; `dim` components)."""
        st = self._stepper
        s = np.asarray(s, dtype=float).reshape(-1)
        if s.shape != (self.dim,):
            raise ValueError(f"a wave-period state has {self.dim} components, got {s.shape[0]}")
        if not np.all(np.isfinite(s)):
            return Return(None, 0.0, 0.0, 0.0, 0, "failed")
        coil = self.params.k_m * s[8:] if self.lag else None
        st.reset(s[:8], t=self.scheme.t0, coil=coil)
        T = self.scheme.period
        t_end = self.scheme.t0 + T
        log = drive(st, self.scheme, t_end)
        if log.status != "ok":
            return Return(None, st.t - self.scheme.t0, 0.0, 0.0, log.steps, log.status)
        s_new = st.state
        if self.lag:
            s_new = np.concatenate([s_new, _coil_part(self.params, st)])
        return Return(s_new, T, st.x, st.lateral, log.steps, "ok")

    def jacobian(self, s: np.ndarray, delta: float = 1e-6) -> np.ndarray:
        """∂P/∂s by central differences (see `_central_jacobian`)."""
        return _central_jacobian(self, s, delta)


def find_periodic_state(
    smap: StroboscopicMap,
    s0: np.ndarray,
    *,
    tol: float = 1e-9,
    max_iter: int = 20,
    delta: float = 1e-6,
) -> FixedPoint:
    """Periodic state of the wave-period map by Newton's method from s0 (see `_newton`)."""
    return _newton(smap, s0, tol=tol, max_iter=max_iter, delta=delta)
