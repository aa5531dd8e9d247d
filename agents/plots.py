"""Learning-curve plots of a training run folder (written by `bigfoot_agents.train`).

``python -m bigfoot_agents.plots RUN_DIR [-o curve.png]`` draws, against environment steps, the mean
training return (``progress.csv``: SB3's ``rollout/ep_rew_mean`` over the last 100 episodes) with
the deterministic evaluation return and its spread (``evaluations.csv``), and below it the
task's own measure of training and evaluation episodes where it is logged: the success rate
(Maze), the path completion (path tasks) or the mean forward speed in mm/s. The PNG is
written to ``RUN_DIR/learning_curve.png`` unless ``-o`` says otherwise. Errors print one line
``plots: error: ...`` and exit with status 2.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

PROG = "plots"


class _Parser(argparse.ArgumentParser):
    """Argument parser that raises ValueError instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        """Raise the parse error for `main` to report on one line."""
        raise ValueError(message)


def read_csv(path: str | Path) -> dict[str, list[float]]:
    """A CSV file as columns of floats (empty cells and non-numbers become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for row in rows:
        for k, v in row.items():
            try:
                x = float(v)
            except (TypeError, ValueError):
                x = math.nan
            cols.setdefault(k, []).append(x)
    return cols


def _finite(xs: list[float], ys: list[float]) -> tuple[list[float], list[float]]:
    pairs = [(x, y) for x, y in zip(xs, ys, strict=True) if math.isfinite(x) and math.isfinite(y)]
    return [p[0] for p in pairs], [p[1] for p in pairs]


#: The second panel's measure, the first one logged: (name in the logs, axis label).
MEASURES = (
    ("success", "success rate"),
    ("completion", "path completion"),
    ("speed_mm_s", "mean speed (mm/s)"),
)


def learning_curve(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Draw the learning curve of ``run_dir`` to a PNG and return its path.

    Raises:
        FileNotFoundError: if the folder has neither ``progress.csv`` nor ``evaluations.csv``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    progress_path, eval_path = run_dir / "progress.csv", run_dir / "evaluations.csv"
    progress = read_csv(progress_path) if progress_path.is_file() else {}
    evals = read_csv(eval_path) if eval_path.is_file() else {}
    if not progress and not evals:
        raise FileNotFoundError(f"{str(run_dir)!r} has no progress.csv or evaluations.csv")
    measure = next(
        (m for m in MEASURES if f"rollout/ep_{m[0]}_mean" in progress or f"mean_{m[0]}" in evals),
        None,
    )
    fig, axes = plt.subplots(
        2 if measure else 1, 1, figsize=(7, 6 if measure else 3.5), sharex=True, squeeze=False
    )
    ax = axes[0, 0]
    steps = progress.get("time/total_timesteps", [])
    if "rollout/ep_rew_mean" in progress:
        ax.plot(*_finite(steps, progress["rollout/ep_rew_mean"]), label="training (last 100 ep.)")
    if evals:
        t, m, s = evals["timesteps"], evals["mean_reward"], evals["std_reward"]
        ax.plot(t, m, "o-", ms=3, label="evaluation (deterministic)")
        ax.fill_between(
            t,
            [a - b for a, b in zip(m, s, strict=True)],
            [a + b for a, b in zip(m, s, strict=True)],
            alpha=0.2,
        )
    ax.set_ylabel("episode return")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    if measure:
        key, label = measure
        ax = axes[1, 0]
        if f"rollout/ep_{key}_mean" in progress:
            ax.plot(*_finite(steps, progress[f"rollout/ep_{key}_mean"]), label="training")
        if f"mean_{key}" in evals:
            ax.plot(evals["timesteps"], evals[f"mean_{key}"], "o-", ms=3, label="evaluation")
        ax.set_ylabel(label)
        ax.legend(loc="lower right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("environment steps (pulses)")
    fig.suptitle(f"{run_dir.parent.name} / {run_dir.name}", fontsize=10)
    fig.tight_layout()
    path = Path(out) if out is not None else run_dir / "learning_curve.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python -m bigfoot_agents.plots RUN_DIR [-o OUT.png]``; the exit status."""
    p = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("run_dir", help="a run folder of train.py")
    p.add_argument("-o", "--out", help="PNG path (default RUN_DIR/learning_curve.png)")
    try:
        args = p.parse_args(argv)
        path = learning_curve(args.run_dir, args.out)
    except (OSError, KeyError, ValueError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
