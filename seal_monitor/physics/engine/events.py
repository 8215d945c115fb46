"""Event location (compiled), outside the stepper: the elements' switching functions, the
test for a crossing over a step, the regula falsi (Illinois) bracket of the earliest crossing
and the mode switch at an event. The Rosenbrock stepper (:mod:`.rosenbrock`) calls these;
they never take a step themselves.

Switching elements: CONTACT (open / closed) and FRICTION (stick / slip left / slip right).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .codes import CONTACT, FRICTION, P_KB, P_OFF, P_R, P_SIDE
from .rhs import _kin


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def switching(y, slope_z, modes, nr, etype, eiface, epar, eq0, gout):
    """Switching function of each element in its current mode (NaN: none).

    CONTACT: penetration p [m] (the law changes where p = 0).
    FRICTION stick: R - |f| [N]; slip: relative velocity in the slip direction [m/s].
    """
    ne = etype.shape[0]
    for e in range(ne):
        t = etype[e]
        gout[e] = np.nan
        if t != CONTACT and t != FRICTION:
            continue
        k = eiface[e]
        za, va, _, _ = _kin(y, nr, k, slope_z, 0.0)
        zb, vb, _, _ = _kin(y, nr, k + 1, slope_z, 0.0)
        c = za - zb
        cd = va - vb
        if t == CONTACT:
            gout[e] = epar[e, P_SIDE] * c + epar[e, P_OFF]
        else:
            if modes[e] == 0:
                gout[e] = epar[e, P_R] - abs(epar[e, P_KB] * (c - y[eq0[e]]))
            else:
                gout[e] = modes[e] * cd


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _crossed(t, mode, g0, g1):
    """Did switching function go from its admissible side to the other over a step?"""
    if np.isnan(g0) or np.isnan(g1):
        return False
    if t == CONTACT:
        if mode == 1:
            return g1 < 0.0 and g0 >= 0.0
        return g1 > 0.0 and g0 <= 0.0
    # FRICTION: stick while R - |f| >= 0; slip while relative velocity * dir >= 0
    return g1 < 0.0 and g0 >= 0.0


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def first_crossing(et, modes, g0, g1, ne):
    """The element whose switching function crosses first over a step (g0 at its start, g1
    at its end; linear interpolation between), and the fraction of the step at which it
    does. Returns (element or -1, fraction; 2.0 if none)."""
    first = -1
    thmin = 2.0
    for e in range(ne):
        if _crossed(et[e], modes[e], g0[e], g1[e]):
            th = g0[e] / (g0[e] - g1[e])
            if th < thmin:
                thmin = th
                first = e
    return first, thmin


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def bracket_update(ytry, ycross, sz, modes, nr, et, ei, ep, eq, g0, gt, first, lo, hi, glo,
                   ghi, hev, side, have_cross, n_it, t_event_tol):
    """One regula falsi (Illinois) update of the bracket [lo, hi] [s] of the earliest event
    of a step, from the trial step of length hev [s] whose end state is ytry (gt receives its
    switching functions; g0 holds them at the step's start). An element crossing before hev
    becomes the target; ycross keeps the end state of the shortest trial step past the
    crossing. glo, ghi: the target's switching function at lo, hi (halved on the side that
    stays, Illinois); side: the side moved last (-1 hi, 1 lo, 0 none); n_it: trial steps so
    far. Returns (done, first, lo, hi, glo, ghi, hev, side, have_cross): done when the
    bracket is shorter than t_event_tol [s] or after 60 trial steps."""
    n = ytry.shape[0]
    ne = et.shape[0]
    switching(ytry, sz, modes, nr, et, ei, ep, eq, gt)
    done = False
    # is any other element crossing before hev? then it becomes the target
    earlier = -1
    for e in range(ne):
        if e != first and _crossed(et[e], modes[e], g0[e], gt[e]):
            earlier = e
    if earlier >= 0:
        first = earlier
        hi = hev
        for j in range(n):
            ycross[j] = ytry[j]
        have_cross = True
        glo = g0[first]
        ghi = gt[first]
        lo = 0.0
        hev = hi * glo / (glo - ghi)
        side = 0
    else:
        gm = gt[first]
        if _crossed(et[first], modes[first], g0[first], gm):
            hi = hev
            ghi = gm
            for j in range(n):
                ycross[j] = ytry[j]
            have_cross = True
            if side == -1:
                glo *= 0.5
            side = -1
        else:
            lo = hev
            glo = gm
            if side == 1:
                ghi *= 0.5
            side = 1
        if hi - lo < t_event_tol:
            done = True
        else:
            hev = lo + (hi - lo) * glo / (glo - ghi)
            if not (hev > lo and hev < hi):
                hev = 0.5 * (lo + hi)
    if n_it >= 60:
        done = True
    return done, first, lo, hi, glo, ghi, hev, side, have_cross


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def switch_mode(e, y, slope_z, modes, nr, etype, eiface, epar, eq0):
    """Switch element e to its next mode at an event."""
    t = etype[e]
    if t == CONTACT:
        modes[e] = 0 if modes[e] == 1 else 1
        return
    # FRICTION
    k = eiface[e]
    za, va, _, _ = _kin(y, nr, k, slope_z, 0.0)
    zb, vb, _, _ = _kin(y, nr, k + 1, slope_z, 0.0)
    c = za - zb
    q = eq0[e]
    if modes[e] == 0:
        f = epar[e, P_KB] * (c - y[q])
        modes[e] = 1 if f > 0 else -1
        # sit exactly on the slip surface
        y[q] = c - modes[e] * epar[e, P_R] / epar[e, P_KB]
    else:
        modes[e] = 0


@njit(cache=True, error_model="numpy")
def init_modes(y, slope_z, modes, nr, etype, eiface, epar, eq0):
    """Set contact modes from the current penetrations (friction starts stuck)."""
    ne = etype.shape[0]
    g = np.empty(ne)
    switching(y, slope_z, modes, nr, etype, eiface, epar, eq0, g)
    for e in range(ne):
        if etype[e] == CONTACT:
            modes[e] = 1 if g[e] > 0.0 else 0
        elif etype[e] == FRICTION:
            modes[e] = 0

