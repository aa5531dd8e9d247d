"""What looser integrator tolerances buy in speed and cost in fidelity.

The environments take ``solver_opts`` (`bigfoot_gym.sim.core.make_opts`). The default
(rtol 1e-6, atol 1e-8, hmax 5 ms) is the one every result of the project uses. This benchmark
runs looser settings next to it in the same process and prints, per setting:

- the batched env's speed: steps/s of 64 BigFoot-Speed-v0 robots under seeded random actions,
  and the right-hand-side evaluations per step (the machine-independent cost);
- the fidelity of a gait: the mean speed of the paper's heel-strike gaits (22.5/10 and
  5/10 ms) over a 10 s episode, against the default;
- the fidelity of a step: from the same states (reached at the default tolerance), one step
  under a random action, and the median and 99th percentile of the difference of the angles
  (rad) and of the forward position (mm) over 64 robots x 20 steps; and the fraction of those
  steps that end with another event (an impact, a fall, a timeout) than at the default.

``python -m benchmarks.tolerance``
"""

from __future__ import annotations

import time
from dataclasses import replace

import gymnasium as gym
import numpy as np

import bigfoot_gym  # noqa: F401  (registers the environments)
from bigfoot_gym.actuation.paper import REFERENCE
from bigfoot_gym.actuation.schemes import make_scheme
from bigfoot_gym.analysis.metrics import gait_metrics
from bigfoot_gym.envs import _kernels as kernels
from bigfoot_gym.envs.tasks import SpeedEnv
from bigfoot_gym.model.params import BigFootParams
from bigfoot_gym.sim import core
from bigfoot_gym.sim.simulate import simulate
from bigfoot_gym.sim.stepper import TERMINAL_EVENTS, Stepper

SETTINGS = (
    ("default", {}),
    ("rtol 1e-5", {"rtol": 1e-5, "atol": 1e-7, "hmax": 0.05}),
    ("rtol 1e-4", {"rtol": 1e-4, "atol": 1e-6, "hmax": 0.05}),
    ("rtol 1e-3", {"rtol": 1e-3, "atol": 1e-5, "hmax": 0.05}),
)


def _actions(steps: int, n: int, seed: int) -> np.ndarray:
    """Seeded random actions around the middle of the (narrow) training ranges."""
    rng = np.random.default_rng(seed)
    return np.clip(rng.normal(0.0, 0.5, size=(steps, n, 4)), -1.0, 1.0).astype(np.float32)


_RANGES = {"P_m": (0.0, 1.0), "pulse_length": (0.005, 0.045)}  # agents/hyperparams/ppo.yml


def _throughput(opts: dict, n: int = 64, steps: int = 60, seed: int = 0) -> dict:
    venv = gym.make_vec(
        "BigFoot-Speed-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        solver_opts=opts,
        action_ranges=_RANGES,
    )
    acts = _actions(steps + 5, n, seed)
    venv.reset(seed=seed)
    for a in acts[:5]:  # warm-up: kernels loaded
        venv.step(a)
    venv.reset(seed=seed)
    counters = venv.unwrapped._S[:, 3]  # per robot: rhs evaluations, zeroed when it resets
    rhs, wall = 0.0, 0.0
    for a in acts[5:]:
        before = counters.copy()
        t0 = time.perf_counter()
        venv.step(a)
        wall += time.perf_counter() - t0
        rhs += float(np.sum(np.where(counters >= before, counters - before, counters)))
    venv.close()
    return {"steps_per_s": n * steps / wall, "rhs_per_step": rhs / (n * steps)}


def _gait_speed(opts: dict, pulse_length: float, area: float) -> float:
    """Mean speed (mm/s) of the paper's heel-strike gait over 10 s from rest, at ``opts``."""
    setting = replace(REFERENCE, pulse_length=pulse_length, pulse_area=area)
    scheme = make_scheme("heel-strike", setting)
    tr = simulate(BigFootParams(), scheme, t_end=10.0, **opts)
    return 1e3 * gait_metrics(tr, 10.0).velocity


def _one_step_errors(opts: dict, n: int = 64, steps: int = 20, seed: int = 1) -> dict:
    """From the default run's states, one step at ``opts``: the largest differences.

    Two bare steppers run the env's step kernel (`bigfoot_gym.envs._kernels.run_step`); before
    each step the test stepper takes the reference's state (the state vector, mode, time, solver
    memory and the step's carry), so that the differences are those of one step, not of diverged
    runs.
    """
    spec = SpeedEnv(action_ranges=_RANGES)._spec
    ref, test = Stepper(BigFootParams()), Stepper(BigFootParams(), **opts)
    acts = _actions(steps, n, seed).astype(np.float64)
    out_ref, out_test = np.zeros(kernels.N_OUT), np.zeros(kernels.N_OUT)
    d_ang, d_x, other_event = [], [], []
    for i in range(n):
        ref.reset(None)
        carry = kernels.carry_start()
        for k in range(steps):
            test.y, test.y_pre = ref.y.copy(), ref.y_pre.copy()
            test.mode, test.t = ref.mode, ref.t
            test.solver[:] = ref.solver
            carry_test = carry.copy()
            kernels.run_step(ref, spec, acts[k, i], carry, out_ref)
            kernels.run_step(test, spec, acts[k, i], carry_test, out_test)
            d_ang.append(float(np.max(np.abs(ref.y[:4] - test.y[:4]))))
            d_x.append(1e3 * abs(ref.x - test.x))
            event = int(out_ref[kernels.OUT_EVENT])
            other_event.append(event != int(out_test[kernels.OUT_EVENT]))
            if core.EV_NAMES[event] in TERMINAL_EVENTS:
                break
    return {
        "angle_diff_median": float(np.median(d_ang)),
        "angle_diff_p99": float(np.percentile(d_ang, 99)),
        "x_diff_mm_median": float(np.median(d_x)),
        "x_diff_mm_p99": float(np.percentile(d_x, 99)),
        "other_event": float(np.mean(other_event)),
        "one_steps": len(d_x),
    }


def run() -> list[dict]:
    """Every setting; the first is the default."""
    rows = []
    for name, opts in SETTINGS:
        row = {"setting": name, "opts": opts}
        row.update(_throughput(opts))
        row["speed_22_5"] = _gait_speed(opts, 22.5e-3, 10e-3)
        row["speed_5"] = _gait_speed(opts, 5e-3, 10e-3)
        row.update(_one_step_errors(opts))
        rows.append(row)
    return rows


def report(rows: list[dict]) -> str:
    """One line per setting, with ratios against the default."""
    ref = rows[0]
    lines = [
        "integrator tolerance: batched Speed env (64) speed, and fidelity against the default",
        f"  {'setting':10s} {'steps/s':>8s} {'x':>5s} {'rhs/step':>8s}  "
        f"{'HS 22.5/10':>10s} {'HS 5/10':>8s} (mm/s)  one step: |d angle| (rad) and "
        "|d x| (mm) median / 99th percentile, other event",
    ]
    for r in rows:
        lines.append(
            f"  {r['setting']:10s} {r['steps_per_s']:8.0f} "
            f"{r['steps_per_s'] / ref['steps_per_s']:5.2f} {r['rhs_per_step']:8.0f}  "
            f"{r['speed_22_5']:10.3f} {r['speed_5']:8.3f}         "
            f"{r['angle_diff_median']:.0e} / {r['angle_diff_p99']:.0e}  "
            f"{r['x_diff_mm_median']:.0e} / {r['x_diff_mm_p99']:.0e}  "
            f"{100 * r['other_event']:.1f} %"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(run()))
