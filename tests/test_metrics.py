"""Gait metrics: the paper's definitions and the work of the field."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.analysis.metrics import field_power, field_work, gait_metrics

DEG = math.pi / 180


def _hs():
    return HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3)


def test_paper_definitions():
    tr = simulate(BigFootParams(), _hs(), t_end=2.0)
    m = gait_metrics(tr, 2.0)
    assert m.velocity == pytest.approx(tr.x[-1] / 2.0)
    assert m.stride == pytest.approx(tr.x[-1] / len(tr.impacts))
    assert m.step_period == pytest.approx(np.mean(np.diff(tr.impacts.t)))
    assert m.positive_field_work >= m.field_work
    assert 0.0 < m.cost_of_transport < math.inf
    u = m.as_paper_units()
    assert u["velocity_mm_s"] == pytest.approx(1e3 * m.velocity)
    assert u["stride_mm"] == pytest.approx(1e3 * m.stride)


def test_field_work_equals_energy_change_without_dissipation():
    """Work-energy theorem over a pulse with friction and damping off and no impact."""
    p = dataclasses.replace(BigFootParams(), c_r1=0.0, c_r2=0.0, c_f1=0.0)
    tr = simulate(p, _hs(), t_end=0.02, rtol=1e-11, atol=1e-13, hmax=2e-4)
    assert len(tr.impacts) == 0
    net, pos = field_work(tr)
    dE = tr.energy[-1] - tr.energy[0]
    assert net > 0.0
    assert net == pytest.approx(dE, rel=1e-4)
    assert np.all(np.isfinite(field_power(tr)))


def test_field_work_is_zero_without_field():
    tr = simulate(BigFootParams(), None, t_end=0.1, initial=[0, 0, 0.2, 0, 0, 0, 0, 0])
    assert field_work(tr) == (0.0, 0.0)
