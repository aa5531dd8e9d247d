"""The model profiles side by side: what the hardware-like profile changes in the paper's gaits.

`compare` runs, for each profile, the three calibration targets under the calibration's own
protocol (`bigfoot_gym.analysis.calibrate.evaluate_targets`), the paper's reference heel-strike
gait from rest, the prototype experiment's constant pulse wave (P_m = 0.33, 300 ms pulses,
60 ms off) from rest, and a heel-strike gait of 100 ms pulses at P_m = 1 (one that 5 Hz coils
drive) with its largest Floquet multiplier; `markdown` writes the table that ``docs/model.md``
shows ("Model profiles"). ``python -m bigfoot_gym.analysis.profiles`` prints it (about a minute).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace

from bigfoot_gym.actuation.paper import (
    EXPERIMENT_P_M,
    EXPERIMENT_PULSE_LENGTH,
    PHI_M,
    PSI_M,
    REFERENCE,
    T_OFF,
    PulseSetting,
)
from bigfoot_gym.actuation.schemes import make_scheme
from bigfoot_gym.analysis.calibrate import evaluate_targets
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.analysis.walk import heel_strike_floquet
from bigfoot_gym.model.params import PROFILE_NAMES, PROFILES, BigFootParams
from bigfoot_gym.sim.simulate import simulate

#: The prototype experiment's pulse wave (SI): field angles, 300 ms pulses at P_m = 0.33.
EXPERIMENT_SETTING = PulseSetting(
    PHI_M, PSI_M, EXPERIMENT_PULSE_LENGTH, EXPERIMENT_P_M * EXPERIMENT_PULSE_LENGTH, T_OFF
)


#: A heel-strike gait that 5 Hz coils can drive: 100 ms pulses at P_m = 1.
LONG_PULSE_SETTING = PulseSetting(PHI_M, PSI_M, 0.1, 0.1)


def _run(
    params: BigFootParams, scheme: str, setting: PulseSetting, duration: float, floquet=False
) -> dict:
    """One run from rest: status, steps and mean speed (mm/s).

    With ``floquet``, also the largest Floquet multiplier of the heel-strike gait it settles
    into (None: no fixed point).
    """
    tr = simulate(params, make_scheme(scheme, setting), t_end=duration)
    m = gait_metrics(tr, duration)
    out = {"status": tr.status, "steps": m.steps, "velocity_mm_s": 1e3 * m.velocity}
    if floquet:
        fp = None
        if tr.status == "ok" and m.steps >= 4:
            fp = heel_strike_floquet(params, make_scheme(scheme, setting), tr, 0.0)
        out["max_floquet"] = None if fp is None else fp.max_multiplier
    return out


def variants(names: tuple[str, ...] = PROFILE_NAMES, single_changes: bool = True) -> dict:
    """The parameter sets to compare: each profile, and the paper's with one change at a time.

    With ``single_changes``, between "paper" and each other profile comes the paper profile with
    each of that profile's differences alone (labelled ``"paper + <field>"``), so that a table
    shows which difference does what.
    """
    out = {}
    for name in names:
        if single_changes and name != "paper":
            for field in PROFILES[name]:
                out[f"paper + {field}"] = BigFootParams.profile(
                    "paper", **{field: PROFILES[name][field][0]}
                )
        out[name] = BigFootParams.profile(name)
    return out


def compare(
    names: tuple[str, ...] = PROFILE_NAMES,
    *,
    single_changes: bool = False,
    warmup: float = 5.0,
    duration: float = 10.0,
    ladder_limit_deg: float = 10.0,
) -> dict[str, dict]:
    """The targets and the reference runs of each profile (paper units).

    Args:
        names: the profiles (`BigFootParams.profile`).
        single_changes: also the paper profile with each difference of the others alone
            (`variants`).
        warmup: the calibration protocol's warm-up walk (s).
        duration: its runs' length (s); the runs from rest last as long.
        ladder_limit_deg: where the target's slope ladder stops (degrees).
    """
    out = {}
    for name, params in variants(names, single_changes).items():
        targets = evaluate_targets(
            params, warmup=warmup, duration=duration, ladder_limit=math.radians(ladder_limit_deg)
        )
        out[name] = {
            "targets": targets.as_paper_units(),
            "reference_from_rest": _run(params, "heel-strike", REFERENCE, duration),
            "experiment_from_rest": _run(
                params, "constant-pulse-wave", EXPERIMENT_SETTING, duration
            ),
            "experiment_22_5": _run(
                params,
                "constant-pulse-wave",
                replace(REFERENCE, t_off=T_OFF),
                duration,
            ),
            "long_pulse": _run(params, "heel-strike", LONG_PULSE_SETTING, duration, floquet=True),
        }
    return out


def _num(x, fmt: str) -> str:
    return "—" if x is None else format(x, fmt)


def markdown(rows: dict[str, dict]) -> str:
    """The comparison as a Markdown table (one column per profile), ending with a newline."""
    names = list(rows)
    head = "| quantity | " + " | ".join(f"`{n}`" for n in names) + " |"
    lines = [head, "|---|" + "---|" * len(names)]

    def row(label, cell):
        lines.append(f"| {label} | " + " | ".join(cell(rows[n]) for n in names) + " |")

    row(
        "target 1: speed, 22.5 ms / P_Area 10 (mm/s)",
        lambda r: _num(r["targets"]["velocity_mm_s"], ".2f"),
    )
    row("target 1: stride (mm)", lambda r: _num(r["targets"]["stride_mm"], ".2f"))
    row(
        "target 2: steepest slope at 40 ms (deg)",
        lambda r: _num(r["targets"]["max_slope_deg"], ".1f"),
    )
    row(
        "target 3: pulse lengths that walk (ms)",
        lambda r: ", ".join(k for k, v in r["targets"]["walks"].items() if v) or "none",
    )

    def run_cell(key):
        def cell(r):
            x = r[key]
            return f"{x['velocity_mm_s']:.2f} ({x['steps']} steps, {x['status']})"

        return cell

    row("heel strike 22.5 ms / P_Area 10 from rest (mm/s)", run_cell("reference_from_rest"))
    row("pulse wave 22.5 ms / P_Area 10, 60 ms off, from rest (mm/s)", run_cell("experiment_22_5"))
    row(
        "experiment: pulse wave 300 ms, P_m 0.33, 60 ms off, from rest (mm/s)",
        run_cell("experiment_from_rest"),
    )
    row("heel strike 100 ms, P_m 1, from rest (mm/s)", run_cell("long_pulse"))
    row(
        "its largest Floquet multiplier",
        lambda r: _num(r["long_pulse"]["max_floquet"], ".3f"),
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Print the comparison of the profiles as Markdown."""
    parser = argparse.ArgumentParser(
        prog="python -m bigfoot_gym.analysis.profiles", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--duration", type=float, default=10.0, help="run length (s)")
    parser.add_argument(
        "--single-changes",
        action="store_true",
        help="also the paper profile with each of the prototype's differences alone",
    )
    args = parser.parse_args(argv)
    rows = compare(duration=args.duration, single_changes=args.single_changes)
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
