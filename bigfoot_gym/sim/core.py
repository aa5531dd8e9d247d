"""The compiled core of the hybrid simulator, in one namespace.

Pure numba functions of arrays (no RNG, no Python objects), each piece in its own module:

| module | piece |
|---|---|
| `layout` | state indices, contact states, events, solver options, scratch-array regions |
| `field` | the field vector and its torques on the shaft magnets |
| `kinematics` | coordinates, velocity maps and speeds of the contact states |
| `friction` | the friction laws (regularised tanh, exact Coulomb), joint damping |
| `dynamics` | the state derivative, the ground force, the energy |
| `free` | flight and sliding on one foot: the floating base |
| `ds_slide` | the friction cone of double support, and sliding on both feet |
| `impact` | the plastic impact map |
| `guards` | the event functions of each contact state |
| `integrator` | Dormand–Prince 5(4), dense output, event location |
| `contacts` | what a run reports of its contacts (impulses, normal forces, states) |
| `hybrid` | `advance` and its `transition` table |

This module re-exports their public names, so that callers can write ``core.advance`` and
``core.MODE_DS``; the definitions live in the modules above.
"""

from __future__ import annotations

from bigfoot_gym.sim.contacts import reset_contact_stats
from bigfoot_gym.sim.dynamics import (
    base_heights,
    contact_force,
    contact_forces,
    energies,
    energy,
    rhs,
)
from bigfoot_gym.sim.field import (
    coil_after,
    coil_vector,
    field_at,
    field_record,
    field_vector,
    magnetic_torque,
    segment_fields,
)
from bigfoot_gym.sim.free import deriv_free, lift_off, take_off
from bigfoot_gym.sim.friction import deriv, friction_init, friction_release, slot_coef, slot_index
from bigfoot_gym.sim.guards import gap, guards, landing_state, restick_margin
from bigfoot_gym.sim.hybrid import advance, enter_mode, transition
from bigfoot_gym.sim.impact import impact_project
from bigfoot_gym.sim.kinematics import (
    alpha_of,
    fill_B,
    fill_q,
    fill_rates,
    fill_u,
    mode_from_phi,
)
from bigfoot_gym.sim.layout import *  # noqa: F403  (every name of the layout)
from bigfoot_gym.sim.layout import __all__ as _layout_all

__all__ = [
    *_layout_all,
    "advance",
    "alpha_of",
    "base_heights",
    "coil_after",
    "coil_vector",
    "contact_force",
    "contact_forces",
    "deriv",
    "deriv_free",
    "energies",
    "energy",
    "enter_mode",
    "field_at",
    "field_record",
    "field_vector",
    "fill_B",
    "fill_q",
    "fill_rates",
    "fill_u",
    "friction_init",
    "friction_release",
    "gap",
    "guards",
    "impact_project",
    "landing_state",
    "lift_off",
    "magnetic_torque",
    "mode_from_phi",
    "reset_contact_stats",
    "restick_margin",
    "rhs",
    "segment_fields",
    "slot_coef",
    "slot_index",
    "take_off",
    "transition",
]
