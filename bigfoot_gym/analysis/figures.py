"""Figures of the reproduction study (`reproduce.py`), drawn from its data with matplotlib (Agg).

Every function takes the study dict (paper units) and a folder, writes one PNG and returns its
path. `write_all` writes the whole set.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bigfoot_gym.actuation.paper import SCHEMES

#: Colour of each gait class in the gait-pattern maps.
GAIT_COLOURS = {
    "period-1": "#1b9e77",
    "period-2": "#66a61e",
    "period-3": "#a6d854",
    "period-4": "#b3de69",
    "quasi-periodic": "#7570b3",
    "non-periodic": "#e7298a",
    "transient": "#a6cee3",
    "backward": "#e6ab02",
    "fell": "#d95f02",
    "stalled": "#999999",
    "failed": "#000000",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _gait_colour(label: str | None) -> str:
    if label is None:
        return "#ffffff"
    if label.startswith("period-") and label not in GAIT_COLOURS:
        return "#d9f0a3"
    return GAIT_COLOURS.get(label, "#cccccc")


def _rows(study: dict, scheme: str) -> list[dict]:
    return [r for r in study["grid"] if r["scheme"] == scheme]


def gait_map(study: dict, scheme: str, out: Path) -> Path:
    """Gait class per (setting, slope), annotated with the largest Floquet multiplier."""
    plt = _plt()
    rows = _rows(study, scheme)
    n_slopes = max((len(r["points"]) for r in rows), default=1)
    step = rows[0]["step_deg"] if rows else 0.5
    fig, ax = plt.subplots(figsize=(1.2 + 0.62 * max(n_slopes, 4), 0.9 + 0.42 * len(rows)))
    used = set()
    for i, r in enumerate(rows):
        for j, pt in enumerate(r["points"]):
            label = pt["gait"] or pt["status"]
            used.add(label)
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=_gait_colour(label), ec="white"))
            mf = pt["paper_floquet"] if pt.get("paper_floquet") is not None else pt["max_floquet"]
            if mf is not None:
                ax.text(j + 0.5, i + 0.5, f"{mf:.2f}", ha="center", va="center", fontsize=6.5)
    ax.set_xlim(0, max(n_slopes, 1))
    ax.set_ylim(0, max(len(rows), 1))
    ax.set_xticks(np.arange(n_slopes) + 0.5)
    ax.set_xticklabels([f"{k * step:g}" for k in range(n_slopes)], fontsize=7)
    ax.set_yticks(np.arange(len(rows)) + 0.5)
    ax.set_yticklabels(
        [f"{r['pulse_length_ms']:g} / {r['pulse_area_ms']:g}" for r in rows], fontsize=7
    )
    ax.set_xlabel("slope β (deg)")
    ax.set_ylabel("P_L / P_Area (ms)")
    which = "paper's averaged" if scheme == "heel-strike" else "largest"
    ax.set_title(
        f"{scheme}: gait pattern, annotated with the {which} Floquet multiplier", fontsize=9
    )
    handles = [plt.Rectangle((0, 0), 1, 1, color=_gait_colour(g)) for g in sorted(used)]
    ax.legend(handles, sorted(used), fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    path = out / f"gait_map_{scheme}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def max_slope(study: dict, out: Path) -> Path:
    """Maximum slope versus pulse area for each pulse length and scheme."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for scheme, style in zip(SCHEMES, ("-o", "--s")):
        rows = _rows(study, scheme)
        for pl in sorted({r["pulse_length_ms"] for r in rows}):
            sel = sorted(
                (r for r in rows if r["pulse_length_ms"] == pl), key=lambda r: r["pulse_area_ms"]
            )
            y = [r["max_slope_deg"] if r["max_slope_deg"] is not None else np.nan for r in sel]
            ax.plot([r["pulse_area_ms"] for r in sel], y, style, label=f"{scheme}, P_L {pl:g} ms")
    ax.set_xlabel("pulse area P_Area (ms)")
    ax.set_ylabel("maximum slope (deg)")
    step = study["config"]["slope_step_deg"]
    ax.set_title(
        f"Maximum slope walked forward ({step:g}° ladder; missing: no walking on 0°)", fontsize=9
    )
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "max_slope.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def velocity_stride(study: dict, out: Path) -> Path:
    """Velocity and stride length versus slope, one line per setting that walks."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 6.5), sharex=True)
    for col, scheme in enumerate(SCHEMES):
        for r in _rows(study, scheme):
            pts = [p for p in r["points"] if p["status"] == "ok" and p["steps"] >= 2]
            if not pts:
                continue
            s = [p["slope_deg"] for p in pts]
            label = f"{r['pulse_length_ms']:g}/{r['pulse_area_ms']:g}"
            axes[0, col].plot(s, [p["velocity_mm_s"] for p in pts], "-o", ms=3, label=label)
            axes[1, col].plot(s, [p["stride_mm"] for p in pts], "-o", ms=3, label=label)
        axes[0, col].set_title(scheme, fontsize=9)
        axes[0, col].set_ylabel("velocity (mm/s)")
        axes[1, col].set_ylabel("stride length (mm)")
        axes[1, col].set_xlabel("slope β (deg)")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
        if axes[0, col].lines:
            axes[0, col].legend(fontsize=6, ncol=3, title="P_L/P_Area (ms)", title_fontsize=6)
    fig.tight_layout()
    path = out / "velocity_stride.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def return_map(study: dict, out: Path) -> Path | None:
    """Poincaré return map: ξ_k → ξ_{k+1} of φ̇, and the (ψ, φ̇) projection of the returns."""
    rm = study["return_map"]
    if not rm.get("found") or rm["returns"] < 3:
        return None
    plt = _plt()
    xi = np.asarray(rm["xi"])
    keep = xi[len(xi) // 4 :]
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 4.0))
    rate = keep[:, 5]
    axes[0].plot(rate[:-1], rate[1:], ".", ms=3)
    lo, hi = float(np.min(rate)), float(np.max(rate))
    axes[0].plot([lo, hi], [lo, hi], "k:", lw=0.8)
    axes[0].set_xlabel("φ̇_k (rad/s)")
    axes[0].set_ylabel("φ̇_{k+1} (rad/s)")
    axes[1].plot(np.degrees(keep[:, 2]), keep[:, 5], ".", ms=3)
    axes[1].set_xlabel("ψ_k (deg)")
    axes[1].set_ylabel("φ̇_k (rad/s)")
    fig.suptitle(
        f"{rm['scheme']} {rm['pulse_length_ms']:g}/{rm['pulse_area_ms']:g} ms at "
        f"{rm['slope_deg']:g}°: {rm['gait']} over {rm['returns']} returns ({rm['why']})",
        fontsize=9,
    )
    fig.tight_layout()
    path = out / "return_map.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def regimes(study: dict, out: Path) -> Path:
    """Time histories of the angles and the pulse in the impact and impulsive regimes."""
    plt = _plt()
    cases = study["regimes"]
    fig, axes = plt.subplots(len(cases), 1, figsize=(9.0, 2.6 * len(cases)), squeeze=False)
    for ax, (label, c) in zip(axes[:, 0], cases.items()):
        s = c["series"]
        t = np.asarray(s["t_ms"])
        t = t - t[0] if len(t) else t
        for key, name in (
            ("theta1_deg", "θ1"),
            ("theta2_deg", "θ2"),
            ("phi_deg", "φ"),
            ("psi_deg", "ψ"),
        ):
            ax.plot(t, s[key], lw=1.0, label=name)
        ax2 = ax.twinx()
        ax2.fill_between(t, 0, s["P_m"], color="0.6", alpha=0.35, step="post", label="P_m")
        ax2.set_ylabel("P_m")
        t0 = s["t_ms"][0] if s["t_ms"] else 0.0
        for h in s["heel_strikes_ms"]:
            ax.axvline(h - t0, color="k", lw=0.6, ls=":")
        ax.set_title(f"{label}: {c['status']}, {c['steps']} steps", fontsize=9)
        ax.set_ylabel("angle (deg)")
        ax.legend(fontsize=7, loc="upper left", ncol=4)
    axes[-1, 0].set_xlabel("time (ms); dotted lines: heel strikes; grey: field on")
    fig.tight_layout()
    path = out / "regimes.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def experiments(study: dict, out: Path) -> Path:
    """The experiment protocols: stride versus slope, and stride versus input frequency."""
    plt = _plt()
    ex = study["experiments"]
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.8))
    pts = [p for p in ex["slope_ladder"]["points"]]
    axes[0].plot([p["slope_deg"] for p in pts], [p["stride_mm"] for p in pts], "-o")
    inp = ex["inputs"]
    axes[0].set_title(
        f"constant pulse wave, P_m {inp['P_m']:g}, P_L {inp['pulse_length_ms']:g} ms, "
        f"t_off {inp['t_off_ms']:g} ms",
        fontsize=8,
    )
    axes[0].set_xlabel("slope β (deg)")
    axes[0].set_ylabel("stride length (mm)")
    rows = ex["frequency"]
    axes[1].plot([r["frequency_hz"] for r in rows], [r["stride_mm"] for r in rows], "-o")
    axes[1].set_xlabel("input frequency 1/(2 P_L + 2 t_off) (Hz)")
    axes[1].set_ylabel("stride length (mm)")
    axes[1].set_title("flat ground, P_L raised in 10 % steps", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "experiments.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_all(study: dict, out: Path) -> list[Path]:
    """Write every figure; returns the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    files = [gait_map(study, s, out) for s in SCHEMES]
    files += [max_slope(study, out), velocity_stride(study, out)]
    rm = return_map(study, out)
    if rm is not None:
        files.append(rm)
    files += [regimes(study, out), experiments(study, out)]
    return [f for f in files if f is not None and not (isinstance(f, float) and math.isnan(f))]
