"""Tests of the ``bigfoot`` command line that do not need the simulator."""

import json
import math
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


def _strict_json(text):
    """json.loads that refuses the non-standard Infinity / NaN tokens."""

    def refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def test_params_json(capsys):
    assert main(["params", "--json"]) == 0
    rows = _strict_json(capsys.readouterr().out)
    want = BigFootParams.describe()
    assert [r["name"] for r in rows] == [r["name"] for r in want]
    for got, row in zip(rows, want, strict=True):
        assert got["profile_note"] is None
        for k, v in row.items():
            assert got[k] == ("inf" if v == math.inf else v), (row["name"], k)
    assert {r["name"] for r in rows} >= {"m_A", "L", "H_B", "k_m", "field_frame"}


def test_params_of_the_prototype_profile(capsys):
    """`bigfoot params --profile prototype` lists that set, and says where each of its
    values that differ from the paper's comes from."""
    assert main(["params", "--profile", "prototype", "--json"]) == 0
    rows = {r["name"]: r for r in _strict_json(capsys.readouterr().out)}
    proto = BigFootParams.profile("prototype")
    assert rows["coil_cutoff_hz"]["value"] == proto.coil_cutoff_hz == 5.0
    assert rows["field_frame"]["value"] == "space"
    assert "5 Hz" in rows["coil_cutoff_hz"]["profile_note"]
    assert rows["L"]["profile_note"] is None and rows["L"]["value"] == proto.L
    assert main(["params", "--profile", "prototype"]) == 0
    out = capsys.readouterr().out
    assert "profile 'prototype'" in out and "coil_cutoff_hz: measured" in out
    assert "(0, inf]" in out
    assert main(["params", "--profile", "lab"]) == 2
    assert "'lab'" in capsys.readouterr().err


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


# ---------------------------------------------------------------------- plug-in sub-commands
PROBE_MODULE = "bigfoot_probe_plugin"
PROBE_SOURCE = """
def add(subparsers):
    p = subparsers.add_parser("probe", help="a probe plug-in")
    p.add_argument("--value", type=int, default=0)
    p.set_defaults(handler=lambda args: args.value)
"""
MISSING_MODULE = "bigfoot_plugin_that_needs_a_missing_module"


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """The installed plug-ins plus ``probe`` (a module on disk) and ``broken`` (fails to import)."""
    from importlib.metadata import EntryPoint

    from bigfoot_gym import cli

    (tmp_path / f"{PROBE_MODULE}.py").write_text(PROBE_SOURCE)
    (tmp_path / f"{MISSING_MODULE}.py").write_text("import torch_is_not_installed_here\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in (PROBE_MODULE, MISSING_MODULE):
        monkeypatch.delitem(sys.modules, name, raising=False)
    installed = cli.entry_points
    extra = [
        EntryPoint("probe", f"{PROBE_MODULE}:add", cli.PLUGIN_GROUP),
        EntryPoint("broken", f"{MISSING_MODULE}:add", cli.PLUGIN_GROUP),
    ]
    monkeypatch.setattr(cli, "entry_points", lambda group: [*installed(group=group), *extra])


def test_evaluate_is_the_agents_plugin():
    from importlib.metadata import entry_points

    from bigfoot_gym.cli import PLUGIN_GROUP

    eps = {ep.name: ep.value for ep in entry_points(group=PLUGIN_GROUP)}
    assert eps["evaluate"] == "bigfoot_agents.evaluate:add_evaluate_parser"


def test_a_plugin_is_imported_only_for_its_command(plugins, capsys):
    assert main(["params", "--json"]) == 0
    assert PROBE_MODULE not in sys.modules and MISSING_MODULE not in sys.modules
    assert main(["probe", "--value", "7"]) == 7
    assert PROBE_MODULE in sys.modules and MISSING_MODULE not in sys.modules


def test_help_lists_the_plugins_and_the_unavailable_ones(plugins, capsys):
    assert main(["--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "probe a probe plug-in" in out
    assert "evaluate evaluate a baseline or a PPO agent" in out
    assert "broken unavailable" in out and "torch_is_not_installed_here" in out


def test_a_broken_plugin_fails_only_its_own_command(plugins, capsys):
    assert main(["broken", "--env", "BigFoot-Speed-v0"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("bigfoot: error: the broken command could not be loaded")
    assert "ModuleNotFoundError" in err and "torch_is_not_installed_here" in err
    assert main(["params", "--json"]) == 0
    assert main(["evaluate", "--help"]) == 0
    assert main(["no-such-command"]) == 2
    assert "'broken'" in capsys.readouterr().err  # still among the choices


def test_the_core_commands_do_not_import_the_agents():
    code = (
        "import sys; from bigfoot_gym.cli import main; main(['params', '--json']); "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('agents', 'bigfoot_agents')))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "[]"
