"""numpy reference of dftc's closed loop for configuration A (2 joints, closed-form plant).

This is a benchmark reference for ``make bench``, next to ``reference_loop.py`` (the same loop in
scalar Python with ``math``): the closed loop that dftc's compiled engine
(``dftc.engine.loop.run_loop``) runs, written in straightforward Python + numpy, without numba
and without calling any of dftc's compiled functions. States and weights are numpy arrays, the
RBF layers are vectorized over their (K, D) centres, network outputs are ``w @ sigma``, the
adaptation laws are array updates with ``np.clip`` / ``np.minimum`` projections, the plant is
``np.linalg.solve(M(q), tau - F - C(q, dq) dq - G(q))`` with friction vectorized over the
joints, and RK4 runs on the stacked state ``[q, dq]``. Its purpose is to measure what this style
costs next to the scalar reference and the compiled engine, so it is kept idiomatic rather than
tuned.

Only the *inputs* come from dftc (``dftc.engine.sim.build``): the parameter rows (read through the
column constants of ``dftc.engine.layout``), the RBF centres and widths, the trajectory terms, the
friction table, the closed-form plant parameters, the initial state and the fault programs
(evaluated with the pure-Python ``Program.evaluate`` of ``dftc.components.expr``).

Vectorized sums, BLAS dot products, numpy's exp/sin/tanh and LAPACK's LU solve round differently
from the engine's scalar code, so ``run_rk4`` agrees with ``dftc.engine.sim.simulate`` to rounding, not
bit for bit (tests/test_reference_numpy.py states the agreement measured).

Run as a script for a short timing comparison with the scalar reference:
``python benchmarks/reference_numpy.py [duration]``.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from dftc.engine import layout as L

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_loop import take_inputs  # noqa: E402  (the inputs both references read the same way)

__all__ = ["NumpyReferenceLoop", "rbf", "reference", "friction", "mass_matrix", "coriolis",
           "gravity", "accelerations", "joint_step"]


# ---------------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------------

def rbf(centres: np.ndarray, inv_two_b2: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Gaussian RBF layer: sigma_k = exp(-sum_d (x_d - c_kd)^2 / (2 b_d^2)) over centres (K, D)."""
    return np.exp(-(((x - centres) ** 2) * inv_two_b2).sum(axis=1))


def reference(terms: np.ndarray, offsets: np.ndarray, t: float):
    """(q_d, dq_d, ddq_d) of every joint: offset + sum_k a_k sin(w_k t + phi_k), exact derivatives.

    ``terms`` (n, K, 3) holds (a, w, phi); unused slots are zero and contribute nothing.
    """
    a, w, phi = terms[..., 0], terms[..., 1], terms[..., 2]
    arg = w * t + phi
    s = np.sin(arg)
    qd = offsets + (a * s).sum(axis=1)
    dqd = (a * w * np.cos(arg)).sum(axis=1)
    ddqd = -(a * w * w * s).sum(axis=1)
    return qd, dqd, ddqd


def friction(table: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Eq (63) for every joint: viscous dq + amp sin(freq q) + coulomb sgn(dq), sgn -> tanh(dq / v_c) if v_c > 0.

    ``table`` (n, 5) has the columns of dftc.robot.friction (viscous, coulomb, amp, freq, v_c).
    """
    fv, fc, amp, freq, vc = table.T
    smooth = vc > 0.0
    s = np.where(smooth, np.tanh(dq / np.where(smooth, vc, 1.0)), np.sign(dq))
    return fv * dq + amp * np.sin(freq * q) + fc * s


def mass_matrix(cf: np.ndarray, q: np.ndarray) -> np.ndarray:
    """M(q) of the 2-link arm (angles from the upright, q2 relative to link 1)."""
    m1, lc1, I1, l1, m2, lc2, I2, g = cf
    a = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2) + I2
    b = m2 * l1 * lc2
    d = m2 * lc2 * lc2 + I2
    c2 = np.cos(q[1])
    return np.array([[a + 2.0 * b * c2, d + b * c2],
                     [d + b * c2, d]])


def coriolis(cf: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, dq) of the 2-link arm, h = -m2 l1 lc2 sin q2."""
    h = -(cf[4] * cf[3] * cf[5]) * np.sin(q[1])
    return np.array([[h * dq[1], h * (dq[0] + dq[1])],
                     [-h * dq[0], 0.0]])


def gravity(cf: np.ndarray, q: np.ndarray) -> np.ndarray:
    """G(q) of the 2-link arm."""
    m1, lc1, I1, l1, m2, lc2, I2, g = cf
    s12 = np.sin(q[0] + q[1])
    return np.array([-(m1 * lc1 + m2 * l1) * g * np.sin(q[0]) - m2 * lc2 * g * s12,
                     -m2 * lc2 * g * s12])


def accelerations(cf, fric, faults, step, t, q, dq, u) -> np.ndarray:
    """ddq = M^-1 (tau - F - C dq - G), tau = the held command u plus the torques of the faults
    active in plant step ``step`` (from their onset step on, as the engine does)."""
    tau = u.copy()
    for j, onset, onset_k, prog in faults:
        if step >= onset_k:
            tau[j] += prog.evaluate(q[j], dq[j], t, max(t - onset, 0.0))
    F = friction(fric, q, dq)
    return np.linalg.solve(mass_matrix(cf, q), tau - F - coriolis(cf, q, dq) @ dq - gravity(cf, q))


def rk4_step(cf, fric, faults, k, t, y, u, dt) -> np.ndarray:
    """RK4 plant step number k of the stacked state y = [q, dq] with the torque u held."""
    n = y.shape[0] // 2

    def f(t, y):
        return np.concatenate([y[n:], accelerations(cf, fric, faults, k, t, y[:n], y[n:], u)])

    k1 = f(t, y)
    k2 = f(t + 0.5 * dt, y + 0.5 * dt * k1)
    k3 = f(t + 0.5 * dt, y + 0.5 * dt * k2)
    k4 = f(t + dt, y + dt * k3)
    return y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# ---------------------------------------------------------------------------------------------
# one joint module: observer estimate -> controller -> observer propagation
# ---------------------------------------------------------------------------------------------

class _Nets:
    """RBF layouts (centres, 1 / (2 b^2)) and the weight slices of a state row."""

    def __init__(self, networks):
        def lay(n):
            widths = np.asarray(n.widths, dtype=float)
            return np.asarray(n.centres, dtype=float), 1.0 / (2.0 * widths ** 2)

        self.f = lay(networks.f)
        self.g = lay(networks.g)
        self.po = lay(networks.p_obs)
        self.pc = lay(networks.p_ctrl)
        sizes = [len(self.f[0]), len(self.g[0]), len(self.po[0]), len(self.f[0]), len(self.g[0]),
                 len(self.pc[0])]
        starts = L.WEIGHTS + np.concatenate([[0], np.cumsum(sizes)])
        (self.thfo, self.thgo, self.thpo, self.thf, self.thg, self.thp) = (
            slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:]))
        self.width = int(starts[-1])


def _f_nominal(p: np.ndarray, q: float, dq: float) -> float:
    """f_i = -(G_i(q_i) + F_i(q_i, dq_i)) / M_i, or 0 when the nominal model is off."""
    if p[L.USE_NOMINAL] == 0.0:
        return 0.0
    grav = p[L.GRAV_SIN] * np.sin(q) + p[L.GRAV_COS] * np.cos(q) + p[L.GRAV_CONST]
    fr = friction(p[None, [L.FV, L.FC, L.FP_AMP, L.FP_FREQ, L.FVC]], np.array([q]), np.array([dq]))[0]
    return -(grav + fr) / p[L.M_NOM]


def _g_band(p: np.ndarray):
    gn = 1.0 / p[L.M_NOM]
    return gn, p[L.G_LO] * gn, p[L.G_HI] * gn


def joint_step(p: np.ndarray, x: np.ndarray, q: float, dq: float, qd: float, dqd: float,
               ddqd: float, nets: _Nets, Ts: float) -> float:
    """One sample of one joint module; updates its state row ``x`` in place, returns u_i."""
    theta_fo, theta_go, theta_po = x[nets.thfo], x[nets.thgo], x[nets.thpo]   # views into x
    theta_f, theta_g, theta_p = x[nets.thf], x[nets.thg], x[nets.thp]
    sig_f = rbf(*nets.f, np.array([q, dq]))
    sig_g = rbf(*nets.g, np.array([q]))
    gn, g_lo, g_hi = _g_band(p)

    # --- observer estimate, Eqs (25)-(26) -----------------------------------------------------
    e2 = dq - x[L.X2_HAT]
    v2s = p[L.KAPPA2] * e2 / (abs(e2) + p[L.SIGMA])
    g_raw_o = gn + theta_go @ sig_g
    g_hat_o = np.clip(g_raw_o, g_lo, g_hi)
    fa_hat = (v2s + x[L.DELTA_HAT]) / g_hat_o

    # --- controller, Eqs (34)-(55) --------------------------------------------------------------
    k1, k2, rho1 = p[L.K1], p[L.K2], p[L.RHO1]
    e_p = qd - q
    s_p = e_p + k1 * x[L.INT_EP]
    w_d = dqd + k1 * e_p + rho1 * s_p
    e_v = w_d - dq
    s_v = e_v + k2 * x[L.INT_EV]
    de_p = dqd - dq
    dw_d = ddqd + k1 * de_p + rho1 * (de_p + k1 * e_p)
    f_hat = _f_nominal(p, q, dq) + theta_f @ sig_f
    g_raw = gn + theta_g @ sig_g
    g_hat = np.clip(g_raw, g_lo, g_hi)
    sig_pc = rbf(*nets.pc, np.array([abs(s_v)]))
    v_c = -np.sign(s_v) * (theta_p @ sig_pc)
    if p[L.PHI] > 0.0:
        sw = np.clip(s_v / p[L.PHI], -1.0, 1.0)
    else:
        sw = np.sign(s_v)
    u_c = (-f_hat - v_c + dw_d + k2 * e_v + p[L.MU] * s_v + p[L.RHO2] * sw) / g_hat
    u = u_c - p[L.COMPENSATE] * fa_hat
    theta_f += -Ts * p[L.ETA_F] * s_v * sig_f
    step = -Ts * p[L.ETA_G] * s_v * x[L.UC]          # regressor: the previous sample's u_c
    if not ((g_raw <= g_lo and step < 0.0) or (g_raw >= g_hi and step > 0.0)):
        theta_g += step * sig_g
    excess = abs(s_v) - p[L.P_DEADZONE]             # dead zone of theta_p
    if excess > 0.0:
        theta_p[:] = np.minimum(theta_p + Ts * p[L.ETA_P] * excess * sig_pc, p[L.P_MAX])
    x[L.INT_EP] += Ts * e_p
    x[L.INT_EV] += Ts * e_v
    x[L.S_P] = s_p
    x[L.S_V] = s_v
    x[L.UC] = u_c

    # --- observer propagation, Eqs (8), (9), (17), (21)-(24) -----------------------------------
    e1 = q - x[L.X1_HAT]
    f_hat_o = _f_nominal(p, q, dq) + theta_fo @ sig_f
    sig_po = rbf(*nets.po, np.array([abs(e2)]))
    v_o = np.sign(e2) * (theta_po @ sig_po)
    x1 = x[L.X1_HAT] + Ts * (x[L.X2_HAT] + p[L.KAPPA1] * np.sign(e1))
    x2 = x[L.X2_HAT] + Ts * (f_hat_o + g_hat_o * u + v_o + v2s + x[L.DELTA_HAT])
    theta_fo += Ts * p[L.ETA_FO] * e2 * sig_f
    step = Ts * p[L.ETA_GO] * e2 * x[L.U]            # regressor: the torque held over the last period
    if not ((g_raw_o <= g_lo and step < 0.0) or (g_raw_o >= g_hi and step > 0.0)):
        theta_go += step * sig_g
    theta_po[:] = np.clip(theta_po + Ts * p[L.ETA_PO] * abs(e2) * sig_po, 0.0, p[L.PO_MAX])
    x[L.DELTA_HAT] += Ts * p[L.LAMBDA] * e2
    x[L.X1_HAT] = x1
    x[L.X2_HAT] = x2

    x[L.U] = u
    x[L.FA_HAT] = fa_hat
    x[L.G_HAT_O] = g_hat_o
    x[L.E2] = e2
    return u


# ---------------------------------------------------------------------------------------------
# the closed loop
# ---------------------------------------------------------------------------------------------

class NumpyReferenceLoop:
    """Configuration A's closed loop in Python + numpy; inputs from ``dftc.engine.sim.build(scenario)``.

    ``states`` (2, W) holds both joint modules' state rows (layout of ``dftc.engine.layout``);
    ``run_rk4`` starts again from the initial state.
    """

    def __init__(self, scenario):
        b = take_inputs(self, scenario)
        self.params = np.array(b.params, dtype=float)
        self.nets = _Nets(b.networks)
        terms, counts, offsets = b.trajectory
        self.terms = np.array(terms, dtype=float)
        self.terms[np.arange(self.terms.shape[1])[None, :] >= np.asarray(counts)[:, None]] = 0.0
        self.offsets = np.array(offsets, dtype=float)
        self.cf = np.array(b.plant.cf_params, dtype=float)
        self.fric = np.array(b.plant.friction[:, :5], dtype=float)   # Eq (63); no Stribeck term (ideal arms)
        self.q0 = np.array(b.q0, dtype=float)
        self.dq0 = np.array(b.dq0, dtype=float)
        self.states = self.initial_states()

    def initial_states(self) -> np.ndarray:
        """Zero weights and integrals; each observer starts at its joint's initial state."""
        x = np.zeros((self.n, self.nets.width))
        x[:, L.X1_HAT] = self.q0
        x[:, L.X2_HAT] = self.dq0
        return x

    def controller(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """One controller sample of both joint modules (updates ``states``); returns u."""
        qd, dqd, ddqd = reference(self.terms, self.offsets, t)
        return np.array([joint_step(self.params[i], self.states[i], q[i], dq[i], qd[i], dqd[i], ddqd[i],
                                    self.nets, self.Ts) for i in range(self.n)])

    def run_rk4(self, n_steps: int | None = None):
        """``n_steps`` plant steps of dt (default: the scenario's); returns (t, q, dq, u) at every
        controller sample, recorded before the plant step of that sample, as the engine does."""
        n_steps = self.n_steps if n_steps is None else int(n_steps)
        self.states = self.initial_states()
        n, dt = self.n, self.dt
        y = np.concatenate([self.q0, self.dq0])
        u = np.zeros(n)
        ts, ys, us = [], [], []
        for k in range(n_steps):
            t = k * dt
            if k % self.ctrl_every == 0:
                u = self.controller(t, y[:n], y[n:])
                ts.append(t)
                ys.append(y)
                us.append(u)
            y = rk4_step(self.cf, self.fric, self.faults, k, t, y, u, dt)
        ys = np.array(ys).reshape(-1, 2 * n)
        return np.array(ts), ys[:, :n].copy(), ys[:, n:].copy(), np.array(us).reshape(-1, n)


def _timings(duration: float = 0.05, repeat: int = 3) -> dict:
    """µs per plant step of ``run_rk4`` here and in reference_loop.py on a ``duration`` run of
    paper_config_a, best of ``repeat``, measured in this process."""
    from pathlib import Path

    from dftc.io import scenario

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from reference_loop import ReferenceLoop

    sc = scenario.shipped("paper_config_a").replace({"simulation.duration": duration, "faults": []})
    out = {}
    for name, loop in [("NumpyReferenceLoop.run_rk4", NumpyReferenceLoop(sc)),
                       ("ReferenceLoop.run_rk4", ReferenceLoop(sc))]:
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            loop.run_rk4()
            best = min(best, time.perf_counter() - t0)
        out[name] = best / loop.n_steps * 1e6
    return out


if __name__ == "__main__":
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 0.05
    for k, v in _timings(dur).items():
        print(f"{k:32s} {v:10.1f} us/step")
