"""The paper's settings (`bigfoot_gym.actuation.paper`): constants, `PulseSetting`, schemes."""

from __future__ import annotations

import dataclasses
import math
import pickle
import subprocess
import sys

import pytest

from bigfoot_gym.actuation import ConstantPulseWave, HeelStrike, make_scheme, paper, pulse_height
from bigfoot_gym.actuation.paper import PulseSetting

DEG = math.pi / 180


def test_the_constants_are_the_papers_in_si():
    assert paper.PHI_M == math.radians(60.0) and paper.PSI_M == math.radians(20.0)
    assert paper.T_OFF == 0.06 and paper.SLOPE_STEP == math.radians(0.5)
    assert paper.PULSE_LENGTHS == (5e-3, 22.5e-3, 40e-3)
    assert paper.PULSE_AREAS == (2e-3, 4e-3, 6e-3, 8e-3, 10e-3)
    assert len(paper.GRID_MS) == 15 and paper.GRID_MS[:2] == ((5.0, 2.0), (5.0, 4.0))
    assert set(paper.GRID_MS) == {(pl, pa) for pl in (5, 22.5, 40) for pa in (2, 4, 6, 8, 10)}
    assert paper.EXPERIMENT_PULSE_LENGTH == 0.3 and paper.EXPERIMENT_P_M == 0.33
    ref = paper.REFERENCE
    assert (ref.phi_m, ref.psi_m, ref.pulse_length, ref.pulse_area) == (
        paper.PHI_M,
        paper.PSI_M,
        22.5e-3,
        10e-3,
    )
    assert paper.SCHEMES == ("heel-strike", "constant-pulse-wave")


def test_the_constants_load_without_the_compiled_core():
    code = (
        "import sys; import bigfoot_gym.actuation.paper, bigfoot_gym.cli; "
        "assert 'numba' not in sys.modules, 'numba imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------ PulseSetting
@pytest.mark.parametrize(
    ("field", "value", "unit"),
    [
        ("phi_m", 1.6, "rad"),
        ("phi_m", math.nan, "rad"),
        ("psi_m", -3.2, "rad"),
        ("pulse_length", 0.0, "s"),
        ("pulse_length", 11.0, "s"),
        ("pulse_area", -1e-3, "s"),
        ("pulse_area", math.inf, "s"),
        ("t_off", -1e-3, "s"),
        ("t_off", 10.5, "s"),
    ],
)
def test_an_out_of_range_field_is_named_with_its_unit(field, value, unit):
    with pytest.raises(ValueError, match=rf"^{field} = .* {unit} is outside"):
        dataclasses.replace(paper.REFERENCE, **{field: value})


def test_a_height_must_be_positive_and_a_setting_is_frozen():
    with pytest.raises(ValueError, match=r"^P_m = 0\.0 \(dimensionless\) is outside"):
        PulseSetting.from_height(paper.PHI_M, paper.PSI_M, 0.0, 22.5e-3)
    with pytest.raises(ValueError, match="pulse_length"):
        PulseSetting.from_height(paper.PHI_M, paper.PSI_M, 0.5, -1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.REFERENCE.phi_m = 0.0
    with pytest.raises(TypeError):
        PulseSetting(paper.PHI_M, paper.PSI_M, 22.5e-3)  # the area is required


def test_the_height_is_the_area_over_the_length_or_the_one_given():
    s = PulseSetting(1.0, 0.3, 22.5e-3, 10e-3, 0.05)
    assert s.P_m == pulse_height(22.5e-3, 10e-3) == 10e-3 / 22.5e-3
    h = PulseSetting.from_height(1.0, 0.3, 10 / 22.5, 22.5e-3)
    assert h.P_m == 10 / 22.5 != s.P_m  # kept exactly, not recomputed from the area
    assert h.pulse_area == 10 / 22.5 * 22.5e-3 and h.t_off == paper.T_OFF
    longer = dataclasses.replace(s, pulse_length=40e-3)
    assert longer.pulse_area == s.pulse_area and longer.P_m == 10e-3 / 40e-3
    assert pickle.loads(pickle.dumps(h)) == h and pickle.loads(pickle.dumps(h)).P_m == h.P_m


def test_paper_units_round_trip():
    s = PulseSetting(50 * DEG, -15 * DEG, 30e-3, 8e-3, 45e-3)
    u = s.paper_units()
    assert u == pytest.approx(
        {
            "phi_m_deg": 50.0,
            "psi_m_deg": -15.0,
            "P_m": 8 / 30,
            "pulse_length_ms": 30.0,
            "pulse_area_ms": 8.0,
            "t_off_ms": 45.0,
        },
        rel=1e-14,
    )
    back = PulseSetting.from_paper_units(u)  # read by its height
    assert back.P_m == s.P_m and back.pulse_length == s.pulse_length and back.t_off == s.t_off
    assert (back.phi_m, back.psi_m, back.pulse_area) == pytest.approx(
        (s.phi_m, s.psi_m, s.pulse_area), rel=1e-14
    )
    # a record in paper units among other entries, without a height: read by its area
    task = {"scheme": "heel-strike", "phi_m_deg": 60.0, "psi_m_deg": 20.0, "step_deg": 0.5}
    task |= {"pulse_length_ms": 22.5, "pulse_area_ms": 10.0, "t_off_ms": None}
    assert PulseSetting.from_paper_units(task) == paper.REFERENCE
    with pytest.raises(KeyError):
        PulseSetting.from_paper_units({"phi_m_deg": 60.0})


def test_schemes_built_from_a_setting_equal_the_ones_built_by_hand():
    s = PulseSetting(60 * DEG, 20 * DEG, 22.5e-3, 10e-3, 50e-3)
    hs = make_scheme("heel-strike", s, psi_d=5 * DEG)
    assert hs == HeelStrike(60 * DEG, 20 * DEG, 22.5e-3, 10e-3, psi_d=5 * DEG)
    assert hs.P_m == s.P_m and hs.pulse_area == s.pulse_area
    wave = make_scheme("constant-pulse-wave", s)
    assert wave == ConstantPulseWave(60 * DEG, 20 * DEG, 22.5e-3, 10e-3, 50e-3)
    assert wave.period == 2 * (22.5e-3 + 50e-3)
    for t in (0.0, 0.01, 0.03, 0.08, 0.2):
        assert wave.command(t, None, 0) == ConstantPulseWave(
            60 * DEG, 20 * DEG, 22.5e-3, 10e-3, 50e-3
        ).command(t, None, 0)
    with pytest.raises(ValueError, match="heel-strike, constant-pulse-wave"):
        make_scheme("zigzag", s)
