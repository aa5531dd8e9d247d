"""PPO training throughput and the environment's share of it.

Trains SB3's PPO for a fixed number of steps on BigFoot-Speed-v0 (the ``default:`` block of
`agents/hyperparams/ppo.yml`, with ``n_steps`` scaled so that one rollout holds the same number
of samples, and the batch with the number of envs) with

- SB3's ``DummyVecEnv`` over 4 single environments (train.py's default), and
- the batched environment (`BigFootSB3VecEnv`, ``train.py --vectorized``) with 64 robots,
- the same with a looser integrator tolerance (rtol 1e-4, `benchmarks.tolerance`),

and prints steps/s and the share of wall time spent inside the environment (``step_wait`` and
``reset``, timed by a pass-through wrapper).
"""

from __future__ import annotations

import time

from stable_baselines3.common.vec_env import VecEnvWrapper


class EnvTimer(VecEnvWrapper):
    """Accumulates the wall time spent in the wrapped environment."""

    def __init__(self, venv):
        """Wrap ``venv``."""
        super().__init__(venv)
        self.seconds = 0.0

    def reset(self):
        """Reset, timed."""
        t0 = time.perf_counter()
        out = self.venv.reset()
        self.seconds += time.perf_counter() - t0
        return out

    def step_wait(self):
        """Step, timed."""
        t0 = time.perf_counter()
        out = self.venv.step_wait()
        self.seconds += time.perf_counter() - t0
        return out


def _one(kind: str, n_envs: int, samples_per_rollout: int, rollouts: int, solver_opts=None) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    from bigfoot_agents.train import load_hyperparams, make_vec, ppo_kwargs

    torch.set_num_threads(1)
    hp = load_hyperparams("default")  # fixed settings: the benchmark does not follow a task's block
    kw = ppo_kwargs(hp)
    kw["n_steps"] = samples_per_rollout // n_envs
    kw["batch_size"] = min(kw["batch_size"] * (n_envs // 4 or 1), samples_per_rollout)
    env_kwargs = dict(hp.get("env_kwargs") or {})
    if solver_opts:
        env_kwargs["solver_opts"] = solver_opts
    venv = make_vec("BigFoot-Speed-v0", n_envs, 0, env_kwargs, kind, None)
    timer = EnvTimer(venv)
    model = PPO(env=VecNormalize(timer), seed=0, device="cpu", verbose=0, **kw)
    model.set_logger(Logger(folder=None, output_formats=[]))  # no log folder
    steps = samples_per_rollout * rollouts
    t0 = time.perf_counter()
    model.learn(steps)
    wall = time.perf_counter() - t0
    timer.close()
    return {
        "vec_env": kind + (" (rtol 1e-4)" if solver_opts else ""),
        "n_envs": n_envs,
        "batch_size": kw["batch_size"],
        "steps": model.num_timesteps,
        "wall_s": wall,
        "steps_per_s": model.num_timesteps / wall,
        "env_share": timer.seconds / wall,
    }


#: The looser integrator tolerance of the third set-up (see `benchmarks.tolerance`).
LOOSE = {"rtol": 1e-4, "atol": 1e-6, "hmax": 0.05}


def run(samples_per_rollout: int = 4096, rollouts: int = 3) -> list[dict]:
    """The set-ups with the same number of samples per rollout."""
    return [
        _one("dummy", 4, samples_per_rollout, rollouts),
        _one("batched", 64, samples_per_rollout, rollouts),
        _one("batched", 64, samples_per_rollout, rollouts, solver_opts=LOOSE),
    ]


def report(rows: list[dict]) -> str:
    """One line per set-up, with the speed-up over the first."""
    ref = rows[0]["steps_per_s"]
    lines = ["PPO training on BigFoot-Speed-v0 (env share = time inside the environment / wall)"]
    for r in rows:
        lines.append(
            f"  {r['vec_env']:19s} {r['n_envs']:3d} envs, batch {r['batch_size']:4d}: "
            f"{r['steps_per_s']:7.0f} steps/s, env share {100 * r['env_share']:4.1f} % "
            f"({r['steps_per_s'] / ref:.2f}x)"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(run()))
