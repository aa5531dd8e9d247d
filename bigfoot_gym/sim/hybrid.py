"""The hybrid step: integrate a contact state until its first event, then switch.

`advance` reads as a loop over named pieces: a Dormand–Prince step (`integrator`), the guards
at its end (`guards`), the location of the earliest crossing on the dense output, and the
`transition` table, which applies the event's reset and names the next contact state. The
`contacts` hooks note, on the way, what the contacts did (forces, impulses, states).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bigfoot_gym.model.params import P_k_m, P_mu, P_slow_slip_speed
from bigfoot_gym.sim.contacts import friction_ratio, note_impulse, note_mode, note_step
from bigfoot_gym.sim.ds_slide import (
    deriv_dss,
    dss_begin,
    dss_enter,
    dss_release,
    foot_stick,
    slips,
    stuck_foot,
)
from bigfoot_gym.sim.dynamics import rhs_row, slide_begin
from bigfoot_gym.sim.field import coil_after, field_at, field_record
from bigfoot_gym.sim.free import deriv_free, lift_off, slide_release, slip_speed, take_off
from bigfoot_gym.sim.friction import (
    deriv_coulomb,
    ds_friction_event,
    friction_init,
    friction_release,
    quiescent,
    slot_index,
)
from bigfoot_gym.sim.guards import guard_lines, guards, landing_state
from bigfoot_gym.sim.impact import impact_project, outside_cone, sliding_impact
from bigfoot_gym.sim.integrator import (
    ON_GUARD,
    dense,
    dense_poly,
    dense_reach,
    dp_step,
    error_norm,
    first_root,
    guards_at,
    locate,
)
from bigfoot_gym.sim.kinematics import alpha_of, edge_of
from bigfoot_gym.sim.layout import (
    EV_BUFFER,
    EV_DS_ENTER,
    EV_DS_EXIT,
    EV_EDGE,
    EV_FAIL_EVENTS,
    EV_FAIL_NONFINITE,
    EV_FAIL_STEP,
    EV_FAIL_STEPS,
    EV_FALL,
    EV_FLIGHT_TIMEOUT,
    EV_FRICTION,
    EV_IMPACT,
    EV_LIFTOFF,
    EV_SLIDE,
    EV_STICK,
    EV_TIME,
    EV_TOUCHDOWN,
    F_START,
    F_T0,
    F_TARGET,
    F_TAU,
    FS_FOOT_B,
    FS_SLOT,
    G_CONE,
    G_FRICTION,
    G_SLOT,
    G_TIP,
    I_DPHI,
    I_DTH1,
    I_DX,
    I_DY,
    I_DZ,
    I_PHI,
    I_PSI,
    I_Z,
    MAX_STICKS,
    MODE_A,
    MODE_B,
    MODE_C,
    MODE_D,
    MODE_DS,
    MODE_DSS,
    MODE_E,
    MODE_F,
    MODE_FLIGHT,
    MODE_SA,
    N_FIELD,
    N_FS,
    N_GUARDS,
    N_Y,
    N_YC,
    O_ATOL,
    O_DS_INTERVAL,
    O_DS_SPEED,
    O_FIXED,
    O_H0,
    O_HMAX,
    O_HMIN,
    O_MAXEVENTS,
    O_MAXFLIGHT,
    O_MAXSTEPS,
    O_RTOL,
    PH_FAST,
    PH_ONE,
    PH_SLOW,
    PH_STUCK,
    S_AIRTIME,
    S_COIL,
    S_H,
    S_MODE_PRE,
    S_REJECTED,
    S_RHS,
    S_SLIP,
    S_STEPS,
    S_STICKS,
    S_T_IMPACT,
    S_T_LIFT,
    S_T_STICK,
    SLIP_STOP,
    STICK_CHATTER,
    STOP_DS,
    STOP_EDGE,
    STOP_FLIGHT,
    STOP_FRICTION,
    STOP_IMPACT,
    W_DSS,
    W_HOLD,
    W_SIZE,
    geometry_of,
    is_slide,
)

_HOLD = W_HOLD[0]


@njit(cache=True)
def enter_mode(y, mode, p):
    """Snap the state onto the guard surface it was switched at (removes roundoff drift)."""
    if mode == MODE_DS or mode == MODE_DSS:
        y[I_PHI] = 0.0
        y[I_DPHI] = 0.0


@njit(cache=True)
def _plastic_onto(y, mode, target, p, w, state, cone):
    """The plastic impact map from ``mode`` onto the rolling state ``target``, y in place.

    A touchdown or a sliding foot that sticks; its impulse is noted. With ``cone`` and a
    finite ``mu``, an impulse outside the friction cone is replaced by the sliding impact
    (`impact.sliding_impact`) and the foot slides on. Returns the new contact state, or −1
    if the map failed.
    """
    y_in = y.copy()
    if not impact_project(y_in, mode, target, p, w, y):
        return -1
    new_mode = target
    if cone and outside_cone(p, w):
        if not sliding_impact(y_in, mode, target, p, w, y):
            return -1
        new_mode = MODE_SA + target
    note_impulse(w, state)
    return new_mode


@njit(cache=True)
def _to_slide(y, mode, p, w):
    """A rolling single-support state y starts to slide on its geometry, in place.

    q, q̇ continuous: Ẋ, Ẏ become states (the rolling state's rates), Z and Ż slots 0.
    """
    yf = y.copy()
    take_off(yf, mode, p, w)
    y[I_DX] = yf[I_DX]
    y[I_DY] = yf[I_DY]
    y[I_Z] = 0.0
    y[I_DZ] = 0.0
    return MODE_SA + mode


@njit(cache=True)
def transition(y, mode, kev, t, p, beta, b, opts, state, w, fs, y_pre):
    """The transition table: what guard ``kev`` of contact state ``mode`` means at y.

    Applies the event's reset to y in place: a friction slot sticks or slips (``fs``), an
    edge switch snaps φ onto ±α, a stance switch at φ = 0 runs the plastic impact map (the
    pre-impact state into ``y_pre``) onto the other foot, or onto double support when the
    rocking has died out (Zeno: a slow or too early impact; ``state[S_T_IMPACT]`` keeps the
    last impact time).

    A normal force that reaches zero lifts the robot into flight, or lets the foot slide
    without load where flight would sink (`free.lift_off`); a sliding foot whose λ reaches
    zero takes off, one that would carry load again sticks (a plastic impact onto its rolling
    state, EV_STICK); a foot whose gap closes in flight touches down (a plastic impact onto
    its rolling state, EV_TOUCHDOWN). Sliding, the geometric guards mean what they mean in
    the rolling state of the same geometry. The impulse of every impact map is noted
    (`contacts.note_impulse`).

    Returns:
        (event, new contact state): EV_FRICTION, EV_DS_EXIT, EV_EDGE, EV_IMPACT, EV_DS_ENTER,
        EV_LIFTOFF, EV_SLIDE, EV_STICK, EV_TOUCHDOWN, or the terminal EV_FALL,
        EV_FAIL_NONFINITE (the impact map or the dynamics failed; y is then not usable).
    """
    if mode == MODE_DSS:
        return _dss_transition(y, kev, t, p, beta, b, state, w, fs)
    if mode == MODE_FLIGHT:
        if kev >= 2:
            return EV_FALL, mode  # a pitch limit in the air, or on its side
        # touchdown: a plastic impact onto the foot that touched (sliding outside the cone)
        target = _plastic_onto(y, mode, landing_state(y, p, kev), p, w, state, True)
        if target < 0:
            return EV_FAIL_NONFINITE, mode
        # a touchdown counts as an impact for the Zeno rule: the other foot striking within
        # ds_interval (a flat landing) ends in double support
        state[S_T_IMPACT] = t
        return EV_TOUCHDOWN, target
    sliding = is_slide(mode)
    if sliding and kev == 3:  # λ reached zero: into flight
        take_off(y, mode, p, w)
        state[S_T_LIFT] = t
        return EV_LIFTOFF, MODE_FLIGHT
    if sliding and kev >= G_SLOT:
        # a Coulomb slide's slot: a slipping one reached zero velocity (it sticks, if it can
        # hold), or a stuck one can no longer be held (it slips against its holding torque)
        kf = kev - G_SLOT
        if fs[FS_SLOT + kf] != 0.0:
            y[I_DTH1 + slot_index(mode, kf)] = 0.0
            fs[FS_SLOT + kf] = 0.0
        else:
            dy = np.empty(N_Y)
            deriv_free(y, mode, p, beta, b, w, dy, fs)
            fs[FS_SLOT + kf] = -1.0 if w[_HOLD + kf] > 0.0 else 1.0
        slide_release(y, mode, p, beta, b, w, fs)
        return EV_FRICTION, mode
    if sliding and kev >= G_FRICTION and kev <= G_FRICTION + 2:
        # frictionless: loaded again. With friction (`free.slip_guards`): a slow slide turns
        # fast (g6) or its slip along the friction direction stopped (g4: it sticks); a fast
        # one turns slow (g5) or its slip turned 90° from s0 (g4: s0 follows the slip)
        if p[P_mu] < math.inf:
            v, vx, vy = slip_speed(y, mode, p, w)
            slow = fs[2] != 0.0
            phase = -1.0
            if slow and kev == G_FRICTION + 2 and v > 0.0:
                phase = 0.0
            elif not slow and kev == G_FRICTION + 1 and v > 0.0:
                phase = 1.0
            elif not slow and kev == G_FRICTION and v > 0.0:
                phase = 0.0
            if phase >= 0.0:
                fs[0] = vx / v
                fs[1] = vy / v
                fs[2] = phase
                state[S_SLIP] = fs[0]
                state[S_SLIP + 1] = fs[1]
                state[S_SLIP + 2] = phase
                return EV_FRICTION, mode
            if t - state[S_T_STICK] <= STICK_CHATTER:
                state[S_STICKS] += 1.0
                if state[S_STICKS] > MAX_STICKS:
                    return EV_FAIL_EVENTS, mode  # stick and slip at once, again and again
            else:
                state[S_STICKS] = 0.0
            state[S_T_STICK] = t
        geo = geometry_of(mode)
        if _plastic_onto(y, mode, geo, p, w, state, False) < 0:
            return EV_FAIL_NONFINITE, mode
        return EV_STICK, geo
    geo = geometry_of(mode)  # the rolling geometry (the mode itself unless sliding)
    ev = -1
    new_mode = mode
    if kev == G_CONE:
        # the rolling contact's force left the friction cone: the foot slides (in double
        # support: no split of the lateral force keeps both feet inside; the robot slides
        # on both feet, `ds_slide.dss_begin` decides which slide)
        if mode == MODE_DS:
            dss_enter(y, p)
            return EV_SLIDE, MODE_DSS
        return EV_SLIDE, _to_slide(y, mode, p, w)
    if kev == G_TIP:
        return EV_FALL, mode  # the centre of mass passed over the outer edge
    if kev >= G_FRICTION:
        # Coulomb friction: a slipping coordinate reached zero velocity, or a stuck one
        # can no longer be held
        kf = kev - G_FRICTION
        if mode == MODE_DS:
            ds_friction_event(y, kf, p, beta, b, w, fs)
        else:
            if fs[kf] != 0.0:
                y[I_DTH1 + slot_index(mode, kf)] = 0.0
                fs[kf] = 0.0
            else:
                deriv_coulomb(y, mode, p, beta, b, w, fs)
                fs[kf] = -1.0 if w[_HOLD + kf] > 0.0 else 1.0
            friction_release(y, mode, p, beta, b, w, fs)
        ev = EV_FRICTION
    elif mode == MODE_DS:
        if kev == 0 or kev == 1:
            new_mode = MODE_A if kev == 0 else MODE_B
            ev = EV_DS_EXIT
            if p[P_mu] < math.inf and _exit_slides(y, new_mode, p, beta, b, w):
                # the foot it would stand on cannot roll either: it slides on both feet,
                # whose own normal forces say whether the other lifts
                dss_enter(y, p)
                return EV_SLIDE, MODE_DSS
        else:
            ev = EV_FALL
    elif kev == 3:
        # the normal force reached zero: flight, or sliding without load
        new_mode = lift_off(y, mode, p, beta, b, w)
        if new_mode < 0:
            return EV_FAIL_NONFINITE, mode
        if new_mode == MODE_FLIGHT:
            state[S_T_LIFT] = t
            ev = EV_LIFTOFF
        else:
            ev = EV_SLIDE
    elif kev == 2:
        ev = EV_FALL
    elif kev == 1:
        if geo == MODE_A or geo == MODE_B:
            ev = EV_EDGE
            new_mode = (MODE_C if geo == MODE_A else MODE_D) + (mode - geo)
            y[I_PHI] = alpha_of(p) if geo == MODE_A else -alpha_of(p)
        elif geo == MODE_C or geo == MODE_D:
            ev = EV_EDGE
            new_mode = (MODE_E if geo == MODE_C else MODE_F) + (mode - geo)
            y[I_PHI] = edge_of(p) if geo == MODE_C else -edge_of(p)
        else:
            ev = EV_FALL  # on its side
    else:  # kev == 0
        if geo == MODE_C or geo == MODE_D:
            ev = EV_EDGE
            new_mode = (MODE_A if geo == MODE_C else MODE_B) + (mode - geo)
            y[I_PHI] = alpha_of(p) if geo == MODE_C else -alpha_of(p)
        elif geo == MODE_E or geo == MODE_F:
            ev = EV_EDGE
            new_mode = (MODE_C if geo == MODE_E else MODE_D) + (mode - geo)
            y[I_PHI] = edge_of(p) if geo == MODE_E else -edge_of(p)
        else:
            # stance switch at φ = 0: plastic impact
            state[S_MODE_PRE] = mode
            y[I_PHI] = 0.0
            for i in range(N_Y):
                y_pre[i] = y[i]
            target = MODE_B if geo == MODE_A else MODE_A
            if not impact_project(y_pre, mode, target, p, w, y):
                return EV_FAIL_NONFINITE, mode
            moving_in = y[I_DPHI] < 0.0 if target == MODE_B else y[I_DPHI] > 0.0
            zeno = (abs(y[I_DPHI]) < opts[O_DS_SPEED]) or (
                t - state[S_T_IMPACT] < opts[O_DS_INTERVAL]
            )
            state[S_T_IMPACT] = t
            if moving_in and not zeno:
                new_mode = target
                ev = EV_IMPACT
                if outside_cone(p, w):
                    # the sticking impulse leaves the friction cone: the new foot slides
                    if not sliding_impact(y_pre, mode, target, p, w, y):
                        return EV_FAIL_NONFINITE, mode
                    new_mode = MODE_SA + target
            else:
                if not impact_project(y_pre, mode, np.int64(MODE_DS), p, w, y):
                    return EV_FAIL_NONFINITE, mode
                new_mode = MODE_DS
                ev = EV_DS_ENTER
            note_impulse(w, state)  # of the impact map applied last
    return ev, new_mode


@njit(cache=True)
def _exit_slides(y, target, p, beta, b, w):
    """Whether an exit from ds onto ``target`` (a or b) meets a foot that cannot roll.

    Both ds's cone and the rolling contact of ``target`` at y are violated (their margins
    below 0): the exit's roll acceleration assumes a rolling foot, and the one it would stand
    on slides at once (and rolls back onto the other). Leaves W_DSS and the scratch as the
    guards do.
    """
    fs = np.zeros(N_FS)
    friction_init(y, np.int64(MODE_DS), p, beta, b, w, fs)
    g = np.empty(N_GUARDS)
    guards(y, np.int64(MODE_DS), p, beta, b, w, g, np.int64(1), fs)
    if not g[G_CONE] < 0.0:
        return False
    yt = y.copy()
    ft = np.zeros(N_FS)
    friction_init(yt, target, p, beta, b, w, ft)
    guards(yt, target, p, beta, b, w, g, np.int64(1), ft)
    return g[G_CONE] < 0.0


@njit(cache=True)
def _chatter(t, state):
    """Count a stick toward the stick–slip guard; True when it has come too often."""
    if t - state[S_T_STICK] <= STICK_CHATTER:
        state[S_STICKS] += 1.0
        if state[S_STICKS] > MAX_STICKS:
            return True
    else:
        state[S_STICKS] = 0.0
    state[S_T_STICK] = t
    return False


@njit(cache=True)
def _carry_dss(state, fs):
    """Carry the feet's states of a ds_slide between calls (S_SLIP, 6 slots)."""
    for i in range(3):
        state[S_SLIP + i] = fs[i]
        state[S_SLIP + 3 + i] = fs[FS_FOOT_B + i]


@njit(cache=True)
def _dss_transition(y, kev, t, p, beta, b, state, w, fs):
    """The transition table of ds_slide (see `ds_slide.dss_guards` for its guards).

    A normal force reaching zero lifts that foot: the robot stands on the other, rolling
    where it was stuck and sliding on where it slid (EV_DS_EXIT). A stuck foot leaving its
    cone slides too; a foot sliding alone that stops sticks, the plastic tangential impact
    onto ds (EV_STICK); of two sliding feet a slow one that stops sticks (its slip removed by
    `ds_slide.foot_stick`), and the other slides on alone, or the robot is in ds when its
    slip is gone too. Phase switches and re-aims as in a single slide; the Coulomb slots as
    in a loaded slide.
    """
    if kev == 0 or kev == 1:
        foot = 0 if kev == 0 else 1  # the foot that stays
        o = 0 if foot == 0 else FS_FOOT_B
        if fs[o + 2] == PH_STUCK:
            for i in range(I_Z, N_Y):
                y[i] = 0.0
            return EV_DS_EXIT, MODE_A if foot == 0 else MODE_B
        return EV_DS_EXIT, MODE_SA + (MODE_A if foot == 0 else MODE_B)
    if kev == 2 or kev == 3:
        return EV_FALL, MODE_DSS
    vs = p[P_slow_slip_speed]
    dy = np.empty(N_Y)
    if kev >= G_SLOT:
        kf = kev - G_SLOT
        if fs[FS_SLOT + kf] != 0.0:
            y[I_DTH1 + slot_index(np.int64(MODE_DS), kf)] = 0.0
            fs[FS_SLOT + kf] = 0.0
        else:
            deriv_dss(y, p, beta, b, w, dy, fs)
            fs[FS_SLOT + kf] = -1.0 if w[_HOLD + kf] > 0.0 else 1.0
        dss_release(y, p, beta, b, w, fs)
        _carry_dss(state, fs)
        return EV_FRICTION, MODE_DSS
    v = slips(y, p)
    c = math.cos(y[I_PSI])
    s = math.sin(y[I_PSI])
    if kev == G_CONE:
        # the stuck foot's force left its cone: both slide
        deriv_dss(y, p, beta, b, w, dy, fs)
        st = stuck_foot(fs)
        so = 0 if st == 0 else FS_FOOT_B
        oo = FS_FOOT_B if st == 0 else 0
        fx = w[W_DSS[0] + 6 + 2 * st]
        fy = w[W_DSS[0] + 7 + 2 * st]
        n = math.sqrt(fx * fx + fy * fy)
        fs[so] = -fx / n if n > 0.0 else c
        fs[so + 1] = -fy / n if n > 0.0 else s
        fs[so + 2] = PH_SLOW
        other = 1 - st
        vx = v[2 * other]
        vy = v[2 * other + 1]
        vn = math.sqrt(vx * vx + vy * vy)
        sg = fs[oo]
        fs[oo] = sg * c
        fs[oo + 1] = sg * s
        fs[oo + 2] = PH_FAST if vn > vs else PH_SLOW
        _carry_dss(state, fs)
        return EV_FRICTION, MODE_DSS
    foot = 0 if kev == 4 or kev == 5 else 1
    o = 0 if foot == 0 else FS_FOOT_B
    ph = fs[o + 2]
    vx = v[2 * foot]
    vy = v[2 * foot + 1]
    vn = math.sqrt(vx * vx + vy * vy)
    if kev == 5 or kev == 8 or (ph == PH_FAST and vn > 0.0):
        # a phase switch, or a fast foot's re-aim: s0 follows the slip
        if vn > 0.0:
            fs[o] = vx / vn
            fs[o + 1] = vy / vn
        if kev == 5 or kev == 8:
            fs[o + 2] = PH_FAST if ph == PH_SLOW else PH_SLOW
        _carry_dss(state, fs)
        return EV_FRICTION, MODE_DSS
    # the slip of the foot stopped: it sticks
    if _chatter(t, state):
        return EV_FAIL_EVENTS, MODE_DSS
    if ph == PH_ONE:
        y_in = y.copy()
        if not impact_project(y_in, np.int64(MODE_DSS), np.int64(MODE_DS), p, w, y):
            return EV_FAIL_NONFINITE, MODE_DSS
        return EV_STICK, MODE_DS
    if not foot_stick(y, p, foot):
        return EV_FAIL_NONFINITE, MODE_DSS
    fs[o] = 0.0
    fs[o + 1] = 0.0
    fs[o + 2] = PH_STUCK
    other = 1 - foot
    oo = 0 if other == 0 else FS_FOOT_B
    v = slips(y, p)
    vl = c * v[2 * other] + s * v[2 * other + 1]
    if abs(vl) <= SLIP_STOP:
        y_in = y.copy()
        if not impact_project(y_in, np.int64(MODE_DSS), np.int64(MODE_DS), p, w, y):
            return EV_FAIL_NONFINITE, MODE_DSS
        return EV_STICK, MODE_DS
    fs[oo] = 1.0 if vl > 0.0 else -1.0
    fs[oo + 1] = 0.0
    fs[oo + 2] = PH_ONE
    dss_release(y, p, beta, b, w, fs)
    _carry_dss(state, fs)
    return EV_FRICTION, MODE_DSS


@njit(cache=True)
def line_table(mode, p, fs, LT, NT):
    """The kinematic guards of a segment as lines (`guard_lines` of each guard, into LT, NT).

    A segment keeps its contact state and friction state, so the table holds until the next
    event; `first_event` reads it at every step.
    """
    for k in range(N_GUARDS):
        NT[k] = guard_lines(mode, k, p, fs, LT[k])


@njit(cache=True)
def violated(g, mode, NT, p):
    """The guard that is already past its event at a segment start, or −1.

    A segment starts at the start of `advance` (a new field), and after every transition.
    A guard can then be violated without having crossed zero within a step: the normal force
    or a roll acceleration jumps with the field or with an impact. In index order: in double
    support a foot whose roll acceleration points out of it (g0 or g1 <= 0; the more
    negative first) or a pitch margin below 0; in single support any guard below 0 (a normal force
    below 0 lifts the foot). A guard exactly at 0 is left to the step (`first_event`): it
    counts where it goes on below 0. The slip guards of a slide with friction (m/s) count
    only below −SLIP_STOP: a slide that starts from rest starts them at 0, up to roundoff,
    but one carried into a new field can find its slip already against its new friction
    direction (g4 < 0: it sticks at once, instead of a friction that would drive the slip).
    """
    if mode == MODE_DS:
        if g[0] <= 0.0 or g[1] <= 0.0:
            return 0 if g[0] <= g[1] else 1
        for k in range(2, N_GUARDS):
            if g[k] < 0.0:
                return k
        return -1
    if mode == MODE_DSS:
        # ds_slide: the feet's slip guards (4, 6) start at 0 like a slide's; their phase
        # guards (5, 8) start well above 0, so one at 0 (to 1e-9 slow_slip_speed) was crossed
        # together with the guard just acted on (both feet reaching a threshold at once,
        # within roundoff). It goes first:
        # the other foot's slow direction changed with the first one's phase, and its slip
        # guard says nothing until its own phase has turned too
        for k in (5, 8):
            if g[k] <= 1e-9 * p[P_slow_slip_speed] and NT[k] >= 0:
                return k
        for k in range(N_GUARDS):
            if g[k] < 0.0 and NT[k] >= 0:
                if (k == 4 or k == 6) and g[k] >= -SLIP_STOP:
                    continue
                return k
        return -1
    slipping = is_slide(mode) and p[P_mu] < math.inf
    for k in range(N_GUARDS):
        if g[k] < 0.0 and NT[k] >= 0:
            if slipping and k >= G_FRICTION and k <= G_FRICTION + 2 and g[k] >= -SLIP_STOP:
                continue  # the slip guards start at 0 (up to roundoff) as the slide starts
            return k
    return -1


@njit(cache=True)
def begin_segment(y, old_mode, mode, p, beta, b, state, w, fs, K, g, LT, NT):
    """Enter contact state ``mode`` after a transition from ``old_mode``.

    Sets its friction state (new when the state changed), snaps y onto its guard surface,
    and leaves f(y) in K[0], the guards at y (need_force 2) in ``g`` and its line table in
    ``LT``, ``NT``. Returns False if f(y) failed.
    """
    if mode != old_mode:
        friction_init(y, mode, p, beta, b, w, fs)
        _slip_begin(y, mode, p, beta, b, w, fs, state)
    enter_mode(y, mode, p)
    if not rhs_row(y, mode, p, beta, b, w, K, np.int64(0), fs):
        return False
    state[S_RHS] += 1
    guards(y, mode, p, beta, b, w, g, np.int64(2), fs)
    line_table(mode, p, fs, LT, NT)
    return True


@njit(cache=True)
def _slip_begin(y, mode, p, beta, b, w, fs, state):
    """A slide with a finite ``mu`` starts: its reference direction into fs and ``state``.

    Under the Coulomb law its slots that cannot hold are released and the direction found
    again, until both agree (`dynamics.slide_begin`). A ds_slide takes its feet's states
    (`ds_slide.dss_begin`). Every other state clears the carried direction (S_SLIP).
    """
    if is_slide(mode) and p[P_mu] < math.inf:
        slide_begin(y, mode, p, beta, b, w, fs)
        for i in range(3):
            state[S_SLIP + i] = fs[i]
        for i in range(3, 6):
            state[S_SLIP + i] = 0.0
    elif mode == MODE_DSS:
        dss_begin(y, p, beta, b, w, fs)
        _carry_dss(state, fs)
    else:
        for i in range(6):
            state[S_SLIP + i] = 0.0


@njit(cache=True)
def record(rec_t, rec_y, rec_m, nrec, t, mode, y):
    """Write the record (t, y, mode) at ``nrec`` when the buffers have room; the new count."""
    if nrec >= rec_t.shape[0]:
        return nrec
    rec_t[nrec] = t
    rec_m[nrec] = mode
    for i in range(N_Y):
        rec_y[nrec, i] = y[i]
    return nrec + 1


@njit(cache=True)
def settle(y, mode, t, p, beta, b, opts, state, w, fs, y_pre, K, g, LT, NT):
    """Act at once on the guards already violated at a segment start (`violated`).

    ``K[0]`` and ``g`` hold f(y) and the guards at y (need_force 2) on entry, and on return
    for the contact state returned; so does the line table ``LT``, ``NT`` (`line_table`).

    Returns (event, contact state): −1 when nothing was violated, else the first event, or a
    terminal one (EV_FALL, EV_FAIL_NONFINITE, EV_FAIL_EVENTS when the switches do not come
    to rest).
    """
    first = np.int64(-1)
    for _ in range(8):
        kv = violated(g, mode, NT, p)
        if kv < 0:
            return first, mode
        ev, new_mode = transition(y, mode, kv, t, p, beta, b, opts, state, w, fs, y_pre)
        if _terminal(ev):
            return ev, mode
        if first < 0:
            first = ev
        elif first == EV_DS_ENTER and ev == EV_DS_EXIT:
            first = EV_IMPACT  # a double support that cannot hold: the impact goes on
        ok = begin_segment(y, mode, new_mode, p, beta, b, state, w, fs, K, g, LT, NT)
        mode = new_mode
        if not ok:
            return EV_FAIL_NONFINITE, mode
    return EV_FAIL_EVENTS, mode


@njit(cache=True)
def _dip(g0, g1, s, gs):
    """Where the parabola through (0, g0), (1, g1), (s, gs) has its minimum in (0, 1), or 2.

    Only a minimum below half the smaller end value counts (a possible dip to zero between
    two positive ends).
    """
    d1 = g1 - g0
    A = ((gs - g0) - d1 * s) / (s * (s - 1.0))
    if not A > 0.0:
        return 2.0
    B = d1 - A
    th = -B / (2.0 * A)
    if not 0.0 < th < 1.0:
        return 2.0
    if g0 + th * (B + th * A) >= 0.5 * min(g0, g1):
        return 2.0
    return th


@njit(cache=True)
def first_event(
    y, K, hh, mode, p, beta, b, fld, t0, w, fs, g0, g1, gp, sp, ytmp, gt, gm, LT, NT, a, stack
):
    """The earliest guard crossing inside the accepted step from y at t0 (size hh, stages K).

    Kinematic guards (the segment's `line_table`) are polynomials in θ on the dense output,
    whose earliest root `first_root` isolates with no further right-hand side, so a crossing
    that comes back within the step is found. Dynamic guards (forces, accelerations) are
    known at the ends, g0 and g1: they fire on a fall from > 0 to <= 0 across the step (or
    from exactly 0 to below it), and where both ends are > 0 a parabola through g0, g1 and a
    third value (the previous step's start, at θ = sp = −h_prev/hh, when sp < 0; else the
    guards are evaluated at the midpoint, one right-hand side) tells whether the guard may
    dip to zero in between; if so it is evaluated at the parabola's minimum, and a value
    <= 0 there brackets the crossing. The crossing is then refined by `locate`. Under
    lagging coils each guard value is taken under the field of its time (`guards_at`); b is
    then left at the last of those times (`integrate` sets it again before using it).

    Returns:
        (guard index or −1, θ of the event in (0, 1]).
    """
    kev = np.int64(-1)
    th_ev = 2.0
    have_mid = False
    for k in range(N_GUARDS):
        n = NT[k]
        if n < 0:
            continue
        lo, hi = 2.0, 2.0
        if n > 0:
            L = LT[k]
            for j in range(n):
                i = int(L[j, 0])
                start = L[j, 1] * y[i] + L[j, 2]
                if start > ON_GUARD and start > dense_reach(K, hh, i):
                    continue  # too far from zero to reach it within the step
                dense_poly(y, K, hh, i, a)
                for m in range(5):
                    a[m] *= L[j, 1]
                a[0] += L[j, 2]
                l_, h_ = first_root(a, stack)
                if h_ < hi:
                    lo, hi = l_, h_
        elif (g0[k] > 0.0 and g1[k] <= 0.0) or (g0[k] == 0.0 and g1[k] < 0.0):
            lo, hi = 0.0, 1.0
        elif g0[k] > 0.0 and g1[k] > 0.0:
            if sp < 0.0:
                th = _dip(g0[k], g1[k], sp, gp[k])
            else:
                if not have_mid:
                    guards_at(
                        y, K, hh, 0.5, mode, p, beta, b, fld, t0, w, ytmp, gm, np.int64(1), fs
                    )
                    have_mid = True
                if gm[k] <= 0.0:
                    lo, hi = 0.0, 0.5
                    th = 2.0
                else:
                    th = _dip(g0[k], g1[k], 0.5, gm[k])
            if th < th_ev:
                guards_at(y, K, hh, th, mode, p, beta, b, fld, t0, w, ytmp, gt, np.int64(1), fs)
                if gt[k] <= 0.0:
                    lo, hi = 0.0, th
        if hi > 1.0 or lo >= th_ev:
            continue
        if hi == 0.0:
            th = 0.0
        else:
            nf = 0 if n > 0 else 1
            th = locate(y, K, hh, mode, p, beta, b, fld, t0, w, k, ytmp, gt, nf, fs, lo, hi)
        if th < th_ev:
            th_ev = th
            kev = k
    return kev, th_ev


@njit(cache=True)
def _stops(ev, stop_mask):
    """Whether the non-terminal event ``ev`` ends an `advance` call under ``stop_mask``."""
    return (
        (ev == EV_IMPACT and (stop_mask & STOP_IMPACT) != 0)
        or ((ev == EV_DS_ENTER or ev == EV_DS_EXIT) and (stop_mask & STOP_DS) != 0)
        or (ev == EV_EDGE and (stop_mask & STOP_EDGE) != 0)
        or (ev == EV_FRICTION and (stop_mask & STOP_FRICTION) != 0)
        or (
            (ev == EV_LIFTOFF or ev == EV_TOUCHDOWN or ev == EV_SLIDE or ev == EV_STICK)
            and (stop_mask & STOP_FLIGHT) != 0
        )
    )


@njit(cache=True)
def _terminal(ev):
    return (
        ev == EV_FALL or ev == EV_FLIGHT_TIMEOUT or ev == EV_FAIL_NONFINITE or ev == EV_FAIL_EVENTS
    )


@njit(cache=True)
def advance(
    y, mode, t, t_stop, field, beta, p, opts, state, y_pre, rec_t, rec_y, rec_m, nrec, stop_mask
):
    """Advance the hybrid system under one field command until t_stop or the first stop event.

    The coils' field starts from the one ``state`` carries (S_COIL) and follows the command
    (at once for ideal coils, through the first-order lag of ``coil_cutoff_hz`` otherwise:
    `bigfoot_gym.sim.field.field_record`); at the call's end ``state`` carries the coils'
    field reached. See `integrate` for the arguments and results.
    """
    fld = np.empty(N_FIELD)
    coil = state[S_COIL : S_COIL + 3]
    t0 = t
    field_record(field, beta, p, coil, t0, fld)
    ev, mode, t, nrec = integrate(
        y, mode, t, t_stop, fld, beta, p, opts, state, y_pre, rec_t, rec_y, rec_m, nrec, stop_mask
    )
    coil_after(field, p, coil, t - t0)
    return ev, mode, t, nrec


@njit(cache=True)
def _lag_step(fld, t, p):
    """The largest step (s) at t that resolves the lagging field's transient.

    τ while the field still moves (by more than 1e-12 of k_m, the field at P_m = 1), else
    no limit (inf). The field is smooth on the scale τ; a step much longer than τ across
    its start would sample it at a few stages only, and the error estimate does not see
    what it misses.
    """
    tau = fld[F_TAU]
    e = math.exp(-(t - fld[F_T0]) / tau)
    move = 0.0
    for i in range(3):
        move = max(move, abs(fld[F_START + i] - fld[F_TARGET + i]))
    if move * e > 1e-12 * p[P_k_m]:
        return tau
    return math.inf


@njit(cache=True)
def _rest_holds(y, mode, p, beta, fld, t_stop, w, fs, g):
    """Whether the state at rest (`quiescent`) still holds at t_stop under lagging coils.

    At rest the guards are affine in the field (the roll accelerations that would lift a
    foot) or concave in it (the friction margin `ds_rest_margin`), and between two commands
    the field moves along a straight line in field space; a guard > 0 now and at t_stop is
    > 0 in between. Ideal coils keep the field constant: True.
    """
    if not fld[F_TAU] > 0.0:
        return True
    b = np.empty(3)
    field_at(fld, t_stop, b)
    guards(y, mode, p, beta, b, w, g, np.int64(2), fs)
    for k in range(N_GUARDS):
        if not g[k] > 0.0:
            return False
    return True


@njit(cache=True)
def integrate(
    y, mode, t, t_stop, fld, beta, p, opts, state, y_pre, rec_t, rec_y, rec_m, nrec, stop_mask
):
    """Advance the hybrid system under the field of ``fld`` until t_stop or the first stop event.

    Args:
        y: state (14,), updated in place.
        mode: contact state at t.
        t: start time (s).
        t_stop: end time (s).
        fld: the field of the segment (`bigfoot_gym.sim.field.field_record`; `advance`
            builds it from the command (P_m, φ_m, ψ_m) and the coils' field).
        beta: slope (rad).
        p: parameter array (`BigFootParams.to_array`).
        opts: solver options (see `make_opts`).
        state: (N_SOLVER,) carried solver state between calls: [h, time of last impact,
            number of accepted steps, number of rhs evaluations, rejected steps, then the
            contact reports: the impulse of the last stance switch and the statistics since
            `reset_contact_stats`] (see `bigfoot_gym.sim.layout`).
        y_pre: (14,) receives the pre-impact state when the call ends on an impact.
        rec_t: recording buffer of times (accepted step ends and event points); pass
            zero-length buffers to record nothing.
        rec_y: recording buffer of states (n, 14).
        rec_m: recording buffer of contact states.
        nrec: number of records already in the buffers.
        stop_mask: STOP_* bits: which non-terminal events end the call.

    Returns:
        (event, mode, t, nrec): the event code (EV_*), the contact state, time and record count.
    """
    cap = rec_t.shape[0]
    w = np.empty(W_SIZE)
    K = np.empty((7, N_Y))
    ynew = np.empty(N_Y)
    ytmp = np.empty(N_Y)
    ye = np.empty(N_Y)
    g0 = np.empty(N_GUARDS)
    g1 = np.empty(N_GUARDS)
    gp = np.empty(N_GUARDS)
    gt = np.empty(N_GUARDS)
    gm = np.empty(N_GUARDS)
    LT = np.empty((N_GUARDS, 2, 3))
    NT = np.empty(N_GUARDS, dtype=np.int64)
    a = np.empty(5)
    stack = np.empty((64, 7))
    gq = np.empty(N_GUARDS)
    b = np.empty(3)
    field_at(fld, t, b)
    lag = fld[F_TAU] > 0.0
    rtol, atol = opts[O_RTOL], opts[O_ATOL]
    hmax, hmin = opts[O_HMAX], opts[O_HMIN]
    fixed = opts[O_FIXED]
    h = state[S_H] if state[S_H] > 0.0 else opts[O_H0]
    if fixed > 0.0:
        h = fixed
    max_steps = int(opts[O_MAXSTEPS])
    max_events = int(opts[O_MAXEVENTS])
    n_events = 0
    steps = 0
    rejected = False
    err_old = 1e-4
    have_prev = False  # a step of this segment was accepted without an event
    h_prev = 0.0
    for i in range(N_Y):
        if not math.isfinite(y[i]):
            return EV_FAIL_NONFINITE, mode, t, nrec
    if mode == MODE_FLIGHT and state[S_T_LIFT] == -math.inf:
        state[S_T_LIFT] = t  # a run that starts in the air: its flight starts now
    fs = np.empty(N_FS)
    friction_init(y, mode, p, beta, b, w, fs)
    if is_slide(mode) and p[P_mu] < math.inf and (state[S_SLIP] != 0.0 or state[S_SLIP + 1] != 0.0):
        for i in range(3):  # a slide goes on along its reference direction
            fs[i] = state[S_SLIP + i]
        slide_release(y, mode, p, beta, b, w, fs)
    elif mode == MODE_DSS and (state[S_SLIP + 2] != 0.0 or state[S_SLIP] != 0.0):
        for i in range(3):  # the feet go on in their states
            fs[i] = state[S_SLIP + i]
            fs[FS_FOOT_B + i] = state[S_SLIP + 3 + i]
        dss_release(y, p, beta, b, w, fs)
    else:
        _slip_begin(y, mode, p, beta, b, w, fs, state)
    if not rhs_row(y, mode, p, beta, b, w, K, np.int64(0), fs):
        return EV_FAIL_NONFINITE, mode, t, nrec
    state[S_RHS] += 1
    guards(y, mode, p, beta, b, w, g0, np.int64(2), fs)
    line_table(mode, p, fs, LT, NT)
    # guards already past their event when the field is switched on
    ev0, mode = settle(y, mode, t, p, beta, b, opts, state, w, fs, y_pre, K, g0, LT, NT)
    if ev0 >= 0:
        if _terminal(ev0):
            state[S_H] = h
            return ev0, mode, t, nrec
        note_mode(state, mode)
        # the state it switched to at the call's start (the caller holds the one before)
        nrec = record(rec_t, rec_y, rec_m, nrec, t, mode, y)
        if _stops(ev0, stop_mask):
            return ev0, mode, t, nrec
    while t < t_stop:
        if lag:
            field_at(fld, t, b)  # after a rejected step or an event
        if quiescent(mode, p, fs) and _rest_holds(y, mode, p, beta, fld, t_stop, w, fs, gq):
            # at rest with every friction slot stuck, and still so at t_stop: nothing moves
            # until the field changes (quiescence)
            t = t_stop
            nrec = record(rec_t, rec_y, rec_m, nrec, t, mode, y)
            break
        if steps >= max_steps:
            state[S_H] = h
            return EV_FAIL_STEPS, mode, t, nrec
        if mode == MODE_FLIGHT and t - state[S_T_LIFT] > opts[O_MAXFLIGHT]:
            state[S_H] = h
            return EV_FLIGHT_TIMEOUT, mode, t, nrec
        if nrec >= cap and cap > 0:
            state[S_H] = h
            return EV_BUFFER, mode, t, nrec
        hh = min(h, t_stop - t)
        last = hh >= t_stop - t
        if lag:
            h_lag = _lag_step(fld, t, p)
            if hh > h_lag:
                hh = h_lag
                last = False
        n_act = N_YC if mode < MODE_FLIGHT else N_Y
        ok = dp_step(y, mode, p, beta, b, fld, t, hh, K, w, ynew, ytmp, fs, n_act)
        state[S_RHS] += 6
        if fixed > 0.0:
            err = 0.0 if ok else 2.0
        else:
            err = error_norm(y, ynew, K, hh, rtol, atol, n_act) if ok else 2.0
            if not math.isfinite(err):
                err = 2.0
        if err > 1.0:
            if fixed > 0.0 and not ok:
                return EV_FAIL_NONFINITE, mode, t, nrec
            # rejected: shrink, and do not grow on the next accepted step (Hairer's DOPRI5)
            h = hh * max(0.2, 0.9 * err**-0.2)
            rejected = True
            state[S_REJECTED] += 1
            if h < hmin:
                state[S_H] = h
                return EV_FAIL_STEP, mode, t, nrec
            continue
        steps += 1
        state[S_STEPS] += 1
        # guards at the end of the step, and the earliest crossing inside it
        guards(ynew, mode, p, beta, b, w, g1, np.int64(2), fs)
        ratio = friction_ratio(w, mode)  # read now: first_event may reuse W_FORCE
        sp = -h_prev / hh if have_prev else 1.0
        kev, th_ev = first_event(
            y,
            K,
            hh,
            mode,
            p,
            beta,
            b,
            fld,
            t,
            w,
            fs,
            g0,
            g1,
            gp,
            sp,
            ytmp,
            gt,
            gm,
            LT,
            NT,
            a,
            stack,
        )
        if fixed <= 0.0:
            # PI step-size control (Gustafsson; β = 0.04 as in Hairer's DOPRI5)
            e = max(err, 1e-10)
            fac = 0.9 * e**-0.17 * err_old**0.04
            fac = min(1.0 if rejected else 10.0, max(0.2, fac))
            err_old = max(e, 1e-4)
            rejected = False
            if not last:
                h = min(hmax, hh * fac)
        if mode == MODE_FLIGHT:
            state[S_AIRTIME] += hh if kev < 0 else th_ev * hh
        if kev < 0:
            note_step(state, mode, g1[3], ratio)
            t = t_stop if last else t + hh
            for i in range(N_Y):
                y[i] = ynew[i]
            for i in range(N_Y):
                K[0, i] = K[6, i]
            for k in range(N_GUARDS):
                gp[k] = g0[k]
                g0[k] = g1[k]
            h_prev = hh
            have_prev = True
            nrec = record(rec_t, rec_y, rec_m, nrec, t, mode, y)
            continue
        # ---- an event inside the step: move to it
        n_events += 1
        if n_events > max_events:
            state[S_H] = h
            return EV_FAIL_EVENTS, mode, t, nrec
        dense(y, K, hh, th_ev, ye)
        t = t + th_ev * hh
        if lag:
            field_at(fld, t, b)
        for i in range(N_Y):
            y[i] = ye[i]
        nrec = record(rec_t, rec_y, rec_m, nrec, t, mode, y)
        ev, new_mode = transition(y, mode, kev, t, p, beta, b, opts, state, w, fs, y_pre)
        if ev == EV_FAIL_NONFINITE:
            return EV_FAIL_NONFINITE, mode, t, nrec
        state[S_H] = h
        if ev == EV_FALL or ev == EV_FAIL_EVENTS:
            return ev, mode, t, nrec
        ok = begin_segment(y, mode, new_mode, p, beta, b, state, w, fs, K, g0, LT, NT)
        mode = new_mode
        if not ok:
            return EV_FAIL_NONFINITE, mode, t, nrec
        have_prev = False
        # guards the transition left violated (a double support that cannot hold, a foot
        # pulled off the ground by the impact)
        ev2, mode = settle(y, mode, t, p, beta, b, opts, state, w, fs, y_pre, K, g0, LT, NT)
        if ev2 >= 0 and _terminal(ev2):
            return ev2, mode, t, nrec
        if ev == EV_DS_ENTER and ev2 == EV_DS_EXIT:
            ev = EV_IMPACT
            ev2 = -1
        note_mode(state, mode)
        nrec = record(rec_t, rec_y, rec_m, nrec, t, mode, y)
        if _stops(ev, stop_mask):
            return ev, mode, t, nrec
        if ev2 >= 0 and _stops(ev2, stop_mask):
            return ev2, mode, t, nrec
    state[S_H] = h
    return EV_TIME, mode, t, nrec
