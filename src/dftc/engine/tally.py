"""The metrics' tallies, taken in the loop at every control sample, recorded or not.

The metrics (analysis/) are those of the full-rate signals whatever ``record_every``: ``sample``
takes each control sample that a record of every sample would keep, and adds each joint's
signals to the segment of the run the sample lies in. Segment s holds the samples past the first
s breakpoints (``breaks``, sorted, engine/watch.py): (b, 0) is passed at t >= b, (b, 1) at t > b,
so that a window bounded by breakpoints is a run of segments. Per segment and joint
(``segments[s, i]``):

* ``N`` the samples;
* for each signal (``E`` = q_d - q, ``D`` = f_a_hat - f_a, ``F`` = f_a, ``U`` = u, ``Z`` the coupling),
  from slot 1 + 3 k: max|x|, 2^-m and the sum of (x 2^-m)^2, 2^m the least power of two above
  max|x| (the sum is rescaled, exactly, as max|x| passes one: no square overflows, and a tiny
  signal's do not underflow); a NaN, once in, stays in both;
* ``H`` max|f_a_hat|; ``X`` the sum of d z 2^-(m_d + m_z); ``SAT`` the samples with |u| at the torque limit.

Per joint over the run (``joints[i]``): the total variation of u (scaled alike); the FDI
residual, fdi.residual's low-pass of f_a_hat at the control period (its recurrence as
scipy.signal.lfilter computes it), and its largest magnitude from ``fdi.arm_after`` on; per set
of thresholds (``alarms[m, i]``) the alarms of fdi.detect; and the settling of f_a_hat after the
joint's own onset: the peak |f_a| so far and a stack of the samples that may still be the last
one outside the final band, 5 % of the final peak (strictly decreasing errors, each above 5 %
of the peak so far: no other sample can be), which ``settle`` reads when the run has ended.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from dftc.engine import layout as L

E, D, F, U, Z = range(5)            # the signals of ``segments``, each at slot(k) = 1 + 3 k ...
MAX, INV, SSQ = range(3)            # ... + these: max|x|, 2^-m, sum (x 2^-m)^2
N, H, X, SAT, K = 0, 16, 17, 18, 19
# joints[i]: u before, max|u|, 2^-m, sum |du| 2^-m; residual filter state, max |residual| counted;
# settling: peak |f_a|, first time at or after the onset, samples there, stack height and row, result
(TV_PREV, TV_MAX, TV_INV, TV_SUM, RES_Z, RES_MAX, PEAK, FIRST_AFTER, N_AFTER, TOP, ROW, SETTLED) = range(12)
J = 12
ON, FIRST, AT_OWN, AT_FIRST, RISES, RISES_BEFORE = range(6)   # alarms[m, i]; A slots
A = 6
COUNT, T_FIRST, T_LAST, STEP_LAST, COUNTED, SEG, EVERY = range(7)   # run; R slots
R = 7
ALPHA, ARM_AFTER, FIRST_ONSET, FILTER, ROWS, CAP, ACTIVE = range(7)   # spec (inputs); P slots
P = 7
SETTLE_FRACTION = 0.05
START_INV = 2.0 ** 1022             # 2^-m before any sample: every normal |x| passes it
_FINITE_MAX = 1.7976931348623157e308


def slot(k: int) -> int:
    """The first slot of signal k in ``segments``."""
    return 1 + 3 * k


@njit(cache=True, inline="always")
def coupling(local, i, q, net, ddq):
    """Z_i of Eq (2) from the actual acceleration and the plant's local split:
    M_i ddq_i + G_i(q_i) + F_i + Z_i = u_i + f_ia; ``net`` = tau - F(q, dq)."""
    g_i = local[i, 1] * np.sin(q[i]) + local[i, 2] * np.cos(q[i]) + local[i, 3]
    return net[i] - local[i, 0] * ddq[i] - g_i


@njit(cache=True, inline="always")
def _max(row, c, a):
    """row[c] = max(row[c], a), a NaN staying once in."""
    if not a <= row[c] and row[c] == row[c]:
        row[c] = a


@njit(cache=True, inline="always")
def _add(row, c, x):
    """x into the signal slots from c; returns the factor its scale 2^-m changed by (1: none)."""
    a = abs(x)
    r = 1.0
    if not a <= row[c + MAX]:
        _max(row, c + MAX, a)
        if a * row[c + INV] >= 1.0 and a <= _FINITE_MAX:
            inv = math.ldexp(1.0, -math.frexp(a)[1])
            r = inv / row[c + INV]
            row[c + SSQ] *= r * r
            row[c + INV] = inv
    y = x * row[c + INV]
    row[c + SSQ] += y * y
    return r


@njit(cache=True, inline="always")
def _segment(breaks, run, t):
    s = int(run[SEG])
    while s < breaks.shape[0] and (t > breaks[s, 0] if breaks[s, 1] != 0.0 else t >= breaks[s, 0]):
        s += 1
    run[SEG] = s
    return s


@njit(cache=True, inline="always")
def _variation(jr, u, first):
    """sum |u[k] - u[k-1]| 2^-m, 2^-m following max|u| (u is finite: the loop stops otherwise)."""
    a = abs(u)
    if a > jr[TV_MAX]:
        jr[TV_MAX] = a
        if a * jr[TV_INV] >= 1.0:
            inv = math.ldexp(1.0, -math.frexp(a)[1])
            jr[TV_SUM] *= inv / jr[TV_INV]
            jr[TV_INV] = inv
    if not first:
        jr[TV_SUM] += abs(u * jr[TV_INV] - jr[TV_PREV] * jr[TV_INV])
    jr[TV_PREV] = u


@njit(cache=True, inline="always")
def _residual(jr, x, alpha, first):
    """One step of y[k] = alpha x[k] + (1 - alpha) y[k-1], y[0] = x[0], as lfilter (fdi.residual) does it."""
    if first:
        jr[RES_Z] = (1.0 - alpha) * x
    y = jr[RES_Z] + alpha * x
    jr[RES_Z] = x * 0.0 - y * (alpha - 1.0)
    return y


@njit(cache=True, inline="always")
def _alarms(alarms, thresholds, i, t, r, own, first_onset):
    """fdi.detect's alarm on joint i at a counted sample, against each set of thresholds."""
    for m in range(thresholds.shape[0]):
        a = alarms[m, i]
        on = r > thresholds[m, i] or r != r
        if on:
            if a[FIRST] != a[FIRST]:
                a[FIRST] = t
            if t >= own and a[AT_OWN] != a[AT_OWN]:
                a[AT_OWN] = t
            if t >= first_onset and a[AT_FIRST] != a[AT_FIRST]:
                a[AT_FIRST] = t
            if a[ON] == 0.0:
                a[RISES] += 1.0
                if t < own:
                    a[RISES_BEFORE] += 1.0
        a[ON] = 1.0 if on else 0.0


@njit(cache=True, inline="always")
def _settle(jr, st, t, k, v, a):
    """A sample at or after the joint's onset: |f_a_hat - f_a| = v, |f_a| = a, plant step k."""
    if jr[N_AFTER] == 0.0:
        jr[FIRST_AFTER] = t
    jr[N_AFTER] += 1.0
    _max(jr, PEAK, a)
    c = SETTLE_FRACTION * jr[PEAK]      # the final band is at least this wide
    if not v <= _FINITE_MAX:
        v = np.inf                      # a non-finite error is outside
    top = int(jr[TOP])
    while top > 0 and st[top - 1, 0] <= c:
        top -= 1
    if not v <= c:
        while top > 0 and st[top - 1, 0] <= v:
            top -= 1
        st[top, 0] = v
        st[top, 1] = k
        top += 1
    jr[TOP] = top


@njit(cache=True, error_model="numpy", nogil=True, _nrt=False)
def sample(tl, stack, t, k, jp, js, local, q, qd, u, held, tau, net, ddq, z_rec, r):
    """Tally the control sample at time t (plant step k), with the values the record takes of it
    (its couplings z_rec[r] where recorded, r >= 0)."""
    run, spec = tl.run, tl.spec
    s = _segment(tl.breaks, run, t)
    first = run[COUNT] == 0.0
    if first:
        run[T_FIRST] = t
    run[COUNT] += 1.0
    run[T_LAST] = t
    run[STEP_LAST] = k
    counted = t >= spec[ARM_AFTER]
    if counted:
        run[COUNTED] += 1.0
    for i in range(q.shape[0]):
        fa = tau[i] - held[i]
        fh = js[i, L.FA_HAT]
        d = fh - fa
        z = z_rec[r, i] if r >= 0 else coupling(local, i, q, net, ddq)
        row = tl.segments[s, i]
        row[N] += 1.0
        _add(row, 1 + 3 * E, qd[i] - q[i])
        rd = _add(row, 1 + 3 * D, d)
        _add(row, 1 + 3 * F, fa)
        _add(row, 1 + 3 * U, u[i])
        rz = _add(row, 1 + 3 * Z, z)
        row[X] = row[X] * (rd * rz) + (d * row[1 + 3 * D + INV]) * (z * row[1 + 3 * Z + INV])
        _max(row, H, abs(fh))
        if abs(u[i]) >= jp[i, L.U_MAX]:
            row[SAT] += 1.0
        jr = tl.joints[i]
        _variation(jr, u[i], first)
        y = abs(_residual(jr, fh, spec[ALPHA], first))
        if counted:
            _max(jr, RES_MAX, y)
            _alarms(tl.alarms, tl.thresholds, i, t, y, tl.onsets[i], spec[FIRST_ONSET])
        if t >= tl.onsets[i]:
            _settle(jr, stack[int(jr[ROW])], t, k, abs(d), abs(fa))


@njit(cache=True, error_model="numpy")
def settle(tl, stack, dt, ctrl_every):
    """Once the run has ended: each faulty joint's SETTLED, the time of the first sample at or
    after its onset from which |f_a_hat - f_a| <= 5 % of its peak |f_a| there at every sample
    (NaN: the last sample is outside, no sample after the onset, or a peak that is not finite)."""
    for i in range(tl.joints.shape[0]):
        jr = tl.joints[i]
        if jr[N_AFTER] == 0.0 or not abs(jr[PEAK]) <= _FINITE_MAX:
            continue
        tol = SETTLE_FRACTION * jr[PEAK]
        st = stack[int(jr[ROW])]
        top = int(jr[TOP])
        while top > 0 and st[top - 1, 0] <= tol:
            top -= 1
        if top == 0:
            jr[SETTLED] = jr[FIRST_AFTER]
        elif st[top - 1, 1] < tl.run[STEP_LAST]:
            jr[SETTLED] = (int(st[top - 1, 1]) + ctrl_every) * dt   # the next sample's time, as the loop takes it
