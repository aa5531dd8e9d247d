import json
import subprocess
import sys

import pytest

from bigfoot_gym.analysis.executor import LocalExecutor, make_executor


def square(x):
    return x * x


def test_local_executor_orders_results_and_matches_inline():
    items = list(range(7))
    assert LocalExecutor(1).map(square, items) == [x * x for x in items]
    assert LocalExecutor(2).map(square, items) == [x * x for x in items]
    seen = sorted(LocalExecutor(2).imap_unordered(square, items))
    assert seen == [(i, i * i) for i in items]


def test_make_executor_errors():
    with pytest.raises(ValueError, match="executor"):
        make_executor("dask")
    with pytest.raises(ValueError, match="address"):
        make_executor("local", address="auto")
    with pytest.raises(ValueError, match="jobs"):
        make_executor("local", jobs=0)


def test_ray_sweep_equals_local_sweep():
    pytest.importorskip("ray")
    # a small grid: both pulse lengths given by the grid, 1 s rungs, two rungs at most
    cmd = ["--pulse-length", "22.5"]
    local = subprocess.run(
        [
            sys.executable,
            "-m",
            "bigfoot_gym",
            "sweep",
            *cmd,
            "--pulse-area",
            "10",
            "--duration",
            "1",
            "--max-slope",
            "0.5",
            "--no-floquet",
            "--json",
            "--jobs",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    ray = subprocess.run(
        [
            sys.executable,
            "-m",
            "bigfoot_gym",
            "sweep",
            *cmd,
            "--pulse-area",
            "10",
            "--duration",
            "1",
            "--max-slope",
            "0.5",
            "--no-floquet",
            "--json",
            "--executor",
            "ray",
            "--jobs",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert local.returncode == 0 and ray.returncode == 0, ray.stderr[-2000:]
    a, b = json.loads(local.stdout), json.loads(ray.stdout)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b


def test_ray_missing_or_bad_address_is_one_line():
    # ray hidden from the command whether or not it is installed
    hide_ray = (
        "import runpy, sys; sys.modules['ray'] = None; "
        "runpy.run_module('bigfoot_gym', run_name='__main__')"
    )
    r = subprocess.run(
        [sys.executable, "-c", hide_ray, "sweep", "--executor", "ray"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "pip install" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
