"""Cold start: wall time from a fresh interpreter's first import to the first env step.

Runs a subprocess twice: with numba's on-disk cache as it is (warm: the kernels load from
``__pycache__``), and with an empty cache directory (``NUMBA_CACHE_DIR``: every kernel compiles,
as on a fresh install's first run).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

_PROBE = """
import json, time
t0 = time.perf_counter()
import gymnasium as gym
import bigfoot_gym  # noqa: F401
t1 = time.perf_counter()
env = gym.make("BigFoot-Speed-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_step_s": t2 - t1, "total_s": t2 - t0}))
"""


def _probe(env: dict) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, timeout=900
    )
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def run() -> dict:
    """Warm-cache and empty-cache cold starts (the warm one after one run that fills the cache)."""
    env = dict(os.environ)
    _probe(env)  # make sure the default cache is filled
    warm = _probe(env)
    with tempfile.TemporaryDirectory() as tmp:
        cold = _probe({**env, "NUMBA_CACHE_DIR": tmp})
    return {"cached": warm, "empty_cache": cold}


def report(r: dict) -> str:
    """Two lines, with the ratio."""
    c, e = r["cached"], r["empty_cache"]
    return (
        "cold start (fresh interpreter: import, make, reset, first step)\n"
        f"  numba cache present: {c['total_s']:6.2f} s (import {c['import_s']:.2f} s)\n"
        f"  empty numba cache:   {e['total_s']:6.2f} s ({e['total_s'] / c['total_s']:.0f}x: "
        "every kernel compiles)"
    )


if __name__ == "__main__":
    print(report(run()))
