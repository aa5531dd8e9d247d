"""Tests of BigFootParams: defaults, validation messages, derived quantities, flat layout."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bigfoot_gym.model import doc_table
from bigfoot_gym.model import params as params_module
from bigfoot_gym.model.params import (
    FIELD_FRAME_CODES,
    LEG_DAMPING_CODES,
    N_PARAMS,
    P_FIELD_FRAME,
    P_LEG_DAMPING,
    PARAM_NAMES,
    PROVENANCES,
    BigFootParams,
)

FIELDS = {f.name: f for f in dataclasses.fields(BigFootParams)}
OPTIONS = [name for name, f in FIELDS.items() if "allowed" in f.metadata]
# Fields whose validity does not depend on other fields (no L < H_B, no triangle inequality).
INDEPENDENT = [name for name in PARAM_NAMES if not name.startswith(("I_", "L", "H_B"))]


def _bad_value_raises(name, value):
    unit = FIELDS[name].metadata["unit"]
    with pytest.raises(ValueError) as info:
        dataclasses.replace(BigFootParams(), **{name: value})
    message = str(info.value)
    assert f"BigFootParams.{name}" in message
    assert unit in message
    return message


def test_defaults_are_valid_and_documented():
    p = BigFootParams()
    assert p.m_A == p.m_B  # the calibration keeps the legs alike
    assert p.m_total == pytest.approx(0.3e-3)
    assert p.field_frame == "platform"
    assert p.leg_damping == "absolute"
    for name, f in FIELDS.items():
        assert f.metadata["provenance"] in PROVENANCES, name
        assert f.metadata["doc"], name
        if name in PARAM_NAMES:
            assert f.metadata["unit"], name
            assert f.metadata["min"] <= getattr(p, name) <= f.metadata["max"], name
        else:
            assert getattr(p, name) in f.metadata["allowed"], name


def test_field_order_and_names():
    assert PARAM_NAMES[:3] == ("m_A", "m_B", "m_C")
    assert list(FIELDS)[-3:] == ["field_frame", "leg_damping", "friction_model"]
    assert len(PARAM_NAMES) + len(OPTIONS) == len(FIELDS) == N_PARAMS


def test_index_constants_match_names():
    for i, name in enumerate(PARAM_NAMES):
        assert getattr(params_module, f"P_{name}") == i, name
    assert P_FIELD_FRAME == len(PARAM_NAMES)
    assert P_LEG_DAMPING == len(PARAM_NAMES) + 1
    assert params_module.P_FRICTION_MODEL == len(PARAM_NAMES) + 2
    assert N_PARAMS == len(PARAM_NAMES) + 3


@pytest.mark.parametrize("name", list(FIELDS))
def test_replace_works_for_every_field(name):
    p = BigFootParams()
    f = FIELDS[name]
    if name in OPTIONS:
        new = next(a for a in f.metadata["allowed"] if a != getattr(p, name))
    else:
        # A nearby value inside the bounds that keeps L < H_B and the triangle inequalities.
        old = getattr(p, name)
        new = min(old * 1.01, f.metadata["max"]) if old > 0 else f.metadata["min"] + 1e-9
        if name.startswith("I_"):
            new = old * 0.999
    q = dataclasses.replace(p, **{name: new})
    assert getattr(q, name) == new
    for other in FIELDS:
        if other != name:
            assert getattr(q, other) == getattr(p, other)


def test_ints_are_coerced_to_float():
    p = BigFootParams(g=10, L_G=0)
    assert type(p.g) is float and p.g == 10.0
    assert type(p.L_G) is float
    assert type(BigFootParams(g=np.float32(9.5)).g) is float


def test_derived_geometry():
    p = BigFootParams()
    assert p.H == pytest.approx(math.sqrt(p.H_B**2 - p.L**2), rel=1e-15)
    assert p.alpha == pytest.approx(math.asin(p.L / p.H_B), rel=1e-15)
    # The inner-edge circle, the offset and the sole radius form a right triangle.
    assert p.H == pytest.approx(p.H_B * math.cos(p.alpha), rel=1e-12)
    assert p.L == pytest.approx(p.H_B * math.sin(p.alpha), rel=1e-12)
    assert p.m_total == pytest.approx(0.3e-3, rel=1e-12)
    q = dataclasses.replace(p, L=3e-3, H_B=5e-3, foot_outer=4e-3)
    assert q.H == pytest.approx(4e-3, rel=1e-12)
    assert q.H_o == pytest.approx(3e-3, rel=1e-12)
    assert q.edge_angle == pytest.approx(math.asin(0.8), rel=1e-15)
    # The outer edge lies outboard of the inner edge: further up the sphere.
    assert p.edge_angle > p.alpha and p.H_o < p.H


def test_foot_outer_must_lie_between_the_inner_face_and_the_sphere():
    p = BigFootParams()
    for bad in (p.L, 0.5 * p.L, p.H_B, 2 * p.H_B):
        with pytest.raises(ValueError, match="foot_outer"):
            dataclasses.replace(p, foot_outer=bad)


def test_tipping_angle_is_where_the_centre_of_mass_lies_over_the_outer_edge():
    """The static tipping angle against an independent construction of the pose.

    The robot (legs vertical) is turned by φ about the shaft centre D in the lateral plane;
    at the tipping angle the centre of mass and the outer edge's lowest point lie on one
    vertical, and the edge point is the lowest point of the edge circle.
    """
    p = dataclasses.replace(BigFootParams(), foot_outer=4.2e-3, m_A=0.11e-3, m_B=0.09e-3)
    for foot, side in (("A", -1.0), ("B", 1.0)):
        phi = p.tipping_angle(foot)
        assert 0.0 < phi < math.pi / 2
        # body-frame points (lateral along the shaft axis, vertical); A's side is lateral < 0
        masses = (p.m_A, p.m_B, p.m_C)
        lat = (-p.L_G, p.L_G, 0.0)
        com = np.array([np.dot(masses, lat), -p.H_G * (p.m_A + p.m_B)]) / p.m_total
        # the edge circle of radius H_o at lateral side*foot_outer: its lowest point after the
        # turn that brings that side down by phi
        c, s = math.cos(phi), math.sin(phi)
        rot = np.array([[c, side * s], [-side * s, c]])  # side -1: A goes down for phi > 0
        angles = np.linspace(-math.pi, math.pi, 200001)
        circle = np.stack([np.full_like(angles, side * p.foot_outer), p.H_o * np.cos(angles)])
        world = rot @ circle
        low = world[:, np.argmin(world[1])]
        g = rot @ com
        assert g[0] == pytest.approx(low[0], abs=1e-8)
        # and a little less roll leaves the centre of mass inboard (restoring)
        rot2 = np.array(
            [
                [math.cos(phi - 0.05), side * math.sin(phi - 0.05)],
                [-side * math.sin(phi - 0.05), math.cos(phi - 0.05)],
            ]
        )
        w2 = rot2 @ circle
        low2 = w2[:, np.argmin(w2[1])]
        assert side * ((rot2 @ com)[0] - low2[0]) < 0.0


# Fields whose ideal limit is +inf (an allowed value).
INFINITE = [name for name in PARAM_NAMES if FIELDS[name].metadata["infinite"]]


@pytest.mark.parametrize("name", PARAM_NAMES)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(name, value):
    if value == math.inf and name in INFINITE:
        return  # accepted: test_infinite_limit_accepted
    assert "not finite" in _bad_value_raises(name, value)


def test_infinite_limit_accepted():
    assert INFINITE == ["coil_cutoff_hz", "mu"]
    for name in INFINITE:
        p = dataclasses.replace(BigFootParams(), **{name: math.inf})
        assert getattr(p, name) == math.inf
        assert p.to_array()[getattr(params_module, f"P_{name}")] == math.inf


def test_excluded_lower_bound_rejected():
    positive = [name for name in PARAM_NAMES if FIELDS[name].metadata["positive"]]
    assert "coil_cutoff_hz" in positive and "mu" in positive
    for name in positive:
        lo = FIELDS[name].metadata["min"]
        message = _bad_value_raises(name, lo)
        assert f"outside ({lo!r}," in message
    with pytest.raises(ValueError, match=r"coil_cutoff_hz = -5.0 Hz is outside \(0.0, inf\]"):
        BigFootParams(coil_cutoff_hz=-5.0)
    assert BigFootParams(coil_cutoff_hz=5.0).coil_cutoff_hz == 5.0


@pytest.mark.parametrize("name", PARAM_NAMES)
def test_below_min_rejected(name):
    lo = FIELDS[name].metadata["min"]
    bad = lo - max(abs(lo), 1e-3) * 0.5
    message = _bad_value_raises(name, bad)
    assert "outside" in message or "must be" in message


@pytest.mark.parametrize("name", [n for n in PARAM_NAMES if n not in INFINITE])
def test_above_max_rejected(name):
    hi = FIELDS[name].metadata["max"]
    message = _bad_value_raises(name, hi * 1.5 + 1e-3)
    assert "outside" in message


@pytest.mark.parametrize("name", PARAM_NAMES)
@pytest.mark.parametrize("value", [True, "1.0", None, 1j])
def test_non_real_rejected(name, value):
    assert "not a real number" in _bad_value_raises(name, value)


def test_out_of_range_message_format():
    with pytest.raises(ValueError) as info:
        BigFootParams(m_A=-1.0)
    assert str(info.value) == "BigFootParams.m_A = -1.0 kg is outside [1e-06, 0.01]"


@pytest.mark.parametrize("L", [8e-3, 9e-3])
def test_L_not_below_H_B_rejected(L):
    with pytest.raises(ValueError, match=r"BigFootParams\.L = .* m must be < H_B = 0\.008 m"):
        BigFootParams(L=L)


@pytest.mark.parametrize("body", ["A", "B", "C"])
@pytest.mark.parametrize("axis", ["xx", "yy", "zz"])
def test_triangle_inequality_violation_rejected(body, axis):
    p = BigFootParams()
    name = f"I_{body}_{axis}"
    others = sum(getattr(p, f"I_{body}_{a}") for a in ("xx", "yy", "zz") if a != axis)
    with pytest.raises(ValueError, match=rf"BigFootParams\.{name} = .* kg\*m\^2 must be <="):
        dataclasses.replace(p, **{name: others * 1.01})
    # Equality (a flat body) is allowed.
    dataclasses.replace(p, **{name: others})


@pytest.mark.parametrize("name", OPTIONS)
@pytest.mark.parametrize("value", ["", "Platform", "lab", 0, None])
def test_bad_option_rejected(name, value):
    with pytest.raises(ValueError) as info:
        dataclasses.replace(BigFootParams(), **{name: value})
    message = str(info.value)
    assert f"BigFootParams.{name}" in message
    for allowed in FIELDS[name].metadata["allowed"]:
        assert repr(allowed) in message


@given(data=st.data())
def test_any_value_in_bounds_accepted_and_outside_rejected(data):
    name = data.draw(st.sampled_from(INDEPENDENT))
    lo, hi = FIELDS[name].metadata["min"], FIELDS[name].metadata["max"]
    value = data.draw(st.floats(allow_nan=False, allow_infinity=False, width=64))
    excluded = FIELDS[name].metadata["positive"] and value == lo
    if lo <= value <= hi and (value > 0 or not name.startswith("m_")) and not excluded:
        assert getattr(BigFootParams(**{name: value}), name) == value
    else:
        with pytest.raises(ValueError, match=rf"BigFootParams\.{name} = "):
            BigFootParams(**{name: value})


def test_to_array_layout_and_codes():
    p = BigFootParams()
    a = p.to_array()
    assert a.dtype == np.float64
    assert a.shape == (N_PARAMS,)
    for i, name in enumerate(PARAM_NAMES):
        assert a[i] == getattr(p, name)
    assert a[P_FIELD_FRAME] == 0.0
    assert a[P_LEG_DAMPING] == 0.0
    b = dataclasses.replace(p, field_frame="space", leg_damping="relative").to_array()
    assert b[P_FIELD_FRAME] == 1.0 == FIELD_FRAME_CODES["space"]
    assert b[P_LEG_DAMPING] == 1.0 == LEG_DAMPING_CODES["relative"]


def test_frozen():
    p = BigFootParams()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.L = 1e-3
    assert hash(p) == hash(BigFootParams())


def test_describe():
    rows = BigFootParams.describe()
    assert [r["name"] for r in rows] == list(FIELDS)
    for row in rows:
        assert set(row) == {
            "name",
            "value",
            "unit",
            "min",
            "max",
            "positive",
            "allowed",
            "provenance",
            "doc",
        }
    by_name = {r["name"]: r for r in rows}
    assert by_name["L"]["value"] == BigFootParams().L
    assert by_name["L"]["unit"] == "m"
    assert by_name["H_B"]["provenance"] == "measured"
    assert by_name["field_frame"]["allowed"] == ["platform", "space"]
    assert by_name["field_frame"]["min"] is None
    assert by_name["coil_cutoff_hz"]["positive"] and not by_name["L"]["positive"]
    custom = BigFootParams.describe(BigFootParams(L=2e-3))
    assert {r["name"]: r["value"] for r in custom}["L"] == 2e-3


# ----------------------------------------------------------------------------- docs/model.md
def test_model_doc_parameter_table_is_the_generated_one():
    """The committed table of docs/model.md equals the one generated from the dataclass."""
    text = doc_table.MODEL_DOC.read_text()
    assert doc_table.replace_block(text, doc_table.parameter_table()) == text, (
        "docs/model.md's parameter table is stale: run `python -m bigfoot_gym.model.doc_table`"
    )


def test_parameter_table_rows_come_from_the_metadata():
    table = doc_table.parameter_table()
    rows = table.splitlines()[2:]
    assert [r.split(" | ")[0] for r in rows] == [f"| `{name}`" for name in FIELDS]
    by_name = {r.split(" | ")[0][3:-1]: r.split(" | ") for r in rows}
    p = BigFootParams()
    assert by_name["c_r2"][1] == f"{p.c_r2:.3e}".replace("e-07", "e-7")
    assert by_name["I_A_yy"][2] == "kg·m²"
    assert by_name["L"][3] == "[1e-4, 2e-2]"
    assert by_name["friction_model"][3] == "tanh / coulomb"
    assert "\\|theta\\|" in by_name["pitch_limit"][5]  # a pipe in the text does not split the row
    other = doc_table.parameter_table(dataclasses.replace(p, c_r2=1.25e-7))
    assert "| `c_r2` | 1.25e-7 |" in other


def test_doc_table_command_rewrites_and_checks(tmp_path):
    page = tmp_path / "model.md"
    page.write_text(f"intro\n{doc_table.BEGIN}\nold table\n{doc_table.END}\nrest\n")
    assert doc_table.main([str(page), "--check"]) == 1
    assert "old table" in page.read_text()
    assert doc_table.main([str(page)]) == 0
    assert page.read_text() == (
        f"intro\n{doc_table.BEGIN}\n{doc_table.parameter_table()}{doc_table.END}\nrest\n"
    )
    assert doc_table.main([str(page), "--check"]) == 0
    page.write_text("no markers\n")
    with pytest.raises(ValueError):
        doc_table.main([str(page)])
