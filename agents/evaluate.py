"""``bigfoot evaluate``: a policy on a task, or every policy on every task (``--all``).

The ``bigfoot`` command line finds this sub-command through the entry point
``evaluate = "bigfoot_agents.evaluate:add_evaluate_parser"`` of the group
``bigfoot_gym.commands``. The policies are those of `bigfoot_agents.policies`, the metrics
those of `bigfoot_agents.rollouts`, the ``--all`` report that of `bigfoot_agents.report`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bigfoot_agents.envs import check_env_id, registered_ids
from bigfoot_agents.policies import make_policy, policy_usage
from bigfoot_agents.report import ROBUST_EPISODES, evaluate_all
from bigfoot_agents.rollouts import LADDER_MAX_DEG, LADDER_STEP_DEG, evaluate, format_metric
from bigfoot_gym.argtypes import integer, real


def add_evaluate_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``evaluate`` subcommand to the ``bigfoot`` command line."""
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate a baseline or a PPO agent on a task (metrics in paper units)",
        description=f"Evaluate a policy on a task. Policies: {policy_usage()}. Metrics: Speed "
        f"mm/s, Uphill the steepest {LADDER_STEP_DEG:g} deg rung walked, paths completion and "
        "cross-track error in mm, Maze success rate.",
    )
    p.add_argument("--env", metavar="ID", help="environment id, e.g. BigFoot-Speed-v0")
    p.add_argument("--policy", metavar="NAME", help="policy name (see above)")
    p.add_argument(
        "--episodes",
        type=integer(1),
        default=1,
        metavar="N",
        help="episodes per evaluation (default: %(default)s)",
    )
    p.add_argument(
        "--seed", type=integer(0), default=0, metavar="S", help="first reset seed (default: 0)"
    )
    p.add_argument(
        "--max-steps",
        type=integer(1),
        default=None,
        metavar="N",
        help="cap on the steps (pulses) of an episode (default: the registration's limit)",
    )
    p.add_argument(
        "--max-slope",
        type=real("deg", low=0.0, high=30.0),
        default=LADDER_MAX_DEG,
        metavar="DEG",
        help="top of the Uphill slope ladder in degrees (default: %(default)s)",
    )
    p.add_argument(
        "--env-kwargs",
        nargs="*",
        default=None,
        metavar="KEY=VALUE",
        help="environment arguments added to the policy's (SI units; Python literals), e.g. "
        "reset_noise_scale=0.05 or \"domain_randomization={'k_m': (0.95, 1.05)}\"",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.add_argument(
        "--all",
        action="store_true",
        help="evaluate every baseline and ppo (where present) on --env or on every task, and "
        "write RESULTS.md and plots under --out-dir",
    )
    p.add_argument(
        "--out-dir",
        default="docs",
        metavar="DIR",
        help="with --all: where RESULTS.md and results/ go (default: %(default)s)",
    )
    p.add_argument("--no-plots", action="store_true", help="with --all: skip the plots")
    p.add_argument(
        "--robust-episodes",
        type=integer(0),
        default=ROBUST_EPISODES,
        metavar="N",
        help="with --all: episodes of each policy under reset noise and parameter "
        "randomization, for the robustness table (0: skip; default: %(default)s)",
    )
    p.set_defaults(handler=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Carry out ``bigfoot evaluate``; usage errors raise ValueError (one line, exit 2)."""
    from bigfoot_agents.train import TrainError, parse_pairs

    try:
        env_kwargs = parse_pairs(getattr(args, "env_kwargs", None), "--env-kwargs")
    except TrainError as err:
        raise ValueError(str(err)) from None
    if args.all:
        if env_kwargs:
            raise ValueError("--all evaluates on the tasks as registered: leave out --env-kwargs")
        if args.policy is not None:
            raise ValueError("--all evaluates every policy: leave out --policy")
        if args.env is not None:
            check_env_id(args.env)
        ids = [args.env] if args.env else registered_ids()
        store = evaluate_all(
            ids,
            episodes=args.episodes,
            seed=args.seed,
            max_steps=args.max_steps,
            ladder_max_deg=args.max_slope,
            out_dir=Path(args.out_dir),
            plots=not args.no_plots,
            robust_episodes=args.robust_episodes,
            progress=None if args.json else lambda m: print(m, file=sys.stderr, flush=True),
        )
        if args.json:
            slim = {
                k: [{kk: vv for kk, vv in r.items() if kk != "trail_mm"} for r in v]
                for k, v in store["tasks"].items()
                if k in ids
            }
            print(json.dumps(slim, indent=2, allow_nan=False))
        else:
            print(f"wrote {Path(args.out_dir) / 'RESULTS.md'}")
        return 0
    if args.env is None or args.policy is None:
        raise ValueError("evaluate needs --env ID and --policy NAME (or --all)")
    check_env_id(args.env)
    policy = make_policy(args.policy, args.env)
    result = evaluate(
        policy,
        args.env,
        episodes=args.episodes,
        seed=args.seed,
        max_steps=args.max_steps,
        ladder_max_deg=args.max_slope,
        env_kwargs=env_kwargs,
    )
    print(json.dumps(result, indent=2, allow_nan=False) if args.json else _text(result))
    return 0


def _text(result: dict) -> str:
    d = result["description"]
    lines = [f"{result['env']}  policy {result['policy']}"]
    if "setting" in d:
        lines[0] += f" ({d['setting']})"
    if "pulse" in d:
        p = d["pulse"]
        lines.append(
            f"  pulse: phi_m {p['phi_m_deg']:.1f} deg, psi_m {p['psi_m_deg']:.1f} deg, "
            f"P_m {p['P_m']:.3g}, P_L {p['pulse_length_ms']:.3g} ms "
            f"(P_Area {p['pulse_area_ms']:.3g} ms), trigger {d.get('trigger', '?')}"
        )
    lines.append(f"  {result['metric_name']}: {format_metric(result)}")
    terms = ", ".join(f"{k} {v}" for k, v in result["terminations"].items())
    lines.append(
        f"  mean return {result['mean_return']:.2f} over {result['episodes']} episode(s) from "
        f"seed {result['seed']}; mean length {result['mean_length']:.0f} steps; {terms}"
    )
    lines.append(f"  wall time {result['wall_time_s']:.2f} s")
    return "\n".join(lines)


__all__ = ["add_evaluate_parser", "run"]
