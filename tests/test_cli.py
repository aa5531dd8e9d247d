"""Tests of the ``bigfoot`` command line that do not need the simulator."""

import json
import subprocess
import sys
import types
from pathlib import Path

import pytest

from bigfoot_gym.cli import main
from bigfoot_gym.model.params import BigFootParams

REPO = Path(__file__).resolve().parents[1]
SIM_CLI = "bigfoot_gym.analysis.walk"


@pytest.fixture
def no_simulator(monkeypatch):
    """Make importing the simulator's command-line module fail."""
    monkeypatch.setitem(sys.modules, SIM_CLI, None)


@pytest.fixture
def fake_simulator(monkeypatch):
    """Replace the simulator's command-line module by a recorder of its calls."""
    fake = types.SimpleNamespace(calls=[], error=None)
    module = types.ModuleType(SIM_CLI)

    def run(args):
        fake.calls.append(args)
        if fake.error is not None:
            raise ValueError(fake.error)
        return 0

    module.run = run
    monkeypatch.setitem(sys.modules, SIM_CLI, module)
    return fake


def test_params_json(capsys):
    assert main(["params", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows == json.loads(json.dumps(BigFootParams.describe()))
    assert {r["name"] for r in rows} >= {"m_A", "L", "H_B", "k_m", "field_frame"}


def test_params_table(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert "H_B" in out and "kg*m^2" in out and "calibrated" in out


def test_params_json_subprocess():
    result = subprocess.run(
        [sys.executable, "-m", "bigfoot_gym", "params", "--json"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert [r["name"] for r in rows] == [r["name"] for r in BigFootParams.describe()]


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--pulse-length", "-1"],
        ["simulate", "--pulse-length=0"],
        ["simulate", "--pulse-area", "0"],
        ["simulate", "--phi-m", "91"],
        ["simulate", "--psi-m", "-181"],
        ["simulate", "--slope", "30.5"],
        ["simulate", "--duration", "0"],
        ["simulate", "--duration", "nan"],
        ["simulate", "--phi-m", "abc"],
        ["simulate", "--scheme", "constant"],
        ["simulate", "--no-such-option"],
        ["calibrate", "--population", "0"],
        ["calibrate", "--budget", "-1"],
        ["calibrate", "--seed", "1.5"],
        ["evaluate", "--env", "BigFoot-Speed-v0", "--policy", "ppo", "--max-slope", "31"],
        ["no-such-command"],
        [],
    ],
)
def test_usage_errors_are_one_line(argv, capsys, no_simulator):
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("bigfoot: error: ")
    assert "Traceback" not in captured.err


def test_argument_types_check_their_ranges():
    import argparse
    import re

    from bigfoot_gym.argtypes import integer, real

    assert integer(1)("3") == 3 and real("deg", low=0.0, high=30.0)("30") == 30.0
    for parse, text, needle in [
        (integer(1), "0", "0 must be >= 1"),
        (integer(0), "x", "'x' is not an integer"),
        (real("ms", positive=True), "0", "0 ms must be > 0"),
        (real("deg", max_abs=90.0), "-91", "-91 deg is outside [-90, 90] deg"),
        (real("deg", low=0.0, high=30.0), "-0.5", "-0.5 deg must be within [0, 30]"),
        (real("s"), "inf", "'inf' is not a finite number (s)"),
    ]:
        with pytest.raises(argparse.ArgumentTypeError, match=re.escape(needle)):
            parse(text)


def test_pulse_length_error_names_option(capsys, no_simulator):
    assert main(["simulate", "--pulse-length", "-1"]) == 2
    assert "--pulse-length" in capsys.readouterr().err


def test_pulse_length_error_subprocess():
    # Validation happens before the simulator is imported, so this needs no simulator.
    result = subprocess.run(
        [sys.executable, "-m", "bigfoot_gym", "simulate", "--pulse-length", "-1"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1, result.stderr
    assert result.stderr.startswith("bigfoot: error: ")
    assert "Traceback" not in result.stderr


def test_simulate_passes_paper_units(fake_simulator):
    assert main(["simulate"]) == 0
    (args,) = fake_simulator.calls
    assert args.scheme == "heel-strike"
    assert (args.phi_m, args.psi_m) == (60.0, 20.0)
    assert (args.pulse_length, args.pulse_area) == (22.5, 10.0)
    assert (args.slope, args.duration, args.json) == (0.0, 10.0, False)
    main(["simulate", "--phi-m", "-45", "--pulse-length", "40", "--slope", "2.5", "--json"])
    args = fake_simulator.calls[-1]
    assert (args.phi_m, args.pulse_length, args.slope, args.json) == (-45.0, 40.0, 2.5, True)


def test_library_value_error_is_one_line(fake_simulator, capsys):
    fake_simulator.error = "BigFootParams.L = 1 m\nis bad"
    assert main(["simulate"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == ["bigfoot: error: BigFootParams.L = 1 m is bad"]


def test_missing_simulator_is_reported(capsys, no_simulator):
    assert main(["simulate"]) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("bigfoot: error: ")


def test_help_and_version(capsys):
    assert main(["--help"]) == 0
    assert "simulate" in capsys.readouterr().out
    assert main(["simulate", "--help"]) == 0
    assert "ms" in capsys.readouterr().out
    assert main(["--version"]) == 0
    assert "0.1.0" in capsys.readouterr().out
