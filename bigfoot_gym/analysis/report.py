"""The Markdown report of the reproduction study: every finding stated as numbers.

Written by `bigfoot reproduce` from the study's data; nothing in it is typed by hand, so a rerun
after a model change rewrites it consistently.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from bigfoot_gym.actuation.paper import PHI_M, PHI_M_DEG, PSI_M_DEG, REFERENCE_MS, SCHEMES, T_OFF_MS

#: The field direction of the paper's sweeps and experiments, as the report states it.
_FIELD = f"φ_m = {PHI_M_DEG:g}°, ψ_m = {PSI_M_DEG:g}°"


def _f(x, spec: str = ".2f", none: str = "–") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return none
    return format(x, spec)


def _walking(pt: dict) -> bool:
    return pt["status"] == "ok" and pt["steps"] >= 2 and pt["velocity_mm_s"] > 0.0


def _targets(study: dict) -> list[str]:
    t = study["targets"]
    walks = ", ".join(f"{k} ms: {'walks' if v else 'does not walk'}" for k, v in t["walks"].items())
    slope = _f(t["max_slope_deg"], ".1f")
    return [
        "## Calibration targets beside the model",
        "",
        "Protocol: every value continues from a 22.5 ms heel-strike gait walked from rest "
        f"({study['config']['warmup_s']:g} s), measured over {study['config']['duration_s']:g} s "
        "(see `bigfoot_gym/analysis/calibrate.py`).",
        "",
        "| target | paper | model |",
        "|---|---|---|",
        f"| 1. heel strike 22.5/10 ms, flat: velocity (mm/s) | ≈ 50 | {_f(t['velocity_mm_s'])} |",
        f"| 1. heel strike 22.5/10 ms, flat: stride (mm) | ≈ 8 | {_f(t['stride_mm'])} |",
        f"| 2. heel strike 40/10 ms: maximum slope (deg) | ≈ 4.5 | {slope} |",
        f"| 3. heel strike walks at 5, 22.5, 40 ms (flat) | yes | {walks} |",
        "",
        f"Largest roll angle in these runs: {_f(t['max_roll_deg'], '.1f')}°. Targets met within "
        "the calibration's tolerances (±20 % on velocity and stride, ±1° on slope): "
        + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in t["met"].items())
        + ".",
        "",
    ] + _robustness(study)


def _robustness(study: dict) -> list[str]:
    """The calibration's ±10 % robustness test, when the defaults come from that calibration."""
    import json

    from bigfoot_gym.model.params import CALIBRATION_FILE

    try:
        record = json.loads(CALIBRATION_FILE.read_text())
    except (OSError, ValueError):
        return []
    rob = record.get("robustness")
    if rob is None or any(study["params"].get(k) != v for k, v in record["parameters"].items()):
        return ["The defaults were not written by `bigfoot calibrate`; no robustness record.", ""]
    lines = [
        f"Robustness (from `bigfoot calibrate`, seed {record['settings']['seed']}, "
        f"{record['settings']['budget']} evaluations): each free parameter moved by "
        f"±{100 * rob['step']:.0f} % one at a time; {100 * rob['fraction_missed']:.0f} % of "
        "those runs miss at least one target:",
        "",
    ]
    for row in rob["rows"]:
        if row.get("valid") and not all(row["met"].values()):
            missed = ", ".join(k for k, v in row["met"].items() if not v)
            lines.append(f"- {row['parameter']} {100 * row['change']:+.0f} %: misses {missed}")
    return lines + [""]


def _grid(study: dict) -> list[str]:
    lines = [
        "## The grid: gait patterns, maximum slopes, Floquet multipliers",
        "",
        f"{_FIELD}, t_off = {T_OFF_MS:g} ms (constant pulse wave), "
        f"{study['config']['slope_step_deg']:g}° slope ladder, "
        f"{study['config']['duration_s']:g} s per rung. Heel-strike ladders continue from a "
        f"{REFERENCE_MS[0]:g} ms gait; constant-pulse-wave ladders start from rest. Floquet "
        "multiplier: the largest |λ| of the Jacobian of the section map at the rung's fixed "
        "point (sound estimate); for heel strike also the paper's procedure (average over "
        "δ = 0.01 … 0.1 of the largest multiplier), which the gait maps show.",
        "",
        "| scheme | P_L (ms) | P_Area (ms) | max slope (deg) | stop | flat: gait | flat: velocity "
        "(mm/s) | flat: stride (mm) | flat: max \\|λ\\| | flat: paper avg |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in study["grid"]:
        p0 = r["points"][0] if r["points"] else None
        lines.append(
            f"| {r['scheme']} | {r['pulse_length_ms']:g} | {r['pulse_area_ms']:g} | "
            f"{_f(r['max_slope_deg'], '.1f')} | {r['stop_reason']} | "
            + (
                f"{p0['gait']} | {_f(p0['velocity_mm_s'], '.1f')} | {_f(p0['stride_mm'])} | "
                f"{_f(p0['max_floquet'], '.3f')} | {_f(p0.get('paper_floquet'), '.3f')} |"
                if p0
                else "– | – | – | – | – |"
            )
        )
    lines.append("")
    for scheme in SCHEMES:
        rows = [r for r in study["grid"] if r["scheme"] == scheme]
        if not rows:
            continue
        walk0 = [r for r in rows if r["points"] and _walking(r["points"][0])]
        slopes = [(r["max_slope_deg"], r) for r in rows if r["max_slope_deg"] is not None]
        pts = [(p, r) for r in rows for p in r["points"] if _walking(p)]
        lines.append(
            f"**{scheme}**: walks forward on flat ground at {len(walk0)} of {len(rows)} settings."
        )
        if slopes:
            ms, best = max(slopes, key=lambda s: s[0])
            lines.append(
                f" Steepest slope {ms:.1f}° at P_L {best['pulse_length_ms']:g} ms, P_Area "
                f"{best['pulse_area_ms']:g} ms."
            )
        if pts:
            p, r = max(pts, key=lambda pr: pr[0]["velocity_mm_s"])
            lines.append(
                f" Fastest gait {p['velocity_mm_s']:.1f} mm/s (stride {p['stride_mm']:.2f} mm) at "
                f"{r['pulse_length_ms']:g}/{r['pulse_area_ms']:g} ms on {p['slope_deg']:g}°."
            )
            classes: dict[str, int] = {}
            for p, _ in pts:
                classes[p["gait"]] = classes.get(p["gait"], 0) + 1
            lines.append(
                " Walking rungs by gait class: "
                + ", ".join(f"{k} {v}" for k, v in sorted(classes.items(), key=lambda kv: -kv[1]))
                + "."
            )
            mf = [p["max_floquet"] for p, _ in pts if p["max_floquet"] is not None]
            if mf:
                stable = sum(m < 1.0 for m in mf)
                lines.append(
                    f" Largest multiplier at {len(mf)} rungs with a fixed point: "
                    f"{min(mf):.3f} – {max(mf):.3f} ({stable} stable)."
                )
        lines.append("")
        lines.append("")
    return lines


def _return_map(study: dict) -> list[str]:
    rm = study["return_map"]
    lines = ["## Poincaré return map", ""]
    if not rm.get("found"):
        return lines + [f"No return map drawn: {rm['why']}.", ""]
    lines.append(
        f"{rm['scheme']} {rm['pulse_length_ms']:g}/{rm['pulse_area_ms']:g} ms on "
        f"{rm['slope_deg']:g}° ({rm['why']}; classified {rm['grid_gait']} over the grid's "
        f"{study['config']['duration_s']:g} s rung), re-run for {rm['duration_s']:g} s from the "
        f"same continuation state: {rm['returns']} returns, classified **{rm['gait']}** "
        f"({rm['gait_detail']})."
    )
    return lines + [""]


def _regimes(study: dict) -> list[str]:
    lines = [
        "## Impact and impulsive regimes",
        "",
        "State change across each pulse over the plotted window (mean over pulses): |Δφ| and "
        "|Δφ̇| relative to the run's largest |φ̇|; duty = share of time the field is on.",
        "",
        "| case | status | steps | step period (ms) | pulses | mean \\|Δφ\\| (deg) | "
        "mean \\|Δφ̇\\|/max\\|φ̇\\| | duty |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, c in study["regimes"].items():
        pc = c["pulse_change"] or {}
        lines.append(
            f"| {label} | {c['status']} | {c['steps']} | {_f(c['step_period_ms'], '.1f')} | "
            f"{pc.get('pulses', 0)} | {_f(pc.get('mean_abs_dphi_deg'))} | "
            f"{_f(pc.get('mean_rel_dphidot'), '.3f')} | {_f(pc.get('duty'), '.2f')} |"
        )
    return lines + [""]


def _lift_line(study: dict) -> str:
    """The static lift condition K·P_m·sin φ_m versus m g L at the experimental P_m."""
    p = study["params"]
    P_m = study["experiments"]["inputs"]["P_m"]
    torque = p["k_m"] * P_m * math.sin(PHI_M)
    weight = (p["m_A"] + p["m_B"] + p["m_C"]) * p["g"] * p["L"]
    verdict = "below" if torque < weight else "above"
    return (
        f"Static lift condition at P_m = {P_m:g}: K·P_m·sin φ_m = {torque:.3g} N·m is {verdict} "
        f"m g L = {weight:.3g} N·m, the torque needed to lift a foot from rest."
    )


def _experiments(study: dict) -> list[str]:
    ex = study["experiments"]
    inp = ex["inputs"]
    lad = ex["slope_ladder"]
    lines = [
        "## The experiment protocols, simulated",
        "",
        f"Constant pulse wave at the experimental inputs: {_FIELD}, P_m = "
        f"{inp['P_m']:g}, P_L = {inp['pulse_length_ms']:g} ms, t_off = {inp['t_off_ms']:g} ms, "
        f"from rest. Slope ladder: maximum slope {_f(lad['max_slope_deg'], '.1f')}° "
        f"({lad['stop_reason']}).",
        "",
        _lift_line(study),
        "",
        "| slope (deg) | status | steps | stride (mm) | velocity (mm/s) |",
        "|---|---|---|---|---|",
    ]
    for p in lad["points"]:
        lines.append(
            f"| {p['slope_deg']:g} | {p['status']} | {p['steps']} | {_f(p['stride_mm'])} | "
            f"{_f(p['velocity_mm_s'], '.1f')} |"
        )
    lines += [
        "",
        "Flat ground, the pulse duration raised in 10 % steps (same P_m and t_off, each run "
        "continuing from the previous one); input frequency = 1 / (2 P_L + 2 t_off):",
        "",
        "| P_L (ms) | frequency (Hz) | status | steps | stride (mm) | velocity (mm/s) |",
        "|---|---|---|---|---|---|",
    ]
    for r in ex["frequency"]:
        lines.append(
            f"| {r['pulse_length_ms']:.1f} | {r['frequency_hz']:.2f} | {r['status']} | "
            f"{r['steps']} | {_f(r['stride_mm'])} | {_f(r['velocity_mm_s'], '.1f')} |"
        )
    return lines + [""]


def write(study: dict, figures: list[Path], path: Path) -> Path:
    """Write the report to ``path``; figure links are relative to it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    quick = (
        " (quick settings: a reduced grid and short runs, not the study)" if study["quick"] else ""
    )
    wall = study["wall"]
    profile = study["config"].get("profile", "paper")
    if profile == "paper":
        source = "the package's default parameters (`bigfoot params`)"
    else:
        source = (
            f"the parameters of the {profile!r} profile (`bigfoot params --profile {profile}`), "
            "not the paper's"
        )
    lines = [
        "# Reproduction of the paper's simulation study" + quick,
        "",
        f"Written by `bigfoot reproduce` from its own runs of the model with {source}. "
        "Units: ms, degrees, mm, mm/s. Wall time on "
        f"{study['jobs']} worker processes: targets {wall['targets_s']:.0f} s, grid "
        f"{wall['grid_s']:.0f} s ({len(study['grid']) - wall.get('grid_resumed', 0)} of "
        f"{len(study['grid'])} ladders run, the rest resumed from grid.jsonl), the rest "
        f"{wall['rest_s']:.0f} s.",
        "",
    ]
    lines += _targets(study) + _grid(study) + _return_map(study) + _regimes(study)
    lines += _experiments(study)
    lines += ["## Figures", ""]
    for f in figures:
        rel = os.path.relpath(f, path.parent)
        lines += [f"![{f.stem}]({rel})", ""]
    path.write_text("\n".join(lines))
    return path
