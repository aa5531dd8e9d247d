"""Train PPO on a Big Foot environment: ``python train.py --env BigFoot-Uphill-v0``.

A thin entry point over `bigfoot_agents.train` (see docs/TRAINING.md and ``python train.py
--help``).
"""

from bigfoot_agents.train import main

if __name__ == "__main__":
    raise SystemExit(main())
