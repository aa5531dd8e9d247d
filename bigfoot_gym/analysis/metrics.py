"""Gait metrics as the paper defines them, plus step period and cost of transport.

* velocity = forward distance / run duration (the paper runs each fixed point for 10 s);
* stride length = distance / number of steps (stance switches), as the paper states it;
* step period = mean time between stance switches;
* mechanical cost of transport = positive work done by the field / (m g distance).

SI units in and out; `as_paper_units` converts to mm, mm/s and ms.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from bigfoot_gym._generated import kernels as gk
from bigfoot_gym.sim import core


@dataclass(frozen=True)
class GaitMetrics:
    """Headline numbers of one run (SI)."""

    duration: float
    distance: float
    lateral: float
    steps: int
    velocity: float
    stride: float
    step_period: float
    field_work: float
    positive_field_work: float
    cost_of_transport: float

    def as_paper_units(self) -> dict:
        """The metrics in mm, mm/s and ms (keys carry the unit)."""
        d = asdict(self)
        return {
            "duration_s": d["duration"],
            "distance_mm": 1e3 * d["distance"],
            "lateral_mm": 1e3 * d["lateral"],
            "steps": d["steps"],
            "velocity_mm_s": 1e3 * d["velocity"],
            "stride_mm": 1e3 * d["stride"],
            "step_period_ms": 1e3 * d["step_period"],
            "field_work_uJ": 1e6 * d["field_work"],
            "cost_of_transport": d["cost_of_transport"],
        }


def _no_field(tr, seg) -> bool:
    """Whether segment ``seg`` has no field at all: no command, and no lagging coil field."""
    return seg[2] == 0.0 and (tr.params.coil_cutoff_hz == math.inf or not np.any(seg[5:8]))


def _segment_power(tr, seg, p):
    """Sample indices in [t0, t1] of segment ``seg`` and the field's power there (W).

    The field of each sample is this segment's at its time (`core.segment_fields`): the
    command, or with a coil cut-off its lag from the coils' field at the segment start.
    """
    t0, t1 = seg[0], seg[1]
    idx = np.nonzero((tr.t >= t0) & (tr.t <= t1))[0]
    if _no_field(tr, seg):
        return idx, np.zeros(len(idx))
    B = np.empty((len(idx), 3))
    T = np.ascontiguousarray(tr.t[idx])
    core.segment_fields(T, np.zeros(len(idx), dtype=np.int64), seg[None, :], p, tr.slope, B)
    pw = np.empty(len(idx))
    for j, k in enumerate(idx):
        s = tr.state[k]
        b = B[j]
        qphi, qpsi = gk.mag_torque(s[2], s[3], b[0], b[1], b[2])
        pw[j] = qphi * s[6] + qpsi * s[7]
    return idx, pw


def field_power(tr) -> np.ndarray:
    """Power of the magnetic torque Q_φ φ̇ + Q_ψ ψ̇ (W) at every sample.

    A sample on the edge between two field segments gets the later segment's value; nan
    where no segment covers a sample.
    """
    p = tr.params.to_array()
    out = np.full(len(tr.t), np.nan)
    for seg in np.asarray(tr.field_segments, dtype=float):
        idx, pw = _segment_power(tr, seg, p)
        out[idx] = pw
    return out


def field_work(tr) -> tuple[float, float]:
    """(net, positive) work of the field over the run (J), trapezoidal within each segment."""
    p = tr.params.to_array()
    net = 0.0
    pos = 0.0
    for seg in np.asarray(tr.field_segments, dtype=float):
        if _no_field(tr, seg):
            continue
        idx, pw = _segment_power(tr, seg, p)
        if len(idx) < 2:
            continue
        dt = np.diff(tr.t[idx])
        mid = 0.5 * (pw[1:] + pw[:-1])
        net += float(np.sum(mid * dt))
        pos += float(np.sum(np.maximum(mid, 0.0) * dt))
    return net, pos


def gait_metrics(tr, duration: float | None = None) -> GaitMetrics:
    """Metrics of a trajectory from `bigfoot_gym.simulate` (recorded with ``record=True``)."""
    T = float(tr.t[-1]) if duration is None else float(duration)
    if not T > 0.0:
        raise ValueError("the run has no duration")
    d = float(tr.x[-1] - tr.x[0])
    lat = float(tr.y[-1] - tr.y[0])
    n = len(tr.impacts)
    period = float(np.mean(np.diff(tr.impacts.t))) if n >= 2 else math.nan
    net, pos = field_work(tr) if tr.field_segments is not None else (math.nan, math.nan)
    weight = tr.params.m_total * tr.params.g
    cot = pos / (weight * d) if d > 0.0 else math.inf
    return GaitMetrics(T, d, lat, n, d / T, d / n if n else 0.0, period, net, pos, cot)
