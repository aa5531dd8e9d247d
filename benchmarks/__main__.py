"""Run every benchmark and print one table: ``python -m benchmarks``."""

import dataclasses

from benchmarks import cold_start, core_speed, env_speed, ppo_speed, sweep_speed, vector_speed
from bigfoot_gym import BigFootParams


def main() -> None:
    """Run the suite: the core with both friction laws (reference for the default one)."""
    default = BigFootParams()
    print(core_speed.report(core_speed.run(params=default)))
    other = "tanh" if default.friction_model == "coulomb" else "coulomb"
    p = dataclasses.replace(default, friction_model=other)
    print(core_speed.report(core_speed.run(params=p, reference=False)))
    print(env_speed.report(env_speed.run()))
    print(vector_speed.report(vector_speed.run(), vector_speed.compile_times()))
    print(sweep_speed.report(sweep_speed.run()))
    print(ppo_speed.report(ppo_speed.run()))
    print(cold_start.report(cold_start.run()))


if __name__ == "__main__":
    main()
