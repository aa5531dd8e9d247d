"""The two backends through outer-edge episodes: the same switches, the same falls.

The compiled core and the scipy reference (its own numpy kinematics of the edge, its own
tipping margin and event handling) on robots with narrow feet (4.2 mm: edge at 31.7°, static
tipping near 50.6°): a roll onto the edge and back, a field that tips the robot over, and the
same under the Coulomb law, sliding unloaded on the edge before it leaves the ground.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bigfoot_gym import BigFootParams, simulate
from bigfoot_gym.actuation.schedules import ConstantField
from bigfoot_gym.sim import core

NARROW = dataclasses.replace(BigFootParams(), foot_outer=4.2e-3)
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def switches(tr):
    """(time, new state's name) at each change of the recorded contact state."""
    k = np.nonzero(np.diff(tr.mode))[0] + 1
    return [(float(tr.t[i]), core.MODE_NAMES[tr.mode[i]]) for i in k]


CASES = {
    # onto leg A's edge with a spin and back: c -> e -> c -> a -> stance switches
    "onto-and-back": (NARROW, None, [0.1, -0.2, 0.45, 0.3, 1.0, -0.5, 9.0, 0.4], 0.12),
    # a held field at 60° elevation, past the tipping angle: over the edge
    "tipped": (NARROW, ConstantField(1.0, math.radians(60), 0.0), None, 0.2),
    # the field turned 180° in yaw, with the Coulomb law (stick-slip slots on the edge): it slides
    # on the edge (mu = inf: unloaded) and leaves the ground as it goes over
    "tipped-coulomb": (
        dataclasses.replace(NARROW, friction_model="coulomb"),
        ConstantField(1.0, math.radians(60), math.pi),
        None,
        0.2,
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_the_backends_agree_through_an_edge_episode(case):
    params, field, initial, t_end = CASES[case]
    a = simulate(params, field, t_end=t_end, initial=initial, **TIGHT)
    b = simulate(params, field, t_end=t_end, initial=initial, backend="scipy")
    sa, sb = switches(a), switches(b)
    assert [n for _, n in sa] == [n for _, n in sb]
    assert {"e", "f"} & {n for _, n in sa}
    np.testing.assert_allclose([t for t, _ in sa], [t for t, _ in sb], atol=1e-7)
    assert a.status == b.status
    assert [e for _, e in a.events] == [e for _, e in b.events]
    np.testing.assert_allclose([t for t, _ in a.events], [t for t, _ in b.events], atol=1e-7)
    scale = np.abs(a.state).max(axis=0) + 1e-9
    assert np.max(np.abs(a.state[-1] - b.state[-1]) / scale) < 1e-5
    assert a.status == ("ok" if case == "onto-and-back" else "fell")
