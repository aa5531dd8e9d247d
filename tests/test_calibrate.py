import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from bigfoot_gym.analysis import calibrate as cal
from bigfoot_gym.model.params import CALIBRATION_FILE, DIMENSION_INERTIAS, BigFootParams

QUICK = cal.QUICK_PROTOCOL


def test_free_values_round_trip():
    p = BigFootParams()
    q = cal.with_free(p, cal.free_values(p))
    for name in ("k_m", "c_r1", "c_r2", "c_f1", "L", "H_G", "L_G", "m_A", "m_B"):
        assert getattr(q, name) == pytest.approx(getattr(p, name), rel=1e-12)
    assert q.m_total == pytest.approx(cal.TOTAL_MASS, rel=1e-12)


def test_with_free_scales_inertias_together():
    p = BigFootParams()
    v = cal.free_values(p)
    v["inertia_scale"] = 1.7
    q = cal.with_free(p, v)
    for name, value in DIMENSION_INERTIAS.items():
        assert getattr(q, name) == pytest.approx(1.7 * value, rel=1e-12)


def test_with_free_rejects_implausible_values():
    v = cal.free_values(BigFootParams())
    v["m_leg"] = 0.2e-3  # two legs heavier than the whole robot
    with pytest.raises(ValueError):
        cal.with_free(BigFootParams(), v)


def test_unit_cube_round_trip_and_bounds():
    rng = np.random.default_rng(1)
    for _ in range(5):
        u = rng.uniform(size=len(cal.FREE))
        v = cal._from_unit(u)
        for k, (lo, hi, _) in cal.FREE.items():
            assert lo <= v[k] <= hi
        np.testing.assert_allclose(cal._to_unit(v), u, atol=1e-12)


def _tv(velocity, stride, slope_deg, walks=(True, True, True)):
    return cal.TargetValues(
        velocity,
        stride,
        None if slope_deg is None else math.radians(slope_deg),
        dict(zip(("5", "22.5", "40"), walks)),
        None,
    )


def test_cost_and_met():
    exact = _tv(50e-3, 8e-3, 4.5)
    assert exact.cost == pytest.approx(0.0, abs=1e-12)
    assert all(exact.met().values())
    off = _tv(60e-3, 8e-3, 4.5)
    assert off.cost == pytest.approx(0.04)
    assert off.met()["1_velocity_stride"]  # 20 % is within tolerance
    assert not _tv(61e-3, 8e-3, 4.5).met()["1_velocity_stride"]
    assert not _tv(50e-3, 8e-3, 3.0).met()["2_max_slope"]
    lame = _tv(50e-3, 8e-3, 4.5, walks=(False, True, True))
    assert lame.cost == pytest.approx(cal.WEIGHTS["walk"])
    assert not lame.met()["3_walks_all"]
    dead = _tv(None, None, None, walks=(False, False, False))
    assert dead.cost > lame.cost and not any(dead.met().values())


def test_defaults_come_from_the_calibration_file():
    record = json.loads(CALIBRATION_FILE.read_text())
    p = BigFootParams()
    for name, value in record["parameters"].items():
        assert getattr(p, name) == value
        f = {f.name: f for f in p.__dataclass_fields__.values()}[name]
        assert f.metadata["provenance"] == "calibrated"


def test_evaluate_targets_is_deterministic_and_consistent():
    p = BigFootParams()
    a = cal.evaluate_targets(p, **QUICK)
    b = cal.evaluate_targets(p, **QUICK)
    assert a.as_paper_units() == b.as_paper_units()
    assert a.walks["22.5"]
    assert a.velocity > 0.0 and a.stride > 0.0
    # far too weak a magnet cannot lift a foot: nothing walks
    weak = cal.evaluate_targets(replace(p, k_m=1e-6), **QUICK)
    assert not any(weak.walks.values()) and weak.velocity is None
    assert weak.cost > a.cost


def test_calibrate_small_budget_and_write(tmp_path):
    res = cal.calibrate(budget=2, population=2, seed=3, jobs=1, candidates=1, eval_kwargs=QUICK)
    costs = [h["best_cost"] for h in res.history]
    assert all(b <= a for a, b in zip(costs, costs[1:]))
    rob = res.robustness
    assert len(rob["rows"]) == 2 * len(cal.FREE)
    assert 0.0 <= rob["fraction_missed"] <= 1.0
    start = [c for c in rob["candidates"] if c["is_start"]]
    assert len(start) == 1 and rob["candidates"][0]["score"] <= start[0]["score"]
    path = cal.write_calibration(res, tmp_path / "cal.json")
    record = json.loads(path.read_text())
    q = replace(BigFootParams(), **record["parameters"])
    assert q == res.params()
    assert record["settings"]["seed"] == 3
    assert set(record["residuals"]) == {"velocity_mm_s", "stride_mm", "max_slope_deg", "walks"}


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "bigfoot_gym", *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize(
    "args", [("--budget", "-1"), ("--population", "0"), ("--jobs", "0"), ("--budget", "x")]
)
def test_cli_bad_arguments(args):
    r = _cli("calibrate", *args)
    assert r.returncode == 2
    assert r.stderr.startswith("bigfoot: error:") and len(r.stderr.strip().splitlines()) == 1


def test_cli_quick_json(tmp_path):
    out = tmp_path / "c.json"
    r = _cli("calibrate", "--quick", "--budget", "0", "--jobs", "2", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    rec = json.loads(r.stdout)
    assert rec["written_to"] == str(out) and out.exists()
    assert rec["targets"]["walks"]["22.5"] is True
