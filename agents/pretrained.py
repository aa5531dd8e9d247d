"""Export a training run folder as the committed pretrained agent of its task.

``python -m bigfoot_agents.pretrained RUN_DIR`` copies what ``bigfoot evaluate --policy ppo`` loads
(``model.zip``, ``vecnormalize.pkl``, ``config.yml``) into ``agents/pretrained/<env-id>/``, with
the run's ``command.txt``, ``summary.json`` and evaluation history, draws its learning curve
(``learning_curve.png``) and writes ``RECORD.md``: the command, seed, timesteps, wall time,
steps/s and the final deterministic evaluation.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from bigfoot_agents.ppo import PRETRAINED_DIR
from bigfoot_agents.runs import (
    COMMAND_FILE,
    CONFIG_FILE,
    MODEL_FILE,
    SUMMARY_FILE,
    VECNORMALIZE_FILE,
)
from bigfoot_agents.train import final_eval_headline

#: Files copied from the run folder (the first three are required).
FILES = (
    MODEL_FILE,
    VECNORMALIZE_FILE,
    CONFIG_FILE,
    COMMAND_FILE,
    SUMMARY_FILE,
    "evaluations.csv",
)


def export(run_dir: str | Path, dest_root: str | Path = PRETRAINED_DIR) -> Path:
    """Copy a run folder's agent into ``dest_root/<env-id>/``; returns that folder."""
    from bigfoot_agents.plots import learning_curve

    run = Path(run_dir)
    summary_path = run / SUMMARY_FILE
    if not summary_path.is_file():
        raise ValueError(f"{run} has no summary.json: not a finished run folder of train.py")
    for name in FILES[:3]:
        if not (run / name).is_file():
            raise ValueError(f"{run} has no {name}")
    summary = json.loads(summary_path.read_text())
    env_id = summary["env_id"]
    dest = Path(dest_root) / env_id
    dest.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        if (run / name).is_file():
            shutil.copyfile(run / name, dest / name)
    learning_curve(run, dest / "learning_curve.png")
    (dest / "RECORD.md").write_text(record(summary, (run / COMMAND_FILE).read_text().strip()))
    return dest


def record(summary: dict, command: str) -> str:
    """The Markdown record of how an agent was trained."""
    fe = summary.get("final_eval") or {}
    lines = [
        f"# Pretrained PPO agent: {summary['env_id']}",
        "",
        "Trained with:",
        "",
        "```sh",
        command,
        "```",
        "",
        "| | |",
        "|---|---|",
        f"| seed | {summary['seed']} |",
        f"| timesteps | {summary['total_timesteps']} |",
        f"| envs | {summary['n_envs']} ({summary['vec_env']}) |",
        f"| wall time | {summary['wall_time_s']:.0f} s |",
        f"| steps/s (training, 2 CPU cores) | {summary['steps_per_s']:.0f} |",
    ]
    if fe:
        lines.append(
            f"| final deterministic evaluation ({fe.get('episodes')} episodes) | return "
            f"{fe.get('mean_reward', float('nan')):.1f} ± {fe.get('std_reward', 0.0):.1f}"
            + final_eval_headline(fe)
            + " |"
        )
    lines += [
        "",
        "`config.yml` holds the resolved hyperparameters and the environment arguments the agent "
        "acts through (its action ranges); `bigfoot evaluate --env "
        f"{summary['env_id']} --policy ppo` loads it with `vecnormalize.pkl`, leaving out the "
        "arguments that only set the training conditions (`TRAINING_CONDITIONS` in "
        "`agents/ppo.py`: slope range, curriculum, reset noise, randomization), so that it "
        "is evaluated on the task as registered, like every baseline.",
        "",
        "![learning curve](learning_curve.png)",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m bigfoot_agents.pretrained RUN_DIR [--dest DIR]``."""
    p = argparse.ArgumentParser(prog="python -m bigfoot_agents.pretrained", description=__doc__)
    p.add_argument("run_dir", help="a finished train.py run folder")
    p.add_argument("--dest", default=str(PRETRAINED_DIR), help="root of the pretrained agents")
    args = p.parse_args(argv)
    try:
        dest = export(args.run_dir, args.dest)
    except ValueError as err:
        print(f"bigfoot_agents.pretrained: error: {err}", file=sys.stderr)
        return 2
    print(f"exported to {dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
