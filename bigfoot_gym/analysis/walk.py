"""One walk under one of the paper's schemes, summarised in the paper's units.

This is what ``bigfoot simulate`` runs: simulate for the given duration from rest, then report
the paper's metrics (velocity = distance / duration, stride = distance / steps), the step
period and cost of transport, the gait class of the stride-to-stride returns, and — for the
heel-strike scheme, whose Poincaré map is autonomous — the largest Floquet multiplier of the
fixed point found by Newton's method from the last return.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace

import numpy as np

from bigfoot_gym.actuation.paper import PulseSetting
from bigfoot_gym.actuation.schemes import ConstantPulseWave, HeelStrike, make_scheme
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.analysis.poincare import (
    PoincareMap,
    StroboscopicMap,
    find_fixed_point,
    find_periodic_state,
)
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.simulate import simulate


def section_returns(tr) -> tuple[np.ndarray, np.ndarray]:
    """Post-impact section states ξ_k (k x 7) at every switch onto leg B, and x there (m)."""
    imp = tr.impacts
    k = np.nonzero(imp.mode_after == core.MODE_B)[0]
    xi = np.delete(imp.post[k], 2, axis=1) if len(k) else np.empty((0, 7))
    x = np.interp(imp.t[k], tr.t, tr.x) if len(k) else np.empty(0)
    return xi, x


#: A run whose last stance switch is longer ago than this at its end has stalled (s).
STALL_TIME = 1.0


def stalled(tr) -> bool:
    """No stance switch within the last `STALL_TIME` of the run (or none at all)."""
    if len(tr.impacts) == 0:
        return True
    return float(tr.t[-1] - tr.impacts.t[-1]) > STALL_TIME


def classify_run(tr):
    """Gait class of a trajectory's returns (None if the classifier is unavailable)."""
    try:
        from bigfoot_gym.analysis.classify import classify
    except ImportError:  # pragma: no cover - the classifier ships with the package
        return None
    xi, x = section_returns(tr)
    status = tr.status
    if status == "ok" and stalled(tr):
        status = "stalled"
    if len(xi) == 0:
        return classify(np.empty((0, 7)), np.empty(0), status)
    return classify(xi, x, status)


def coil_at_start(tr, t: float) -> np.ndarray:
    """The coils' field (3,; the coils' axes, N·m) at time t of a run, where a segment starts.

    Every field command of the run records the coils' field at its start
    (`Trajectory.field_segments`); a section (a stance switch, a wave period's start) begins
    one.

    Raises:
        ValueError: no segment starts at t.
    """
    seg = tr.field_segments
    rows = np.nonzero(np.abs(seg[:, 0] - t) <= 1e-12 * max(1.0, abs(t)))[0]
    if not len(rows):
        raise ValueError(f"no field command starts at t = {t!r} s")
    return np.array(seg[rows[0], 5:8], dtype=float)


def heel_strike_floquet(params, scheme: HeelStrike, tr, slope: float):
    """Fixed point and Floquet multipliers of a heel-strike gait, from its last return.

    With lagging coils the start holds the coils' field at that return too (`coil_at_start`).
    None when there is no return or Newton does not converge.
    """
    xi, _ = section_returns(tr)
    if len(xi) == 0:
        return None
    pm = PoincareMap(scheme, params, slope)
    x0 = xi[-1]
    if pm.lag:
        k = np.nonzero(tr.impacts.mode_after == core.MODE_B)[0][-1]
        try:
            c = coil_at_start(tr, tr.impacts.t[k])
        except ValueError:  # the run ended at that switch
            return None
        x0 = np.concatenate([x0, c / params.k_m])
    try:
        fp = find_fixed_point(pm, x0, tol=1e-8)
    except ArithmeticError:
        return None
    return fp if fp.converged else None


def wave_floquet(params, scheme: ConstantPulseWave, tr, slope: float):
    """Periodic state and multipliers of the constant pulse wave's period map.

    Newton starts from the run's last wave-period start (with the coils' field there when
    they lag, `coil_at_start`); None when it does not converge.
    """
    T = scheme.period
    k = np.floor((tr.t[-1] - scheme.t0) / T + 1e-9)
    while k > 0:
        t_k = scheme.t0 + k * T
        hit = np.nonzero(np.abs(tr.t - t_k) < 1e-9)[0]
        if len(hit):
            s0 = tr.state[hit[-1]]
            break
        k -= 1
    else:
        return None
    smap = StroboscopicMap(scheme, params, slope)
    if smap.lag:
        try:
            s0 = np.concatenate([s0, coil_at_start(tr, t_k) / params.k_m])
        except ValueError:  # the run ended at that period's start
            return None
    try:
        fp = find_periodic_state(smap, s0, tol=1e-8)
    except ArithmeticError:
        return None
    return fp if fp.converged else None


def warmup_state(
    params: BigFootParams, setting: PulseSetting, duration: float = 5.0, slope: float = 0.0
):
    """State right after the last stance switch of a heel-strike walk from rest at ``setting``.

    Continuation: the paper's protocol continues each run from the previous gait; starting
    a setting from a running gait (e.g. `bigfoot_gym.actuation.paper.REFERENCE`) instead of
    from rest lets pulses that cannot lift a foot from rest keep a gait going. Returns None if
    that walk took no step.
    """
    tr = simulate(params, make_scheme("heel-strike", setting), t_end=duration, slope=slope)
    return after_last_switch(tr)


def after_last_switch(tr) -> np.ndarray | None:
    """State (10,: 8 dynamic + x, y) right after a trajectory's last stance switch."""
    if len(tr.impacts) == 0:
        return None
    k = len(tr.impacts) - 1
    t = tr.impacts.t[k]
    x, y = float(np.interp(t, tr.t, tr.x)), float(np.interp(t, tr.t, tr.y))
    return np.concatenate([tr.impacts.post[k], [x, y]])


def walk(
    params: BigFootParams,
    scheme_name: str,
    setting: PulseSetting,
    slope: float = 0.0,
    duration: float = 10.0,
    floquet: bool = True,
    initial=None,
) -> dict:
    """Simulate and summarise one walk (SI inputs; the result is in the paper's units).

    ``scheme_name`` is one of `bigfoot_gym.actuation.paper.SCHEMES`, ``initial`` the start
    state (None: upright at rest; see `warmup_state`).
    """
    scheme = make_scheme(scheme_name, setting)
    tr = simulate(params, scheme, t_end=duration, slope=slope, initial=initial)
    m = gait_metrics(tr, duration)
    gait = classify_run(tr)
    fp = None
    if floquet and tr.status == "ok":
        fresh = make_scheme(scheme_name, setting)
        if scheme_name == "heel-strike":
            fp = heel_strike_floquet(params, fresh, tr, slope)
        else:
            fp = wave_floquet(params, fresh, tr, slope)
    out = {
        "status": tr.status,
        "reason": tr.reason,
        **m.as_paper_units(),
        "gait": gait.label if gait is not None else None,
        "gait_detail": gait.detail if gait is not None else None,
        "max_floquet": fp.max_multiplier if fp is not None else None,
        "fixed_point": fp.xi.tolist() if fp is not None else None,
        "final_heading_deg": math.degrees(float(tr.heading[-1])),
        "max_roll_deg": math.degrees(float(np.max(np.abs(tr.state[:, 2])))),
    }
    return out


def setting_from_args(args) -> PulseSetting:
    """The setting of the pulse options of ``simulate`` and ``sweep`` (paper units)."""
    return PulseSetting.from_paper_units(
        {
            "phi_m_deg": args.phi_m,
            "psi_m_deg": args.psi_m,
            "pulse_length_ms": args.pulse_length,
            "pulse_area_ms": args.pulse_area,
            "t_off_ms": args.t_off,
        }
    )


def initial_from_args(args, params: BigFootParams, setting: PulseSetting):
    """The start state asked for by ``--warmup-pulse-length`` (None: from rest)."""
    if getattr(args, "warmup_pulse_length", None) is None:
        return None
    warmup = replace(setting, pulse_length=args.warmup_pulse_length * 1e-3)
    s = warmup_state(params, warmup, duration=args.warmup_duration)
    if s is None:
        raise ValueError(f"the warm-up gait at {args.warmup_pulse_length:g} ms took no step")
    return s


def run(args) -> int:
    """Carry out the parsed ``simulate`` command (paper units in, paper units out)."""
    if args.t_off < 0.0:
        raise ValueError(f"--t-off {args.t_off:g} ms must be >= 0 ms")
    t0 = time.perf_counter()
    profile = getattr(args, "profile", "paper")
    params = BigFootParams.profile(profile)
    setting = setting_from_args(args)
    initial = initial_from_args(args, params, setting)
    summary = walk(
        params,
        args.scheme,
        setting,
        slope=math.radians(args.slope),
        duration=args.duration,
        initial=initial,
    )
    wall = time.perf_counter() - t0
    out = {
        "scheme": args.scheme,
        "phi_m_deg": args.phi_m,
        "psi_m_deg": args.psi_m,
        "pulse_length_ms": args.pulse_length,
        "pulse_area_ms": args.pulse_area,
        "P_m": args.pulse_area / args.pulse_length,
        "t_off_ms": args.t_off if args.scheme == "constant-pulse-wave" else None,
        "slope_deg": args.slope,
        "warmup_pulse_length_ms": args.warmup_pulse_length,
        "profile": profile,
        **summary,
        "wall_s": wall,
    }
    if args.json:
        print(json.dumps(out))
        return 0
    scheme = args.scheme + (f", t_off {args.t_off:g} ms" if out["t_off_ms"] is not None else "")
    print(
        f"{scheme}: phi_m {args.phi_m:g} deg, psi_m {args.psi_m:g} deg, "
        f"P_L {args.pulse_length:g} ms, P_Area {args.pulse_area:g} ms (P_m {out['P_m']:.3g}), "
        f"slope {args.slope:g} deg, {args.duration:g} s, profile {profile}, from "
        + ("rest" if initial is None else f"a {args.warmup_pulse_length:g} ms gait")
    )
    print(f"status {out['status']} ({out['reason']}); gait {out['gait']}")
    print(
        f"velocity {out['velocity_mm_s']:.2f} mm/s, stride {out['stride_mm']:.2f} mm, "
        f"{out['steps']} steps, step period {out['step_period_ms']:.1f} ms, "
        f"lateral drift {out['lateral_mm']:.2f} mm"
    )
    mf = out["max_floquet"]
    print(
        "max Floquet multiplier "
        + (f"{mf:.4f}" if mf is not None else "n/a")
        + f", cost of transport {out['cost_of_transport']:.3g}, max roll "
        f"{out['max_roll_deg']:.1f} deg"
    )
    print(f"wall time {wall:.2f} s")
    return 0
