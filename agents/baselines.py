"""Baseline policies: the paper's fixed pulse schemes, scripted maneuvers, the best constant pulse.

Every policy here acts through its environment's own action space and has the prediction
signature of Stable-Baselines3 (``predict(obs, state=None, episode_start=None,
deterministic=True) -> (action, state)``), so that one evaluator serves baselines and trained
agents alike. A policy also carries the environment keyword arguments it needs (the trigger, the
off time of the constant pulse wave), and ``Policy.make_env`` builds the environment with them.

Each is registered by name (`bigfoot_agents.policies.register_policy`) for
`bigfoot_agents.policies.make_policy`; pulse settings in the paper's units, ms:

- ``heel-strike:PL/PA``: the paper's heel-strike scheme, ``trigger="heel_strike"`` with the
  constant pulse φ_m = 60°, ψ_m = 20°, P_L = PL ms, P_m = PA / PL (P_Area = PA ms).
- ``heel-strike``: the setting of the paper's grid (P_L ∈ {5, 22.5, 40} ms × P_Area ∈
  {2, 4, 6, 8, 10} ms) that scores best on the task, as stored in
  ``agents/data/scheme_grid.json`` (``python -m bigfoot_agents.search --grid --env ID``).
- ``constant-pulse-wave[:PL/PA]``: the same with ``trigger="period"`` and t_off = 60 ms.
- ``scripted[:PL/PA]``: path and maze tasks only: the paper's open-loop maneuver
  (`bigfoot_agents.maneuvers`) with heel-strike pulses of that setting; by default 22.5/10,
  the gait the default paths are sized for.
- ``best-constant``: the best constant pulse of a documented search
  (`bigfoot_agents.search`), stored in ``agents/data/best_constant.json``; on path and maze
  tasks that pulse plus the scripted turns.

On the path and maze tasks the fixed schemes keep the steering angle ψ_d at 0: they walk
straight, as the paper's schemes do; the scripted maneuvers add the turns.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np

from bigfoot_agents.envs import STEERING_KINDS, check_env_id, make_env, task_kind
from bigfoot_agents.policies import Policy, Unavailable, register_policy
from bigfoot_gym.actuation.paper import PHI_M, PSI_M, REFERENCE_MS, T_OFF, PulseSetting

#: The setting the paper's maneuvers and the default paths are sized for (ms).
MANEUVER_SETTING_MS = REFERENCE_MS
#: Environment keyword arguments of each fixed scheme.
SCHEMES = {
    "heel-strike": {"trigger": "heel_strike"},
    "constant-pulse-wave": {"trigger": "period", "t_off": T_OFF},
}
DATA_DIR = Path(__file__).resolve().parent / "data"
SCHEME_GRID_FILE = DATA_DIR / "scheme_grid.json"
BEST_CONSTANT_FILE = DATA_DIR / "best_constant.json"


class Pulse(PulseSetting):
    """A pulse setting as the constant pulse of an environment's action (SI; `PulseSetting`).

    The environment mirrors it by the stance and times it by its own ``trigger`` and ``t_off``
    arguments (`SCHEMES`); the setting's ``t_off`` is not used, and `paper_units` leaves it out.
    A pulse made from a stored record or from search coordinates is given by its height
    (`PulseSetting.from_height`).
    """

    @classmethod
    def paper(cls, pulse_length_ms: float, pulse_area_ms: float) -> Pulse:
        """The paper's pulse: φ_m = 60°, ψ_m = 20°, P_L and P_Area in ms, P_m = P_Area / P_L."""
        for name, v in (("P_L", pulse_length_ms), ("P_Area", pulse_area_ms)):
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} = {v!r} ms must be a positive number")
        pm = pulse_area_ms / pulse_length_ms
        return cls.from_height(PHI_M, PSI_M, pm, pulse_length_ms * 1e-3)

    def paper_units(self) -> dict:
        """The pulse in the paper's units: degrees, ms, and its area P_Area = P_m · P_L (ms)."""
        units = super().paper_units()
        del units["t_off_ms"]
        return units

    def action(self, env) -> np.ndarray:
        """The four pulse components of ``env``'s action (via its ``pulse_to_action``).

        Raises:
            ValueError: the pulse lies outside the environment's action ranges (it would be
                clipped silently otherwise).
        """
        base = env.unwrapped
        for k in ("phi_m", "psi_m", "P_m", "pulse_length"):
            lo, hi = base.action_ranges[k]
            v = getattr(self, k)
            if not lo - 1e-12 <= v <= hi + 1e-12:
                raise ValueError(
                    f"pulse {k} = {v:.6g} (SI) is outside the environment's range "
                    f"[{lo:.6g}, {hi:.6g}]"
                )
        return base.pulse_to_action(self.phi_m, self.psi_m, self.P_m, self.pulse_length)


class ConstantPolicy(Policy):
    """The same action at every step (the paper's fixed schemes)."""

    def __init__(self, name, env_id, env_kwargs, action, info=None):
        """See `Policy`; ``action`` is the constant action in the environment's space."""
        super().__init__(name, env_id, env_kwargs, info)
        self.action = np.asarray(action, dtype=np.float32).copy()

    def _act(self, step: int) -> np.ndarray:
        return self.action


# ---------------------------------------------------------------------------------- helpers
def parse_setting(name: str, text: str) -> tuple[float, float]:
    """``"22.5/10"`` -> (22.5, 10.0): P_L and P_Area in ms."""
    parts = text.split("/")
    try:
        if len(parts) != 2:
            raise ValueError
        pl, pa = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(
            f"policy {name!r}: expected P_L/P_Area in ms after the colon, e.g. heel-strike:22.5/10"
        ) from None
    if not (math.isfinite(pl) and math.isfinite(pa) and pl > 0.0 and pa > 0.0):
        raise ValueError(f"policy {name!r}: P_L and P_Area must be positive numbers of ms")
    return pl, pa


def format_setting(pulse_length_ms: float, pulse_area_ms: float) -> str:
    """(22.5, 10.0) -> ``"22.5/10"``."""
    return f"{pulse_length_ms:g}/{pulse_area_ms:g}"


def params_fingerprint() -> str:
    """A short hash of the default model parameters (`BigFootParams().to_array()`)."""
    from bigfoot_gym.model.params import BigFootParams

    arr = np.ascontiguousarray(BigFootParams().to_array(), dtype=np.float64)
    return hashlib.sha256(arr.tobytes()).hexdigest()[:16]


def load_data(path: Path) -> dict:
    """A stored data file of this package ({} when it does not exist yet)."""
    if not path.exists():
        return {}
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def _steering(env) -> bool:
    return bool(env.unwrapped.STEERING)


def pulse_policy(
    env_id: str,
    pulse: Pulse,
    scheme_kwargs: dict,
    *,
    name: str,
    steer: bool,
    env_kwargs: dict | None = None,
    info: dict | None = None,
) -> Policy:
    """A constant pulse in ``env_id``: a `ConstantPolicy`, or with ``steer`` the scripted turns.

    Args:
        env_id: registered environment id.
        pulse: the pulse (SI).
        scheme_kwargs: the scheme's environment keyword arguments (trigger, t_off); they take
            precedence over ``env_kwargs``.
        name: the policy's name.
        steer: on path and maze tasks, add the task's scripted maneuver
            (`bigfoot_agents.maneuvers`); without it the steering angle stays 0.
        env_kwargs: further environment keyword arguments (e.g. ``params``).
        info: extra description entries.
    """
    kwargs = {**(env_kwargs or {}), **scheme_kwargs}
    desc = {"pulse": pulse.paper_units(), **scheme_kwargs, **(info or {})}
    if "t_off" in desc:
        desc["t_off_ms"] = 1e3 * desc.pop("t_off")
    if steer:
        from bigfoot_agents.maneuvers import scripted_policy

        return scripted_policy(env_id, pulse, kwargs, name=name, info=desc)
    check_env_id(env_id)
    env = make_env(env_id, **kwargs)
    try:
        action = pulse.action(env)
        if _steering(env):
            action = np.append(action, np.float32(0.0))
    finally:
        env.close()
    return ConstantPolicy(name, env_id, kwargs, action, desc)


# ---------------------------------------------------------------------------------- by name
def scheme_policy(name: str, env_id: str, setting: str, env_kwargs: dict) -> Policy:
    """``heel-strike[:PL/PA]`` or ``constant-pulse-wave[:PL/PA]`` (the registered factory)."""
    scheme = name.partition(":")[0]
    if setting:
        pulse_ms = parse_setting(name, setting)
        info = {"source": "name"}
    else:
        pulse_ms, stale = stored_scheme_choice(scheme, env_id)
        info = {"source": "agents/data/scheme_grid.json", "stale_data": stale}
    info = {"setting": f"{scheme}:{format_setting(*pulse_ms)}", **info}
    return pulse_policy(
        env_id,
        Pulse.paper(*pulse_ms),
        SCHEMES[scheme],
        name=name,
        steer=False,
        env_kwargs=env_kwargs,
        info=info,
    )


#: How the names that take a pulse setting read in the usage text.
SETTING_USAGE = {"setting": "P_L/P_Area", "note": "P_L and P_Area in ms"}
register_policy(
    "heel-strike",
    **SETTING_USAGE,
    report=("heel-strike", f"heel-strike:{format_setting(*MANEUVER_SETTING_MS)}"),
)(scheme_policy)
register_policy("constant-pulse-wave", **SETTING_USAGE)(scheme_policy)


@register_policy("scripted", **SETTING_USAGE, kinds=STEERING_KINDS)
def scripted(name: str, env_id: str, setting: str, env_kwargs: dict) -> Policy:
    """``scripted[:PL/PA]``: the task's open-loop maneuver with heel-strike pulses."""
    pulse_ms = parse_setting(name, setting) if setting else MANEUVER_SETTING_MS
    return pulse_policy(
        env_id,
        Pulse.paper(*pulse_ms),
        SCHEMES["heel-strike"],
        name=name,
        steer=True,
        env_kwargs=env_kwargs,
        info={"setting": f"heel-strike:{format_setting(*pulse_ms)}"},
    )


@register_policy("best-constant")
def best_constant(name: str, env_id: str, setting: str, env_kwargs: dict) -> Policy:
    """``best-constant``: the stored best constant pulse (plus the scripted turns where steered)."""
    if setting:
        raise ValueError("policy 'best-constant' takes no setting")
    entry = load_data(BEST_CONSTANT_FILE).get("tasks", {}).get(env_id)
    if entry is None:
        raise Unavailable(
            f"no best-constant result stored for {env_id} in {BEST_CONSTANT_FILE.name}; "
            f"run: python -m bigfoot_agents.search --env {env_id}"
        )
    scheme_kwargs = {"trigger": entry["trigger"]}
    if entry["trigger"] == "period":
        scheme_kwargs["t_off"] = float(entry["t_off_ms"]) * 1e-3
    return pulse_policy(
        env_id,
        Pulse.from_paper_units(entry["pulse"]),
        scheme_kwargs,
        name=name,
        steer=task_kind(env_id) in STEERING_KINDS,
        env_kwargs=env_kwargs,
        info={
            "source": "agents/data/best_constant.json",
            "search_score": entry["score"],
            "stale_data": entry.get("params_fingerprint") != params_fingerprint(),
        },
    )


def stored_scheme_choice(scheme: str, env_id: str) -> tuple[tuple[float, float], bool]:
    """The grid setting stored as the best of ``scheme`` on ``env_id``.

    Returns:
        ((P_L, P_Area) in ms, stale): ``stale`` when the data were computed with other default
        model parameters than the current ones.
    """
    task = load_data(SCHEME_GRID_FILE).get("tasks", {}).get(env_id, {})
    entry = task.get(scheme)
    if entry is None:
        raise Unavailable(
            f"no stored grid choice of {scheme} for {env_id} in {SCHEME_GRID_FILE.name}; "
            f"name a setting ({scheme}:22.5/10) or run: python -m bigfoot_agents.search --grid "
            f"--env {env_id}"
        )
    setting = float(entry["best"]["pulse_length_ms"]), float(entry["best"]["pulse_area_ms"])
    return setting, task.get("params_fingerprint") != params_fingerprint()


__all__ = [
    "ConstantPolicy",
    "MANEUVER_SETTING_MS",
    "Pulse",
    "SCHEMES",
    "best_constant",
    "pulse_policy",
    "scheme_policy",
    "scripted",
    "stored_scheme_choice",
]
