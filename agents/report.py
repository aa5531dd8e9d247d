"""The results of ``bigfoot evaluate --all``: every policy on every task, RESULTS.md and plots.

`evaluate_all` evaluates the names of `bigfoot_agents.policies.report_policies` on each task
they apply to (and again under `ROBUSTNESS_KWARGS`), merges the results into
``<out-dir>/results/results.json`` and regenerates ``<out-dir>/RESULTS.md`` (`results_markdown`)
and the figures under ``<out-dir>/results/`` (`write_plots`) from that store.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from bigfoot_agents.envs import STEERING_KINDS, make_env, task_kind
from bigfoot_agents.policies import applies, make_policy, report_policies
from bigfoot_agents.rollouts import LADDER_MAX_DEG, LADDER_PULSES, LADDER_STEP_DEG, evaluate

#: The perturbed conditions of the robustness table of ``--all``: reset noise of half-width
#: 0.05 (rad, rad/s) on the leg angles and rates, and per episode the field constant k_m
#: within ±5 % and the rolling friction and joint damping coefficients within ±10 %.
ROBUSTNESS_KWARGS = {
    "reset_noise_scale": 0.05,
    "domain_randomization": {
        "k_m": (0.95, 1.05),
        "c_r1": (0.9, 1.1),
        "c_r2": (0.9, 1.1),
        "c_f1": (0.9, 1.1),
    },
}
ROBUST_EPISODES = 10


def evaluate_all(
    env_ids: list[str],
    *,
    episodes: int = 1,
    seed: int = 0,
    max_steps: int | None = None,
    ladder_max_deg: float = LADDER_MAX_DEG,
    out_dir: Path = Path("docs"),
    plots: bool = True,
    progress=None,
    robust_episodes: int = ROBUST_EPISODES,
) -> dict:
    """Every baseline (and ppo where present) on each task; writes the table and the plots.

    Then, with ``robust_episodes`` > 0, every policy again over that many episodes under
    `ROBUSTNESS_KWARGS` (on Uphill, as many slope ladders), for the robustness table.

    Results are merged into ``out_dir/results/results.json`` (one entry per task, replaced when
    the task is evaluated again), from which ``out_dir/RESULTS.md`` and the plots under
    ``out_dir/results/`` are regenerated.
    """
    if not (isinstance(robust_episodes, int) and robust_episodes >= 0):
        raise ValueError(f"robust_episodes = {robust_episodes!r} must be an integer >= 0")
    results_dir = out_dir / "results"
    results_dir.mkdir(parents=True, exist_ok=True)
    store_path = results_dir / "results.json"
    store = json.loads(store_path.read_text(encoding="utf-8")) if store_path.exists() else {}
    store.setdefault("tasks", {})
    robust = store.setdefault("robustness", {"tasks": {}})
    for env_id in env_ids:
        kind = task_kind(env_id)
        rows, robust_rows = [], []
        for name in report_policies():
            if not applies(name, kind):
                continue
            if progress is not None:
                progress(f"{env_id}: {name}")
            try:
                policy = make_policy(name, env_id)
                r = evaluate(
                    policy,
                    env_id,
                    episodes=episodes,
                    seed=seed,
                    max_steps=max_steps,
                    ladder_max_deg=ladder_max_deg,
                    keep_trails=kind in STEERING_KINDS,
                )
            except ValueError as err:  # missing data or model; a maze plan of a scheme that falls
                rows.append({"policy": name, "missing": str(err)})
                continue
            if "trails" in r:
                r["trail_mm"] = r.pop("trails")[0]
            rows.append(r)
            if robust_episodes:
                if progress is not None:
                    progress(f"{env_id}: {name}, perturbed")
                try:
                    rr = evaluate(
                        policy,
                        env_id,
                        episodes=robust_episodes,
                        seed=seed,
                        max_steps=max_steps,
                        ladder_max_deg=ladder_max_deg,
                        env_kwargs=ROBUSTNESS_KWARGS,
                        ladders=robust_episodes if kind == "uphill" else 1,
                    )
                except ValueError as err:
                    rr = {"policy": name, "missing": str(err)}
                robust_rows.append(rr)
        store["tasks"][env_id] = rows
        if robust_episodes:
            robust["tasks"][env_id] = robust_rows
        else:
            robust["tasks"].pop(env_id, None)
    store["settings"] = {
        "episodes": episodes,
        "seed": seed,
        "max_steps": max_steps,
        "ladder_max_deg": ladder_max_deg,
    }
    if robust_episodes:
        robust.update(episodes=robust_episodes, seed=seed, env_kwargs=ROBUSTNESS_KWARGS)
    store_path.write_text(json.dumps(store, indent=1) + "\n", encoding="utf-8")
    figures = write_plots(store, results_dir) if plots else []
    (out_dir / "RESULTS.md").write_text(results_markdown(store, figures), encoding="utf-8")
    return store


def _cell(r: dict) -> str:
    if "missing" in r:
        return "missing"
    v = r["metric"]
    name = r["metric_name"]
    if name == "speed_mm_s":
        return f"{v:.1f} mm/s"
    if name == "max_slope_deg":
        return "none" if v is None else f"{v:.1f}°"
    if name == "completion":
        return f"{100 * v:.0f}%"
    return f"{100 * v:.0f}% ({100 * r['progress']:.0f}% progress)"


def _policy_table(tasks: dict, cell) -> list[str]:
    """A Markdown table: a row per policy (in `report_policies` order), a column per task."""
    ids = sorted(tasks, key=_task_order)
    names = []
    for env_id in ids:
        names += [r["policy"] for r in tasks[env_id] if r["policy"] not in names]
    order = {n: i for i, n in enumerate(report_policies())}
    names.sort(key=lambda n: order.get(n, len(order)))
    out = ["| policy | " + " | ".join(_short(i) for i in ids) + " |", "|---|" + "---|" * len(ids)]
    for n in names:
        cells = []
        for env_id in ids:
            r = next((r for r in tasks[env_id] if r["policy"] == n), None)
            cells.append("–" if r is None else cell(r))
        out.append(f"| `{n}` | " + " | ".join(cells) + " |")
    return out


def results_markdown(store: dict, figures: list[str]) -> str:
    """RESULTS.md from the stored results."""
    tasks = store["tasks"]
    ids = sorted(tasks, key=_task_order)
    s = store.get("settings", {})
    out = [
        "# Results",
        "",
        "Generated by `bigfoot evaluate --all` (do not edit by hand; rerun it). Episodes: "
        f"{s.get('episodes')} per task and policy, reset seeds from {s.get('seed')}"
        + (f", at most {s['max_steps']} steps each" if s.get("max_steps") else "")
        + ". Metrics (paper units): Speed, mean speed over the 10 s episode; Uphill, the "
        f"steepest rung of the {LADDER_STEP_DEG:g}° slope ladder walked uphill "
        f"({LADDER_PULSES} pulses a rung, from rest; "
        "a rung counts when the robot climbs at 1 mm/s or more without a fall; the per-task "
        "table adds the climbing speed on the top rung); "
        "paths, completion of the path; Maze, success rate. The metrics are defined in "
        "`agents/rollouts.py`, the policies in `agents/baselines.py`.",
        "",
        *_policy_table(tasks, _cell),
    ]
    out += ["", *_targets_markdown(tasks, ids), *_robustness_markdown(store), "## Per task", ""]
    for env_id in ids:
        out += [f"### {env_id}", ""]
        kind = task_kind(env_id)
        extra = {
            "speed": ("distance (mm)", lambda r: f"{r['mean_distance_mm']:.1f}"),
            "uphill": (
                "climb on the top rung / on 0–6° (mm/s)",
                lambda r: f"{_num(r['top_rung_speed_mm_s'])} / {r['speed_mm_s']:.1f}",
            ),
            "path": (
                "cross-track mean / max (mm)",
                lambda r: f"{r['mean_cross_track_mm']:.1f} / {r['max_cross_track_mm']:.1f}",
            ),
            "maze": ("progress", lambda r: f"{100 * r['progress']:.0f}%"),
        }[kind]
        out += [
            f"| policy | setting | metric | {extra[0]} | return | steps | end |",
            "|---|---|---|---|---|---|---|",
        ]
        missing = []
        for r in tasks[env_id]:
            if "missing" in r:
                missing.append(f"- `{r['policy']}`: {r['missing']}")
                continue
            d = r["description"]
            setting = d.get("setting") or _pulse_text(d)
            ends = ", ".join(f"{k} {v}" for k, v in r["terminations"].items())
            out.append(
                f"| `{r['policy']}` | {setting} | {_cell(r)} | {extra[1](r)} | "
                f"{r['mean_return']:.1f} | {r['mean_length']:.0f} | {ends} |"
            )
        if missing:
            out += ["", "Missing:", *missing]
        out.append("")
    if figures:
        out += ["## Figures", ""] + [f"![{f}](results/{f})" for f in figures] + [""]
    return "\n".join(out)


def _targets_markdown(tasks: dict, ids: list[str]) -> list[str]:
    """The pretrained agents against the targets, and against the best constant pulse."""

    def row(env_id, name):
        r = next((r for r in tasks[env_id] if r["policy"] == name), None)
        return None if r is None or "missing" in r or r.get("metric") is None else r

    out = [
        "## The pretrained agents against the targets",
        "",
        "Targets: Uphill at least 1° steeper than the best of the paper's schemes; Speed at least "
        "20 % faster than the best of them; each path completed with a mean cross-track error "
        "at most half the scripted maneuver's; the Maze solved in at least 90 % of the episodes. "
        "The last column compares with the best constant pulse (`best-constant`).",
        "",
        "| task | ppo | target | met | best-constant |",
        "|---|---|---|---|---|",
    ]
    for env_id in ids:
        kind = task_kind(env_id)
        ppo, best = row(env_id, "ppo"), row(env_id, "best-constant")
        paper = [row(env_id, n) for n in ("heel-strike", "constant-pulse-wave")]
        paper = [r["metric"] for r in paper if r is not None]
        scripted = row(env_id, "scripted")
        if kind == "speed" and paper:
            target, goal = f"≥ {1.2 * max(paper):.1f} mm/s", 1.2 * max(paper)
        elif kind == "uphill" and paper:
            target, goal = f"≥ {max(paper) + 1.0:.1f}°", max(paper) + 1.0
        elif kind == "path" and scripted is not None:
            goal = 0.5 * scripted["mean_cross_track_mm"]
            target = f"completed, mean cross-track ≤ {goal:.1f} mm"
        elif kind == "maze":
            target, goal = "success ≥ 90 %", 0.9
        else:
            target, goal = "–", None
        if ppo is None:
            met = "no agent yet"
        elif kind in ("speed", "uphill", "maze"):
            met = "yes" if goal is not None and ppo["metric"] >= goal else "no"
        else:
            ok = ppo["completion"] >= 1.0 and goal is not None
            met = "yes" if ok and ppo["mean_cross_track_mm"] <= goal else "no"
        out.append(
            f"| {_short(env_id)} | {'–' if ppo is None else _cell(ppo)} | {target} | {met} | "
            f"{'–' if best is None else _cell(best)} |"
        )
    return out + [""]


def _robust_cell(r: dict) -> str:
    """`_cell`, with the spread of the ladders, the cross-track error, no maze progress."""
    name = r.get("metric_name")
    if name == "max_slope_deg" and r["metric"] is not None:
        tops = [t or 0.0 for t in r["ladder"]["max_slopes_deg"]]
        return f"{_cell(r)} ({min(tops):.1f}–{max(tops):.1f})"
    if name == "completion":
        return f"{_cell(r)}, {r['mean_cross_track_mm']:.1f} mm"
    if name == "success_rate":
        return f"{100 * r['metric']:.0f}%"
    return _cell(r)


def _robustness_markdown(store: dict) -> list[str]:
    """The table of every policy under the perturbed conditions (empty if none ran)."""
    robust = store.get("robustness") or {}
    tasks = robust.get("tasks") or {}
    if not tasks:
        return []
    kw = robust.get("env_kwargs") or ROBUSTNESS_KWARGS
    dr = ", ".join(f"{k} ×[{lo:g}, {hi:g}]" for k, (lo, hi) in kw["domain_randomization"].items())
    return [
        "## Robustness",
        "",
        f"Every policy again over {robust.get('episodes')} episodes (reset seeds from "
        f"{robust.get('seed')}; on Uphill, as many slope ladders), each starting with uniform "
        f"noise of half-width {kw['reset_noise_scale']:g} rad (rad/s) on the leg angles and "
        f"rates and with the model parameters rescaled per episode: {dr} (`ROBUSTNESS_KWARGS` "
        "in `agents/report.py`). The open-loop baselines act the same whatever happens; the "
        "PPO agents see the state. Cells: Speed, mean speed; Uphill, mean of the ladders' top "
        "rungs (lowest–highest); paths, mean completion and mean cross-track error; Maze, "
        "success rate.",
        "",
        *_policy_table(tasks, _robust_cell),
        "",
    ]


def _num(v, fmt: str = ".1f") -> str:
    return "–" if v is None else format(v, fmt)


def _pulse_text(d: dict) -> str:
    p = d.get("pulse")
    if not p:
        return "–"
    trig = d.get("trigger", "?")
    return (
        f"{p['phi_m_deg']:.0f}°/{p['psi_m_deg']:.0f}°, P_L {p['pulse_length_ms']:.3g} ms, "
        f"P_Area {p['pulse_area_ms']:.3g} ms, {trig}"
    )


def _short(env_id: str) -> str:
    return env_id.removeprefix("BigFoot-").removesuffix("-v0")


def _task_order(env_id: str):
    order = ["Speed", "Uphill", "Square", "Circle", "Figure8", "Maze"]
    s = _short(env_id)
    return (order.index(s) if s in order else len(order), env_id)


def write_plots(store: dict, results_dir: Path) -> list[str]:
    """Trajectories over each path and maze, and speed and slope bars; returns the file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for env_id, rows in sorted(store["tasks"].items(), key=lambda kv: _task_order(kv[0])):
        kind = task_kind(env_id)
        ok = [r for r in rows if "missing" not in r]
        if not ok:
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        if kind in STEERING_KINDS:
            env = make_env(env_id)
            path, walls = env.unwrapped._render_geometry()  # the env's own drawing hook
            env.close()
            if path is not None:
                ax.plot(1e3 * path[:, 0], 1e3 * path[:, 1], "k--", lw=1.5, label="path")
            for x0, y0, x1, y1 in walls or []:
                ax.add_patch(
                    plt.Rectangle(
                        (1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0), color="0.6"
                    )
                )
            for r in ok:
                tr = np.array(r.get("trail_mm") or [[0.0, 0.0]])
                ax.plot(tr[:, 0], tr[:, 1], lw=1.2, label=f"{r['policy']}: {_cell(r)}")
            ax.set_aspect("equal")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.autoscale_view()
            ax.legend(fontsize=7, loc="best")
        else:
            vals = [0.0 if r["metric"] is None else r["metric"] for r in ok]
            ax.bar(range(len(ok)), vals, color="C0")
            ax.set_xticks(range(len(ok)), [r["policy"] for r in ok], rotation=30, ha="right")
            ax.set_ylabel("speed (mm/s)" if kind == "speed" else "max slope (deg)")
            for i, r in enumerate(ok):
                ax.text(i, vals[i], _cell(r), ha="center", va="bottom", fontsize=8)
        ax.set_title(env_id)
        fig.tight_layout()
        name = f"{_short(env_id).lower()}.png"
        fig.savefig(results_dir / name, dpi=110)
        plt.close(fig)
        files.append(name)
    return files


__all__ = [
    "ROBUSTNESS_KWARGS",
    "ROBUST_EPISODES",
    "evaluate_all",
    "results_markdown",
    "write_plots",
]
