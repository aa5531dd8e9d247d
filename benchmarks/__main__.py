"""Run every benchmark, print each report, then one summary table: ``python -m benchmarks``.

The results and the machine they ran on are recorded in ``docs/PERFORMANCE.md``.
"""

import dataclasses
import os
import platform

from benchmarks import (
    cold_start,
    core_speed,
    env_speed,
    ppo_speed,
    sweep_speed,
    tolerance,
    vector_speed,
)
from bigfoot_gym import BigFootParams


def main() -> None:
    """Run the suite: the core with both friction laws (reference for the default one), ..."""
    default = BigFootParams()
    core = core_speed.run(params=default)
    print(core_speed.report(core))
    other = "tanh" if default.friction_model == "coulomb" else "coulomb"
    core2 = core_speed.run(
        params=dataclasses.replace(default, friction_model=other), reference=False
    )
    print(core_speed.report(core2))
    env = env_speed.run()
    print(
        env_speed.report(
            env,
            env_speed.random_pulses(),
            env_speed.uniform_random(),
            env_speed.camera(),
            env_speed.profiles(),
            env_speed.uniform_random(episodes=20, profile="prototype"),
        )
    )
    vec = vector_speed.run()
    print(vector_speed.report(vec, vector_speed.compile_times()))
    sweep = sweep_speed.run()
    print(sweep_speed.report(sweep))
    ppo = ppo_speed.run()
    print(ppo_speed.report(ppo))
    tol = tolerance.run()
    print(tolerance.report(tol))
    cold = cold_start.run()
    print(cold_start.report(cold))

    rows = [
        ("core, numba (10 s gait)", f"{core['numba_realtime_x']:.0f}x real time", ""),
        (
            "core, scipy reference",
            f"{core['scipy_realtime_x']:.2f}x real time",
            f"numba {core['speedup_x']:.0f}x faster",
        ),
        (f"core, {other} friction", f"{core2['numba_realtime_x']:.0f}x real time", ""),
        (
            "env step (Speed, heel strike)",
            f"{env['median_step_us']:.0f} us median",
            f"{env['steps_per_s']:.0f} steps/s, {env['realtime_x']:.0f}x real time",
        ),
        ("SyncVectorEnv (64)", f"{vec['sync_steps_per_s']:.0f} steps/s", ""),
        (
            "batched env (64)",
            f"{vec['vector_entry_point_steps_per_s']:.0f} steps/s",
            f"{vec['batched_vs_sync']:.2f}x SyncVectorEnv",
        ),
        ("paper grid, 1 worker", f"{sweep[0]['wall_s']:.1f} s", ""),
        (
            f"paper grid, {sweep[-1]['jobs']} workers",
            f"{sweep[-1]['wall_s']:.1f} s",
            f"{sweep[0]['wall_s'] / sweep[-1]['wall_s']:.2f}x",
        ),
    ]
    for r in ppo:
        rows.append(
            (
                f"PPO, {r['vec_env']} ({r['n_envs']} envs)",
                f"{r['steps_per_s']:.0f} steps/s",
                f"env {100 * r['env_share']:.0f} % of wall time",
            )
        )
    loose = tol[-2]  # rtol 1e-4
    rows.append(
        (
            f"batched env, {loose['setting']}",
            f"{loose['steps_per_s']:.0f} steps/s",
            f"{loose['steps_per_s'] / tol[0]['steps_per_s']:.2f}x the default tolerance",
        )
    )
    sim = cold["simulate"]
    rows.append(
        (
            "bigfoot simulate, empty cache",
            f"{sim['empty_cache']['wall_s']:.1f} s",
            f"target <= {cold_start.TARGET_COLD_S:g} s",
        )
    )
    rows.append(
        (
            "bigfoot simulate, numba cache",
            f"{sim['warm']['wall_s']:.2f} s",
            f"target <= {cold_start.TARGET_WARM_S:g} s",
        )
    )
    rows.append(("cold start, numba cache", f"{cold['cached']['total_s']:.2f} s", "first env step"))
    rows.append(("cold start, empty cache", f"{cold['empty_cache']['total_s']:.1f} s", ""))
    print()
    print(f"summary ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    w = max(len(r[0]) for r in rows)
    for name, value, note in rows:
        print(f"  {name:{w}s}  {value:>22s}  {note}")


if __name__ == "__main__":
    main()
