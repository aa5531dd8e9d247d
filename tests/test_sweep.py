"""The paper's slope protocol (short rungs, to stay fast)."""

from __future__ import annotations

import json
import math

from bigfoot_gym import BigFootParams
from bigfoot_gym.actuation import PulseSetting
from bigfoot_gym.analysis.sweep import slope_ladder
from bigfoot_gym.cli import main

DEG = math.pi / 180
#: The paper's heel-strike setting at 22.5 ms, and the same at 40 ms.
GAIT = PulseSetting(60 * DEG, 20 * DEG, 22.5e-3, 10e-3)
LONG = PulseSetting(60 * DEG, 20 * DEG, 40e-3, 10e-3)


def test_slope_ladder_climbs_and_stops():
    lad = slope_ladder(
        BigFootParams(),
        "heel-strike",
        GAIT,
        step=2.0 * DEG,
        duration=3.0,
        floquet=False,
    )
    slopes = [p.slope for p in lad.points]
    assert slopes[:3] == [0.0, 2.0 * DEG, 4.0 * DEG]
    assert lad.max_slope is not None and lad.max_slope >= 2.0 * DEG
    assert lad.stop_reason  # it stopped for a stated reason
    last = lad.points[-1]
    assert (not last.walks_forward) or lad.stop_reason == "reached max_slope"
    # velocity falls as the slope rises
    v = [p.velocity for p in lad.points if p.walks_forward]
    assert v[0] > v[-1]


def test_no_lift_means_no_max_slope():
    """The 40 ms pulse (P_m = 0.25) cannot lift a foot from rest: no slope is walked."""
    lad = slope_ladder(BigFootParams(), "heel-strike", LONG, duration=1.0, floquet=False)
    assert lad.max_slope is None and "no steps" in lad.stop_reason


def test_sweep_cli_json(capsys):
    assert (
        main(
            [
                "sweep",
                "--pulse-length",
                "22.5",
                "--pulse-area",
                "10",
                "--step",
                "3",
                "--duration",
                "2",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["max_slope_deg"] >= 3.0
    assert {"slope_deg", "gait", "max_floquet", "velocity_mm_s", "stride_mm"} <= set(d["points"][0])
    assert main(["sweep", "--pulse-length", "5"]) == 2


def test_continuation_from_a_running_gait():
    """From the 22.5 ms gait, the 40 ms pulse that cannot start a walk from rest keeps one."""
    from bigfoot_gym.analysis.walk import warmup_state

    s0 = warmup_state(BigFootParams(), GAIT, duration=3.0)
    assert s0 is not None and s0[2] == 0.0
    lad = slope_ladder(
        BigFootParams(),
        "heel-strike",
        LONG,
        duration=3.0,
        floquet=False,
        initial=s0,
        max_slope=0.0,
    )
    assert lad.points[0].walks_forward


def test_grid_runs_in_parallel_and_resumes(tmp_path, capsys):
    out = tmp_path / "grid.jsonl"
    argv = [
        "sweep",
        "--duration",
        "0.5",
        "--max-slope",
        "0.5",
        "--no-floquet",
        "--jobs",
        "2",
        "--out",
        str(out),
        "--json",
    ]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert len(first["grid"]) == 15
    assert {(g["pulse_length_ms"], g["pulse_area_ms"]) for g in first["grid"]} == {
        (pl, pa) for pl in (5.0, 22.5, 40.0) for pa in (2.0, 4.0, 6.0, 8.0, 10.0)
    }
    assert len(out.read_text().splitlines()) == 15
    assert main(argv) == 0  # resumed: nothing is rerun, the same results come back
    second = json.loads(capsys.readouterr().out)
    assert len(out.read_text().splitlines()) == 15
    assert [g["max_slope_deg"] for g in second["grid"]] == [
        g["max_slope_deg"] for g in first["grid"]
    ]
