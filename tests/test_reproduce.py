import json
import subprocess
import sys

import pytest

from bigfoot_gym.analysis import reproduce as rp


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "bigfoot_gym",
            "reproduce",
            "--quick",
            "--out",
            str(out),
            "--jobs",
            "2",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


def test_quick_run_writes_figures_data_and_report(quick_run):
    out, summary = quick_run
    assert summary["report"] == str(out / "REPRODUCTION.md")
    for f in summary["figures"]:
        with open(f, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    names = {p.rsplit("/", 1)[-1] for p in summary["figures"]}
    assert {
        "gait_map_heel-strike.png",
        "max_slope.png",
        "velocity_stride.png",
        "regimes.png",
        "experiments.png",
    } <= names
    study = json.loads((out / "study.json").read_text())
    assert study["quick"] is True
    assert len(study["grid"]) == 2 * len(rp.QUICK.pulse_lengths_ms) * len(rp.QUICK.pulse_areas_ms)
    assert set(study["regimes"]) == {
        "heel-strike 5 ms (impact regime)",
        "heel-strike 40 ms (impulsive regime)",
        "constant-pulse-wave 22.5 ms (impulsive regime)",
    }


def test_report_states_the_study_numbers(quick_run):
    out, _ = quick_run
    study = json.loads((out / "study.json").read_text())
    text = (out / "REPRODUCTION.md").read_text()
    t = study["targets"]
    assert f"| {t['velocity_mm_s']:.2f} |" in text
    assert f"| {t['stride_mm']:.2f} |" in text
    for row in study["grid"]:
        ms = row["max_slope_deg"]
        cell = "–" if ms is None else f"{ms:.1f}"
        assert (
            f"| {row['scheme']} | {row['pulse_length_ms']:g} | {row['pulse_area_ms']:g} | {cell} |"
            in text
        )
    for r in study["experiments"]["frequency"]:
        assert f"| {r['pulse_length_ms']:.1f} | {r['frequency_hz']:.2f} |" in text
    for f in ("max_slope.png", "regimes.png"):
        assert f"]({f})" in text


def test_grid_resumes_from_its_jsonl(quick_run, tmp_path):
    out, _ = quick_run
    lines = (out / "grid.jsonl").read_text().splitlines()
    (tmp_path / "grid.jsonl").write_text(lines[0] + "\n" + '{"cut short')
    rows, resumed = rp.run_grid(rp.QUICK, tmp_path, jobs=1, quiet=True)
    assert resumed == 1
    first = json.loads(lines[0])
    assert first.pop("code") == rp.code_hash()
    assert first in rows  # taken from the file, not rerun
    again = {json.dumps(r, sort_keys=True) for r in rows}
    ref = [json.loads(x) for x in lines]
    ref = {json.dumps({k: v for k, v in r.items() if k != "code"}, sort_keys=True) for r in ref}
    assert again == ref  # the rerun rows equal the original run's (deterministic)


def test_grid_does_not_resume_rows_of_other_code(quick_run, tmp_path):
    """A row written by another version of the model or the study is run again."""
    out, _ = quick_run
    lines = (out / "grid.jsonl").read_text().splitlines()
    stale = json.loads(lines[0])
    stale["code"] = "0" * 16
    stale["max_slope_deg"] = 1e6  # a result the current code does not give
    (tmp_path / "grid.jsonl").write_text(json.dumps(stale) + "\n")
    rows, resumed = rp.run_grid(rp.QUICK, tmp_path, jobs=1, quiet=True)
    assert resumed == 0
    assert all(r.get("max_slope_deg") != 1e6 for r in rows)
    assert all(
        json.loads(x)["code"] == rp.code_hash()
        for x in (tmp_path / "grid.jsonl").read_text().splitlines()
    )


def test_frequency_protocol_raises_pulse_length_in_ten_percent_steps():
    cfg = rp.StudyConfig()
    pls = rp._frequency_lengths(cfg)
    assert pls[0] == cfg.frequency_start_ms and pls[-1] <= cfg.frequency_stop_ms
    assert pls[-1] * cfg.frequency_ratio > cfg.frequency_stop_ms
    for a, b in zip(pls, pls[1:]):
        assert b / a == pytest.approx(1.1)


def test_grid_tasks_cover_the_paper_grid():
    tasks = rp.grid_tasks(rp.StudyConfig())
    assert len(tasks) == 2 * 3 * 5
    hs = [t for t in tasks if t["scheme"] == "heel-strike"]
    assert all(t["warmup_pulse_length_ms"] == 22.5 and t["paper_floquet"] for t in hs)
    assert {(t["pulse_length_ms"], t["pulse_area_ms"]) for t in hs} == {
        (pl, pa) for pl in (5.0, 22.5, 40.0) for pa in (2.0, 4.0, 6.0, 8.0, 10.0)
    }
    assert all(t["t_off_ms"] == 60.0 and t["step_deg"] == 0.5 for t in tasks)


def test_cli_rejects_bad_jobs():
    r = subprocess.run(
        [sys.executable, "-m", "bigfoot_gym", "reproduce", "--jobs", "0"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stderr.startswith("bigfoot: error:")
