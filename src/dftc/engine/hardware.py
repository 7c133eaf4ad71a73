"""What each joint module's sensors read and what its actuator delivers (scenario [sensors], [actuators]).

One row of ``hw`` per joint (columns below); a row of zeros is the ideal module: exact
signals, no delay, the command delivered as issued. Each function reads and writes only the
rows of its joint, so every module still sees only its own signals.

Sensing, at each controller sample (period Ts), of joint i:
* position: q quantised to the nearest multiple of the encoder resolution;
* velocity: ``measured`` (dq plus white noise) or ``difference``: the backward difference of the
  quantised position, low-passed by a first-order filter of cutoff ``velocity_cutoff``
  (y_k = a y_(k-1) + (1 - a) x_k, a = exp(-2 pi f_c Ts); no filter at f_c = 0); at the first
  sample, before any difference exists, the module takes the known initial velocity;
* output torque: (1 + scale) tau_s + bias, low-passed (torque_bandwidth, the same filter), plus
  white noise of the declared RMS, quantised to the sensor's resolution;
* all three delayed by ``delay`` whole samples (the first sample's values until then).
The noise is noise.normal keyed by (seed, run, joint, signal), counter = the sample index.

Actuation, at each plant step (dt): the command quantised to ``resolution`` drives a first-order
torque loop of bandwidth w = 2 pi ``bandwidth``; the torque held over the step is the exact mean of
the loop's response over it (tau_a(t) = c + (tau_a0 - c) e^(-w t)), and the loop's state advances to
the step's end.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from dftc.engine import noise

H_Q_RES = 0         # encoder resolution [rad]; 0: exact
H_VEL_DIFF = 1      # 1: velocity from the filtered difference; 0: measured
H_VEL_NOISE = 2     # measured velocity's noise RMS [rad/s]
H_VEL_KEEP = 3      # a of the difference's filter; 0: no filter
H_TAU_NOISE = 4     # torque sensor noise RMS [N m]
H_TAU_BIAS = 5      # [N m]
H_TAU_SCALE = 6     # relative gain error
H_TAU_RES = 7       # [N m]; 0: exact
H_TAU_KEEP = 8      # a of the torque sensor's filter; 0: no filter
H_DELAY = 9         # whole samples
H_ACT_KEEP = 10     # e^(-w dt) of the torque loop; 0: ideal actuator
H_ACT_MEAN = 11     # (1 - e^(-w dt)) / (w dt): the step's mean of the loop's response, per unit of its gap
H_U_RES = 12        # command resolution [N m]; 0: exact
N_HW = 13

S_VELOCITY = 101    # noise streams (the arm's draws use signals below 100, engine/arm_model.py)
S_TORQUE = 102


def keep(cutoff_hz: float, period: float) -> float:
    """a = exp(-2 pi f_c T) of a first-order filter sampled every ``period``; 0 (none) at f_c = 0."""
    return math.exp(-2.0 * math.pi * cutoff_hz * period) if cutoff_hz > 0.0 else 0.0


def step_mean(cutoff_hz: float, period: float) -> float:
    """(1 - a) / (w T) with w = 2 pi f_c, computed without cancellation; 0 at f_c = 0."""
    x = 2.0 * math.pi * cutoff_hz * period
    return -math.expm1(-x) / x if cutoff_hz > 0.0 else 0.0


@njit(cache=True, inline="always")
def quantise(x, res):
    """x rounded to the nearest multiple of ``res`` (res = 0: x)."""
    if res == 0.0:
        return x
    return res * np.floor(x / res + 0.5)


@njit(cache=True)
def sense(hw, key, sample, Ts, q, dq, tau_s, torque, state, hist, qm, dqm, taum):
    """The signals each module reads at controller sample ``sample`` from the true q, dq and tau_s
    (``torque``: the torque sensors are read). ``state`` (n, 3) keeps each joint's last quantised
    position and filter outputs, ``hist`` (3, n, D + 1) the last D + 1 samples for the delay."""
    n = q.shape[0]
    depth = hist.shape[2]
    for i in range(n):
        h = hw[i]
        x = quantise(q[i], h[H_Q_RES])
        if h[H_VEL_DIFF] != 0.0:
            if sample == 0:
                v = dq[i]
            else:
                raw = (x - state[i, 0]) / Ts
                v = raw + h[H_VEL_KEEP] * (state[i, 1] - raw)
            state[i, 1] = v
        else:
            v = dq[i]
            if h[H_VEL_NOISE] != 0.0:
                v += h[H_VEL_NOISE] * noise.normal(key[0], key[1], i, S_VELOCITY, sample)
        state[i, 0] = x
        m = np.nan           # not measured: no module reads a torque sensor
        if torque:
            y = (1.0 + h[H_TAU_SCALE]) * tau_s[i] + h[H_TAU_BIAS]
            if sample > 0:
                y += h[H_TAU_KEEP] * (state[i, 2] - y)
            state[i, 2] = y
            m = y
            if h[H_TAU_NOISE] != 0.0:
                m += h[H_TAU_NOISE] * noise.normal(key[0], key[1], i, S_TORQUE, sample)
            m = quantise(m, h[H_TAU_RES])
        slot = sample % depth
        hist[0, i, slot] = x
        hist[1, i, slot] = v
        hist[2, i, slot] = m
        d = int(h[H_DELAY])
        back = (sample - d) % depth if sample >= d else 0
        qm[i] = hist[0, i, back]
        dqm[i] = hist[1, i, back]
        taum[i] = hist[2, i, back]


@njit(cache=True)
def paired_commands(hw, cmd, sample, u, u_then, u_next):
    """For each module, its own commands that its lagging measurements answer (``cmd`` holds the
    commands of the last samples, by sample modulo its width): u_then, held while this sample's
    measurement was taken (d samples ago), and u_next, which the next measurement will answer;
    with no delay, the last command and NaN (the one issued now)."""
    width = cmd.shape[1]
    for i in range(u.shape[0]):
        d = int(hw[i, H_DELAY])
        if d == 0:
            u_then[i] = u[i]
            u_next[i] = np.nan
        else:
            j = sample - 1 - d
            u_then[i] = cmd[i, j % width] if j >= 0 else 0.0
            u_next[i] = cmd[i, (j + 1) % width] if j + 1 >= 0 else 0.0


@njit(cache=True)
def commands(hw, u, out):
    """What each actuator is given at a sample: the module's command at its resolution."""
    for i in range(u.shape[0]):
        out[i] = quantise(u[i], hw[i, H_U_RES])


@njit(cache=True, inline="always")
def actuate(hw, command, act, held):
    """One plant step of every actuator: ``act`` the torque loops' states, ``held`` the torque each
    delivers over the step (the mean of its response), for the quantised ``command`` (``commands``)."""
    for i in range(command.shape[0]):
        c = command[i]
        a = hw[i, H_ACT_KEEP]
        if a == 0.0:
            held[i] = c
            act[i] = c
        else:
            start = act[i] - c
            held[i] = c + start * hw[i, H_ACT_MEAN]
            act[i] = c + start * a
