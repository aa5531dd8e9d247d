"""Gait classification on synthetic return sequences (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bigfoot_gym.analysis.classify import (
    MIN_CURVE_POINTS,
    GaitClass,
    classify,
    invariant_curve_test,
    return_map,
)

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
STRIDE = 2e-3  # m per return
RTOL, ATOL = 1e-4, 1e-6  # the defaults of classify
# Typical magnitudes of (θ1, θ2, ψ, θ̇1, θ̇2, φ̇, ψ̇) (rad, rad/s).
MAGNITUDE = np.array([0.3, 0.3, 0.1, 5.0, 5.0, 10.0, 1.0])


def _forward(n: int) -> np.ndarray:
    return STRIDE * np.arange(n)


def _tolerance(xi: np.ndarray) -> np.ndarray:
    return ATOL + RTOL * np.max(np.abs(xi), axis=0)


def _periodic(k: int, n: int, noise: float, seed: int = 0) -> np.ndarray:
    """n returns cycling through k distinct 7-D points, plus uniform noise of ``noise``
    tolerances (so two returns one period apart differ by at most 2·noise tolerances)."""
    rng = np.random.default_rng(seed)
    base = MAGNITUDE * rng.uniform(0.5, 1.0, size=(k, 7)) * rng.choice([-1.0, 1.0], size=(k, 7))
    xi = base[np.arange(n) % k]
    tol = ATOL + RTOL * np.max(np.abs(base), axis=0)
    return xi + noise * tol * rng.uniform(-1.0, 1.0, size=xi.shape)


def _embed(points: np.ndarray, seed: int = 1) -> np.ndarray:
    """Map planar (or lower-dimensional) points into 7-D with a random affine map."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(points.shape[1], 7)) * MAGNITUDE / 4.0
    return points @ a + MAGNITUDE * rng.uniform(-1.0, 1.0, size=7)


def _circle(n: int, rho: float = GOLDEN) -> np.ndarray:
    t = 2.0 * np.pi * (0.1 + rho * np.arange(n))
    return np.column_stack([np.cos(t), np.sin(t)])


def _delayed_logistic(n: int, r: float = 2.1, burn: int = 3000) -> np.ndarray:
    """x_{k+1} = r x_k (1 − x_{k−1}): an invariant circle (Neimark–Sacker) for r just above 2."""
    u, v = 0.5, 0.51
    out = np.empty((n, 2))
    for i in range(burn + n):
        u, v = r * u * (1.0 - v), u
        if i >= burn:
            out[i - burn] = u, v
    return out


def _logistic(n: int, r: float = 3.9, x0: float = 0.3, burn: int = 500) -> np.ndarray:
    x = x0
    out = np.empty(n)
    for i in range(burn + n):
        x = r * x * (1.0 - x)
        if i >= burn:
            out[i - burn] = x
    return out


def _henon(n: int, a: float = 1.4, b: float = 0.3, burn: int = 500) -> np.ndarray:
    u, v = 0.1, 0.1
    out = np.empty((n, 2))
    for i in range(burn + n):
        u, v = 1.0 - a * u * u + v, b * u
        if i >= burn:
            out[i - burn] = u, v
    return out


# --- period-k ------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 2, 3, 8])
def test_period_k_with_noise_below_tolerance(k):
    xi = _periodic(k, 200, noise=0.4)
    assert np.ptp(xi[k::k] - xi[:-k:k]) > 0.0  # the noise is really there
    g = classify(xi, _forward(len(xi)))
    assert (g.kind, g.period, g.label) == ("period-k", k, f"period-{k}")
    assert f"period {k}" in g.detail


@pytest.mark.parametrize("k", [1, 2, 3, 8])
def test_noise_above_tolerance_is_not_periodic(k):
    g = classify(_periodic(k, 200, noise=5.0), _forward(200))
    assert g.kind != "period-k"
    assert g.period == 0


def test_smallest_period_is_reported():
    """A period-2 sequence also repeats at lags 4, 6 and 8; the smallest lag wins."""
    g = classify(_periodic(2, 100, noise=0.0), _forward(100))
    assert g.period == 2
    assert "e_1 = " in g.detail and "e_2 = " in g.detail


@pytest.mark.parametrize("k", [1, 3, 8])
def test_drift_in_a_dropped_component(k):
    """ψ drifts 0.05 rad per stride (a turning gait): periodic once ψ is dropped."""
    xi = _periodic(k, 200, noise=0.4)
    xi[:, 2] += 0.05 * np.arange(len(xi))
    assert classify(xi, _forward(200)).kind != "period-k"
    g = classify(xi, _forward(200), drop=(2,))
    assert (g.kind, g.period) == ("period-k", k)


def test_rtol_scales_the_tolerance():
    xi = _periodic(2, 100, noise=5.0)  # 5 tolerances at rtol = 1e-4, 0.5 at rtol = 1e-3
    assert classify(xi, _forward(100)).kind != "period-k"
    assert classify(xi, _forward(100), rtol=1e-3, atol=1e-5).label == "period-2"


def test_period_9_is_not_period_up_to_8():
    xi = _periodic(9, 300, noise=0.4)
    g = classify(xi, _forward(300))
    assert (g.kind, g.period) == ("non-periodic", 0)
    assert "after 9 > k_max = 8 returns" in g.detail
    assert classify(xi, _forward(300), k_max=9).label == "period-9"


def test_long_period_off_any_curve_is_non_periodic():
    g = classify(_periodic(40, 400, noise=0.4), _forward(400))
    assert (g.kind, g.period) == ("non-periodic", 0)
    assert "after 40 > k_max = 8 returns" in g.detail


# --- quasi-periodic and chaotic ------------------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_golden_rotation_on_an_invariant_circle_is_quasi_periodic(seed):
    xi = _embed(_circle(400), seed)
    g = classify(xi, _forward(400))
    assert g.kind == "quasi-periodic", g.detail
    assert (g.label, g.period) == ("quasi-periodic", 0)
    assert "rotation number 0.38" in g.detail  # 1 − 0.618..., up to orientation


def test_noisy_invariant_circle_is_quasi_periodic():
    xi = _embed(_circle(400), 4)
    xi += 0.4 * _tolerance(xi) * np.random.default_rng(5).uniform(-1.0, 1.0, size=xi.shape)
    assert classify(xi, _forward(400)).kind == "quasi-periodic"


def test_distorted_invariant_curve_is_quasi_periodic():
    """The delayed logistic map's invariant curve: not a circle, nor a uniform rotation."""
    g = classify(_embed(_delayed_logistic(400)), _forward(400))
    assert g.kind == "quasi-periodic", g.detail


def test_two_invariant_circles_visited_in_turn_are_quasi_periodic():
    """A torus born from a period-2 gait: returns alternate between two closed curves."""
    c = _circle(200)
    planar = np.empty((400, 2))
    planar[0::2] = 0.5 * c + [3.0, 0.0]
    planar[1::2] = 0.5 * c[:, ::-1] + [-3.0, 1.0]
    g = classify(_embed(planar), _forward(400))
    assert g.kind == "quasi-periodic", g.detail
    assert "2 closed curves" in g.detail


def test_rational_rotation_is_periodic_not_quasi_periodic():
    g = classify(_embed(_circle(400, rho=3.0 / 7.0)), _forward(400))
    assert g.label == "period-7"


def test_long_period_round_a_curve_is_quasi_periodic():
    """A resonant torus: period 40 round a circle, its 40 points in rotation order."""
    g = classify(_embed(_circle(400, rho=17.0 / 40.0)), _forward(400))
    assert g.kind == "quasi-periodic", g.detail
    assert "after 40 > k_max = 8 returns" in g.detail


def test_small_invariant_circle_in_a_long_record_is_quasi_periodic():
    """A circle at most ~100 tolerances across comes back within tolerance after 233 returns."""
    xi = _embed(3e-3 * _circle(2000))
    assert np.max(np.ptp(xi, axis=0) / _tolerance(xi)) < 200.0
    g = classify(xi, _forward(2000))
    assert g.kind == "quasi-periodic", g.detail
    assert "after 233 > k_max = 8 returns" in g.detail


@pytest.mark.parametrize("r", [3.9, 3.7])
def test_logistic_chaos_is_non_periodic(r):
    s = _logistic(401, r)
    xi = _embed(np.column_stack([s[:-1], s[1:]]))
    g = classify(xi, _forward(400))
    assert g.kind == "non-periodic", g.detail
    assert "cyclic order" in g.detail


def test_logistic_chaos_on_a_line_is_non_periodic():
    xi = _embed(_logistic(400)[:, None])
    g = classify(xi, _forward(400))
    assert g.kind == "non-periodic"
    assert "do not span a plane" in g.detail


def test_henon_chaos_is_non_periodic():
    g = classify(_embed(_henon(400)), _forward(400))
    assert g.kind == "non-periodic", g.detail


def test_rotation_with_chaotic_radius_fills_a_band():
    """The angle rotates rigidly (order kept) but the radius is chaotic: a band, not a curve."""
    planar = _circle(400) * (1.0 + 0.3 * _logistic(400)[:, None])
    test = invariant_curve_test(planar / 1e-4)
    assert test.order == 1.0 and not test.passed
    g = classify(_embed(planar), _forward(400))
    assert g.kind == "non-periodic"
    assert "band" in g.detail


def test_band_is_not_taken_for_several_curves():
    """Sub-sequences of a band can each look like a curve; they must also lie apart."""
    planar = _circle(100) * (1.0 + 0.3 * _logistic(100)[:, None])
    xi = _embed(planar)
    assert all(invariant_curve_test(xi[i::3] / _tolerance(xi)).passed for i in range(3))
    g = classify(xi, _forward(100), transient=0)
    assert g.kind == "non-periodic", g.detail


def test_spiral_into_a_focus_is_not_quasi_periodic():
    """A slowly converging focus rotates rigidly but does not stay on a closed curve."""
    planar = _circle(100) * 0.99 ** np.arange(100)[:, None]
    g = classify(_embed(planar), _forward(100), transient=0)
    assert g.kind == "non-periodic", g.detail
    assert "band" in g.detail


def test_classification_is_deterministic():
    xi = _embed(_henon(300))
    assert classify(xi, _forward(300)) == classify(xi.copy(), _forward(300))


# --- direction -----------------------------------------------------------------------------


def test_backward_period_1():
    g = classify(_periodic(1, 100, noise=0.4), -_forward(100))
    assert (g.kind, g.period, g.label) == ("backward", 1, "backward")
    assert "net progress" in g.detail


def test_backward_quasi_periodic_has_no_period():
    g = classify(_embed(_circle(400)), -_forward(400))
    assert (g.kind, g.period) == ("backward", 0)


def test_backward_threshold():
    """Drifting back by less than the threshold (1e-4 m per return) is not backward."""
    xi = _periodic(2, 100, noise=0.0)
    assert classify(xi, -0.5e-4 * np.arange(100)).label == "period-2"
    assert classify(xi, -2e-4 * np.arange(100)).kind == "backward"
    assert classify(xi, -2e-4 * np.arange(100), backward_step=3e-4).label == "period-2"


def test_backward_uses_the_kept_returns_only():
    """Backward during the discarded transient, forward afterwards: not backward."""
    x = np.concatenate([-0.01 * np.arange(100), -0.99 + STRIDE * np.arange(100)])
    g = classify(_periodic(1, 200, noise=0.0), x)
    assert x[-1] < x[0] and g.label == "period-1"


# --- status and data -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("status", "kind"),
    [("fell", "fell"), ("stalled", "stalled"), ("failed", "failed")],
)
def test_status_takes_precedence(status, kind):
    xi = _periodic(1, 100, noise=0.0)
    g = classify(xi, _forward(100), status)
    assert (g.kind, g.period, g.label) == (kind, 0, kind)
    assert repr(status) in g.detail
    assert classify(xi[:3], _forward(3), status).kind == kind  # even with too few returns
    assert classify(xi, -_forward(100), status).kind == kind  # and when going backwards


def test_too_few_returns_is_transient():
    xi = _periodic(1, 20, noise=0.0)
    g = classify(xi, _forward(20), transient=0, min_returns=21)
    assert (g.kind, g.period) == ("transient", 0)
    assert "20 of 20 returns kept" in g.detail
    assert classify(xi, _forward(20), transient=0).label == "period-1"
    assert classify(xi, _forward(20)).kind == "transient"  # half discarded: 10 < 16
    assert classify(xi[:0], _forward(0)).kind == "transient"


def test_aperiodic_but_too_few_for_the_curve_test_is_transient():
    xi = _embed(_circle(MIN_CURVE_POINTS - 1))
    g = classify(xi, _forward(len(xi)), transient=0)
    assert g.kind == "transient"
    assert "too few" in g.detail
    assert classify(_embed(_circle(64)), _forward(64), transient=0).kind == "quasi-periodic"


def test_untestable_periods_are_transient():
    """With 10 returns lags 6..8 cannot be checked over two periods."""
    xi = _embed(_circle(10))
    g = classify(xi, _forward(10), transient=0, min_returns=4)
    assert g.kind == "transient"
    assert "periods 6..8" in g.detail


def _settling(n_transient: int, n_settled: int) -> np.ndarray:
    """Chaos (logistic map, embedded) for n_transient returns, then a period-2 gait."""
    s = _logistic(n_transient + 1)
    chaos = _embed(np.column_stack([s[:-1], s[1:]]))
    return np.concatenate([chaos, _periodic(2, n_settled, noise=0.4)])


def test_transient_fraction_is_honoured():
    xi = _settling(200, 100)
    x = _forward(300)
    assert classify(xi, x).kind == "non-periodic"  # 0.5 keeps 50 chaotic returns
    assert classify(xi, x, transient=0.7).label == "period-2"  # 0.7 keeps returns 210..299
    assert classify(xi, x, transient=200).label == "period-2"
    assert classify(xi, x, transient=190).kind == "non-periodic"
    assert "90 of 300 returns kept" in classify(xi, x, transient=0.7).detail


def test_float_transient_fraction_floors():
    xi = _periodic(1, 33, noise=0.0)
    assert "17 of 33 returns kept" in classify(xi, _forward(33)).detail  # ⌊0.5·33⌋ = 16 dropped


# --- validation ----------------------------------------------------------------------------


def _good():
    return _periodic(1, 40, noise=0.0), _forward(40)


@pytest.mark.parametrize(
    ("sections", "x", "match"),
    [
        (np.full((40, 7), np.nan), _forward(40), "sections must be finite"),
        (np.full((40, 7), np.inf), _forward(40), "sections must be finite"),
        (_good()[0], np.r_[_forward(39), np.nan], "x must be finite"),
        (_good()[0], _forward(39), "40 returns but x has 39"),
        (_good()[0][:, 0], _forward(40), "shape"),
        (_good()[0], _forward(40)[:, None], "x must have shape"),
        (np.zeros((40, 0)), _forward(40), "shape"),
    ],
)
def test_invalid_arrays_raise(sections, x, match):
    with pytest.raises(ValueError, match=match):
        classify(sections, x)


def test_one_non_finite_entry_is_located():
    xi, x = _good()
    xi[5, 3] = np.nan
    with pytest.raises(ValueError, match="return 5, component 3"):
        classify(xi, x, "fell")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"status": "walking"},
        {"transient": -1},
        {"transient": 1.0},
        {"transient": -0.1},
        {"transient": True},
        {"transient": "0.5"},
        {"k_max": 0},
        {"k_max": 2.0},
        {"rtol": -1e-4},
        {"rtol": math.nan},
        {"atol": 0.0},
        {"min_returns": 1},
        {"drop": (7,)},
        {"drop": (-1,)},
        {"drop": tuple(range(7))},
        {"backward_step": -1e-4},
    ],
)
def test_invalid_options_raise(kwargs):
    xi, x = _good()
    with pytest.raises(ValueError):
        classify(xi, x, **kwargs)


def test_gait_class_checks_its_fields():
    assert GaitClass("period-k", 3).label == "period-3"
    assert GaitClass("backward", 2).label == "backward"
    for kind, period in [("walking", 0), ("period-k", 0), ("quasi-periodic", 2), ("fell", 1)]:
        with pytest.raises(ValueError):
            GaitClass(kind, period)


def test_return_map_pairs_successive_returns():
    xi = _embed(_circle(50))
    a, b = return_map(xi, 3)
    assert a.shape == b.shape == (49,)
    np.testing.assert_array_equal(a, xi[:-1, 3])
    np.testing.assert_array_equal(b, xi[1:, 3])
    for bad in (7, -1, 1.5, True):
        with pytest.raises(ValueError):
            return_map(xi, bad)
    with pytest.raises(ValueError, match="finite"):
        return_map(np.full((5, 7), np.nan), 0)
