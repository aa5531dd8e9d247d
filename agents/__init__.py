"""Policies for the Big Foot environments: baselines, PPO agents and their evaluation.

Installed as ``bigfoot_agents`` (from the folder ``agents/``):

- `bigfoot_agents.policies`: the `Policy` interface and the registry of policies by name
  (``register_policy``, ``make_policy``).
- `bigfoot_agents.baselines`: the paper's fixed schemes by name (``heel-strike[:P_L/P_Area]``,
  ``constant-pulse-wave[:P_L/P_Area]``), ``scripted`` and ``best-constant``.
- `bigfoot_agents.maneuvers`: the paper's open-loop square, circle and figure-8 scripts of the
  steering angle, and the maze run derived from the layout and the measured stride.
- `bigfoot_agents.ppo`: trained PPO agents (``ppo``, ``ppo:PATH``) and the pretrained ones.
- `bigfoot_agents.search`: the documented searches behind the stored choices in
  ``agents/data/`` (``python -m bigfoot_agents.search --grid --env ID``,
  ``python -m bigfoot_agents.search --env ID``).
- `bigfoot_agents.rollouts`: rollouts and the metrics in the paper's units;
  `bigfoot_agents.report`: ``bigfoot evaluate --all`` (RESULTS.md and plots);
  `bigfoot_agents.evaluate`: the ``bigfoot evaluate`` command.
- `bigfoot_agents.train`: PPO training (``python train.py``); `bigfoot_agents.runs`: its run
  folders; `bigfoot_agents.callbacks`, `bigfoot_agents.plots`, `bigfoot_agents.pretrained`.
- `bigfoot_agents.envs`: environment ids, task kinds and ``make_env``.

Importing this package imports nothing heavy; the submodules import Gymnasium on use.
"""
