"""`bigfoot simulate` end to end (paper units) and the walk summary."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from bigfoot_gym import BigFootParams
from bigfoot_gym.actuation import PulseSetting, make_scheme
from bigfoot_gym.analysis.walk import walk
from bigfoot_gym.cli import main


def test_simulate_json_end_to_end():
    out = subprocess.run(
        [sys.executable, "-m", "bigfoot_gym", "simulate", "--duration", "2", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    d = json.loads(out.stdout)
    for key in ("velocity_mm_s", "stride_mm", "steps", "gait", "max_floquet", "status"):
        assert key in d
    assert d["status"] == "ok"
    assert d["velocity_mm_s"] > 20.0
    assert d["stride_mm"] == pytest.approx(d["distance_mm"] / d["steps"])
    assert 0.0 < d["max_floquet"] < 1.0  # the paper's 22.5 ms heel-strike gait is stable


def test_constant_pulse_wave_and_errors(capsys):
    assert (
        main(
            [
                "simulate",
                "--scheme",
                "constant-pulse-wave",
                "--pulse-length",
                "5",
                "--pulse-area",
                "8",  # a setting on which the default model's wave walks (docs/REPRODUCTION.md)
                "--duration",
                "1",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["t_off_ms"] == 60.0 and d["steps"] > 5
    assert 0.0 < d["max_floquet"] < 1.0  # its wave-period map has a stable periodic state
    assert main(["simulate", "--scheme", "constant-pulse-wave", "--t-off", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "t-off" in err and "Traceback" not in err
    assert main(["simulate", "--scheme", "zigzag"]) == 2


def test_walk_summary_and_scheme_names():
    setting = PulseSetting(math.radians(60), math.radians(20), 22.5e-3, 10e-3)
    s = walk(BigFootParams(), "heel-strike", setting, duration=1.0, floquet=False)
    assert s["max_floquet"] is None and s["steps"] >= 5
    with pytest.raises(ValueError, match="scheme"):
        make_scheme("zigzag", PulseSetting(1.0, 0.3, 1e-2, 1e-2))


def test_a_run_that_never_steps_is_stalled(capsys):
    # 40 ms from rest: the pulse is below the static lift threshold, no foot ever lifts
    assert main(["simulate", "--pulse-length", "40", "--duration", "2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["steps"] == 0 and d["status"] == "ok" and d["gait"] == "stalled"


def test_stalled_means_no_switch_in_the_last_second():
    from bigfoot_gym.analysis.walk import STALL_TIME, stalled

    class Impacts:
        def __init__(self, t):
            self.t = np.array(t)

        def __len__(self):
            return len(self.t)

    class Tr:
        def __init__(self, t_end, switches):
            self.t = np.array([0.0, t_end])
            self.impacts = Impacts(switches)

    assert stalled(Tr(5.0, []))
    assert stalled(Tr(5.0, [1.0, 2.0, 5.0 - STALL_TIME - 0.01]))
    assert not stalled(Tr(5.0, [1.0, 2.0, 5.0 - STALL_TIME + 0.01]))
