"""Cold start: a fresh interpreter's first ``bigfoot simulate`` and first env step.

Every figure comes from a subprocess, first with an empty numba cache (``NUMBA_CACHE_DIR`` set
to a new temporary directory: every kernel compiles, as on a fresh install's first run), then
with that cache filled (warm: the kernels load). The reference in the same run is numba's own
floor: a fresh interpreter that compiles a one-line kernel with an empty cache.

The empty-cache ``bigfoot simulate`` also records numba's compile events, per jitted function:
how many specialisations compiled, the time inside their compilations (inclusive) and the time
that was not spent compiling a callee (self: typing and lowering the function, then optimising
and emitting the machine code of everything linked into it, callees included). It counts the
compile notice (`bigfoot_gym._compile_notice`) that each run printed: once when cold, never
when warm.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from numba.core import event

from bigfoot_gym import _compile_notice

ROOT = Path(__file__).resolve().parent.parent
#: The goal for ``bigfoot simulate`` (s): empty cache, cache filled.
TARGET_COLD_S = 20.0
TARGET_WARM_S = 2.0


class CompileRecorder(event.Listener):
    """Records numba's compile events: per function, count, inclusive and self time (s)."""

    def __init__(self):
        """An idle recorder; `start` registers it."""
        self._stack: list[list] = []
        self.records: list[tuple[str, float, float]] = []  # (name, inclusive, self)

    def start(self) -> CompileRecorder:
        """Register with numba's ``numba:compile`` events; returns self."""
        event.register("numba:compile", self)
        return self

    def stop(self) -> None:
        """Unregister."""
        event.unregister("numba:compile", self)

    def on_start(self, ev):
        """A compilation begins (nested inside its caller's, if any)."""
        func = getattr(ev.data.get("dispatcher"), "py_func", None)
        name = f"{getattr(func, '__module__', '?')}.{getattr(func, '__qualname__', '?')}"
        self._stack.append([name, time.perf_counter(), 0.0])

    def on_end(self, ev):
        """A compilation ends: its time counts in its caller's callees."""
        name, t0, callees = self._stack.pop()
        inclusive = time.perf_counter() - t0
        if self._stack:
            self._stack[-1][2] += inclusive
        self.records.append((name, inclusive, inclusive - callees))

    def table(self) -> list[dict]:
        """One row per function: name, n (specialisations), self_s, inclusive_s; by self time."""
        rows: dict[str, dict] = {}
        for name, inclusive, own in self.records:
            r = rows.setdefault(name, {"name": name, "n": 0, "self_s": 0.0, "inclusive_s": 0.0})
            r["n"] += 1
            r["self_s"] += own
            r["inclusive_s"] += inclusive
        return sorted(rows.values(), key=lambda r: -r["self_s"])


_SIMULATE_PROBE = """
import contextlib, io, json, sys, time
t0 = time.perf_counter()
from benchmarks.cold_start import CompileRecorder
recorder = CompileRecorder().start()
from bigfoot_gym.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    status = main(sys.argv[1:])
t1 = time.perf_counter()
print(json.dumps({"status": status, "in_process_s": t1 - t0, "kernels": recorder.table()}))
"""

_ENV_PROBE = """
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

_FLOOR_PROBE = """
import json
from numba import njit
@njit
def one(x):
    return x + 1.0
one(1.0)
print(json.dumps({}))
"""


def _probe(code: str, env: dict, argv=()) -> dict:
    """Run ``code`` in a fresh interpreter: its last stdout line (JSON), wall time, notices."""
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-c", code, *argv],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=1800,
    )
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    out = json.loads(r.stdout.strip().splitlines()[-1])
    out["wall_s"] = wall
    out["notices"] = sum(ln.startswith("compiling the simulator") for ln in r.stderr.splitlines())
    return out


def _environment(cache: str) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, _compile_notice.ENV_VAR: "1"}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


def run(argv=("simulate",), warm_repeats: int = 3, env_step: bool = True) -> dict:
    """Empty-cache and warm ``bigfoot <argv>`` (with the compile breakdown) and first env step.

    Args:
        argv: the command line of the run (default: ``bigfoot simulate``).
        warm_repeats: warm runs after the cold one; the best counts.
        env_step: also time a fresh interpreter's first env step (import, make, reset, step).

    Returns:
        ``simulate``: {"empty_cache", "warm"} probe results (``wall_s`` from process start to
        exit, ``kernels`` the breakdown of the empty-cache run); ``floor``: the one-line
        kernel's cold run; ``empty_cache`` and ``cached``: the env-step probes.
    """
    out: dict = {"argv": list(argv)}
    with tempfile.TemporaryDirectory() as tmp:
        out["floor"] = _probe(_FLOOR_PROBE, _environment(tmp))
    with tempfile.TemporaryDirectory() as tmp:
        env = _environment(tmp)
        cold = _probe(_SIMULATE_PROBE, env, argv)
        warm = min(
            (_probe(_SIMULATE_PROBE, env, argv) for _ in range(warm_repeats)),
            key=lambda r: r["wall_s"],
        )
        out["simulate"] = {"empty_cache": cold, "warm": warm}
    if env_step:
        with tempfile.TemporaryDirectory() as tmp:
            env = _environment(tmp)
            out["empty_cache"] = _probe(_ENV_PROBE, env)
            out["cached"] = min(
                (_probe(_ENV_PROBE, env) for _ in range(warm_repeats)), key=lambda r: r["total_s"]
            )
    return out


def _short(name: str) -> str:
    return name.replace("bigfoot_gym._generated.kernels.", "gk.").replace("bigfoot_gym.", "")


def report(r: dict, top: int = 15) -> str:
    """The cold and warm runs with their ratios, the targets, and the top of the breakdown."""
    s = r["simulate"]
    cold, warm, floor = s["empty_cache"], s["warm"], r["floor"]["wall_s"]
    cmd = "bigfoot " + " ".join(r["argv"])
    kernels = cold["kernels"]
    compiling = sum(k["self_s"] for k in kernels)
    ok = {True: "met", False: "NOT met"}
    lines = [
        f"cold start: `{cmd}` in a fresh interpreter (process start to exit)",
        f"  empty numba cache: {cold['wall_s']:6.2f} s ({cold['wall_s'] / floor:.0f}x numba's "
        f"floor, a one-line kernel: {floor:.2f} s; target <= {TARGET_COLD_S:g} s: "
        f"{ok[cold['wall_s'] <= TARGET_COLD_S]})",
        f"  numba cache warm:  {warm['wall_s']:6.2f} s ({cold['wall_s'] / warm['wall_s']:.0f}x "
        f"faster; target <= {TARGET_WARM_S:g} s: {ok[warm['wall_s'] <= TARGET_WARM_S]})",
        f"  compile notice printed: {cold['notices']}x cold, {warm['notices']}x warm",
        f"  compiling: {compiling:.2f} s in {sum(k['n'] for k in kernels)} specialisations of "
        f"{len(kernels)} functions; generated kernels "
        f"{sum(k['self_s'] for k in kernels if '_generated' in k['name']):.2f} s self",
        f"  {'function':44s} {'n':>3s} {'self s':>8s} {'incl. s':>8s}",
    ]
    for k in kernels[:top]:
        lines.append(
            f"  {_short(k['name'])[:44]:44s} {k['n']:3d} {k['self_s']:8.2f} {k['inclusive_s']:8.2f}"
        )
    if "empty_cache" in r:
        c, e = r["cached"], r["empty_cache"]
        lines += [
            "cold start (fresh interpreter: import, make, reset, first env step)",
            f"  numba cache present: {c['total_s']:6.2f} s (import {c['import_s']:.2f} s)",
            f"  empty numba cache:   {e['total_s']:6.2f} s ({e['total_s'] / c['total_s']:.0f}x: "
            "every kernel compiles)",
        ]
    return "\n".join(lines)


def main(argv=None) -> None:
    """Command-line entry: ``python -m benchmarks.cold_start [--no-env-step] [-- ARGS]``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-env-step", action="store_true", help="skip the env-step probes")
    ap.add_argument("--warm-repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    ap.add_argument("args", nargs="*", default=["simulate"], help="the bigfoot command line")
    a = ap.parse_args(argv)
    r = run(tuple(a.args), a.warm_repeats, env_step=not a.no_env_step)
    print(json.dumps(r, indent=1) if a.json else report(r))


if __name__ == "__main__":
    main()
