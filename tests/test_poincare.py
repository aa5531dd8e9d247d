"""Poincaré map, fixed points and Floquet multipliers of the heel-strike gait."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation import HeelStrike
from bigfoot_gym.analysis.poincare import (
    PoincareMap,
    find_fixed_point,
    floquet,
    floquet_paper,
    from_section,
    to_section,
)

P0 = BigFootParams()
DEG = math.pi / 180


def _scheme():
    return HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3)


@pytest.fixture(scope="module")
def gait():
    """A fixed point of the paper's 22.5 ms heel-strike gait, started from a settled walk."""
    tr = simulate(P0, _scheme(), t_end=4.0, rtol=1e-10, atol=1e-12)
    k = [i for i in range(len(tr.impacts)) if tr.impacts.mode_after[i] == 1][-1]
    xi0 = np.delete(tr.impacts.post[k], 2)
    pm = PoincareMap(_scheme(), P0)
    fp = find_fixed_point(pm, xi0)
    return pm, fp


def test_section_coordinates_round_trip():
    xi = np.arange(1.0, 8.0)
    y = from_section(xi)
    assert y[2] == 0.0 and y[8] == 0.0 and y[9] == 0.0
    np.testing.assert_array_equal(to_section(y), xi)
    with pytest.raises(ValueError):
        from_section(np.zeros(6))


def test_fixed_point_is_found_and_reproduces_under_rollout(gait):
    pm, fp = gait
    assert fp.converged and fp.residual < 1e-9
    r = pm(fp.xi)
    assert r.steps == 2 and r.status == "ok"
    np.testing.assert_allclose(r.xi, fp.xi, atol=1e-8)
    # an independent long rollout with `simulate` from the fixed point returns to it every stride
    y0 = from_section(fp.xi)
    tr = simulate(P0, _scheme(), t_end=6 * r.time + 0.01, initial=y0[:8], rtol=1e-10, atol=1e-12)
    imp = tr.impacts
    onto_b = [k for k in range(len(imp)) if imp.mode_after[k] == 1]
    assert len(onto_b) >= 5
    for k in onto_b:
        np.testing.assert_allclose(np.delete(imp.post[k], 2), fp.xi, atol=1e-6)
    np.testing.assert_allclose(np.diff(imp.t[onto_b]), r.time, atol=1e-8)


def test_gait_is_stable_and_multipliers_converge_as_delta_shrinks(gait):
    pm, fp = gait
    assert fp.stable
    ests = [np.sort(np.abs(floquet(pm, fp.xi, d)))[::-1][:3] for d in (1e-3, 1e-4, 1e-5)]
    d1 = np.max(np.abs(ests[0] - ests[2]))
    d2 = np.max(np.abs(ests[1] - ests[2]))
    assert d2 < d1
    assert d2 < 1e-5
    # the map contracts as the multipliers say: a small perturbation decays
    e = np.zeros(7)
    e[3] = 1e-4
    xi = fp.xi + e
    for _ in range(12):
        xi = pm(xi).xi
    assert np.max(np.abs(xi - fp.xi)) < 1e-4 * (fp.max_multiplier + 0.05) ** 10


def test_paper_floquet_procedure(gait):
    """The paper's relative-δ procedure: averaged over δ, biased by the large perturbations."""
    pm, fp = gait
    pf = floquet_paper(pm, fp.xi)
    assert pf.unperturbed == ()
    assert np.all(np.isfinite(pf.max_multipliers))
    assert pf.average == pytest.approx(np.mean(pf.max_multipliers))
    # as δ -> 0 it tends to the sound estimate; at δ = 0.01 it is already off by more
    small = floquet_paper(pm, fp.xi, deltas=(1e-6,)).average
    assert small == pytest.approx(fp.max_multiplier, rel=1e-3)
    assert abs(pf.max_multipliers[0] - fp.max_multiplier) > abs(small - fp.max_multiplier)
    # a component that is zero at the point is not perturbed by a relative δ
    xi = fp.xi.copy()
    xi[0] = 0.0
    assert floquet_paper(pm, xi, deltas=(0.01,)).unperturbed == (0,)


def test_lost_gait_is_reported():
    """From a state that falls, the map returns no section state and says why."""
    pm = PoincareMap(HeelStrike(60 * DEG, 20 * DEG, 1e-3, 30e-3), P0, t_max=1.0)
    r = pm(np.array([0.0, 0.0, 0.0, 0.0, 0.0, -40.0, 0.0]))
    assert r.xi is None and r.status in ("fell", "no return", "failed")
    with pytest.raises(ValueError, match="φ̇"):
        pm(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]))


def test_wave_period_map_fixed_point_reproduces_under_rollout():
    """The constant pulse wave's period map (phase added to the section): a periodic state
    found by Newton repeats under an independent `simulate` run at every period start."""
    from bigfoot_gym.actuation import ConstantPulseWave
    from bigfoot_gym.analysis.poincare import StroboscopicMap, find_periodic_state

    # 5/8 ms: a setting on which the default model's wave walks (docs/REPRODUCTION.md)
    wave = ConstantPulseWave(60 * DEG, 20 * DEG, 5e-3, 8e-3, 60e-3)
    sm = StroboscopicMap(wave, P0)
    s = np.zeros(8)
    for _ in range(30):
        s = sm(s).xi
    fp = find_periodic_state(sm, s)
    assert fp.converged and fp.stable
    T = wave.period
    tr = simulate(P0, wave, t_end=5 * T, initial=fp.xi, rtol=1e-10, atol=1e-12)
    for k in range(1, 6):
        i = np.nonzero(np.abs(tr.t - k * T) < 1e-12)[0]
        assert len(i), f"no sample at the period start {k}"
        np.testing.assert_allclose(tr.state[i[-1]], fp.xi, atol=1e-6)
    m1 = np.sort(np.abs(np.linalg.eigvals(sm.jacobian(fp.xi, 1e-4))))[::-1][:2]
    m2 = np.sort(np.abs(np.linalg.eigvals(sm.jacobian(fp.xi, 1e-6))))[::-1][:2]
    np.testing.assert_allclose(m1, m2, atol=1e-4)
