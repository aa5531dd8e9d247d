"""Policies for the Big Foot environments: baselines, scripted maneuvers and their evaluation.

- `agents.baselines`: the paper's fixed schemes by name (``heel-strike[:P_L/P_Area]``,
  ``constant-pulse-wave[:P_L/P_Area]``), ``best-constant``, and the `Policy` interface
  (Stable-Baselines3's ``predict`` signature, plus the environment keyword arguments a policy
  needs).
- `agents.maneuvers`: the paper's open-loop square, circle and figure-8 scripts of the steering
  angle, and the maze run derived from the layout and the measured stride.
- `agents.search`: the documented searches behind the stored choices in ``agents/data/``
  (``python -m agents.search --grid --env ID``, ``python -m agents.search --env ID``).
- `agents.evaluate`: metrics in the paper's units and ``bigfoot evaluate``.

Importing this package imports nothing heavy; the submodules import Gymnasium on use.
"""
