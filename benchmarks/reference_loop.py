"""Plain-Python reference of dftc's closed loop for configuration A (2 joints, closed-form plant).

This is the benchmark reference for ``make bench``: the same closed loop that dftc's compiled
engine (``dftc.engine.loop.run_loop``) runs, written out again in straightforward Python with
``math`` scalars, without numba and without calling any of dftc's compiled functions. Only the
*inputs* come from dftc (``dftc.engine.sim.build``): the parameter rows (read through the column
constants of ``dftc.engine.layout``), the RBF centres and widths, the trajectory terms, the friction
table, the closed-form plant parameters, the initial state and the fault programs (evaluated
with the pure-Python ``Program.evaluate`` of ``dftc.components.expr``).

Every equation is re-implemented here: reference trajectory (sum of sinusoids), Gaussian RBF
networks, the observer estimate and propagation (Eqs 8-26), the dual integral sliding-mode
controller (Eqs 34-55, with the boundary-layer switching, the dead zone, the projections, the
clip of g-hat and the sampled regressors that use the previous u / u_c kept in the state),
friction (Eq 63), the closed-form 2-link dynamics, and RK4 with the torque held over the step
(zero-order hold) and the actuator fault torque added at every RK4 stage. The floating-point
operations follow the engine's order, so ``run_rk4`` agrees with ``dftc.engine.sim.simulate`` to
rounding.

Three ways to integrate the same loop:

* ``ReferenceLoop.run_rk4``: fixed-step RK4 with step ``dt``, exactly the engine's scheme;
* ``ReferenceLoop.run_solve_ivp``: the plant between two controller samples integrated by
  ``scipy.integrate.solve_ivp`` with the torque held (one call per sample);
* ``ReferenceLoop.run_python_control``: the loop as a discrete-time
  ``control.NonlinearIOSystem`` (python-control 0.10.2) whose state is [q, dq, the joint
  modules' state rows] and whose update runs the controller and the RK4 plant steps of one
  sample period, simulated with ``control.input_output_response``.

Run as a script for a short timing comparison: ``python benchmarks/reference_loop.py [duration]``.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from dftc.engine import layout as L
from dftc.engine import sim
from dftc.components.faults import onset_step

__all__ = ["ReferenceLoop", "sgn", "rbf", "reference", "friction", "joint_step", "accelerations",
           "rk4_step"]


# ---------------------------------------------------------------------------------------------
# scalar building blocks
# ---------------------------------------------------------------------------------------------

def sgn(x: float) -> float:
    """sign(x): -1, 0 or 1 (nan for nan), as numpy's sign of a float."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # 0.0 or nan


def switching(s: float, phi: float) -> float:
    """sgn(s) for phi <= 0, else sat(s / phi)."""
    if phi <= 0.0:
        return sgn(s)
    r = s / phi
    if r > 1.0:
        return 1.0
    if r < -1.0:
        return -1.0
    return r


def rbf(centres: list, inv: tuple, x0: float, x1: float) -> list:
    """Gaussian RBF outputs exp(-sum_d (x_d - c_kd)^2 / (2 b_d^2)) for 1 or 2 inputs."""
    out = []
    if len(inv) > 1:
        i0, i1 = inv
        for c0, c1 in centres:
            d0 = x0 - c0
            a = d0 * d0 * i0
            d1 = x1 - c1
            a += d1 * d1 * i1
            out.append(math.exp(-a))
    else:
        i0 = inv[0]
        for (c0,) in centres:
            d0 = x0 - c0
            out.append(math.exp(-(d0 * d0 * i0)))
    return out


def dot(x: list, start: int, sig: list) -> float:
    """theta^T sigma with theta = x[start:start + len(sig)], summed in index order."""
    acc = 0.0
    k = start
    for s in sig:
        acc += x[k] * s
        k += 1
    return acc


def reference(terms: list, offset: float, t: float) -> tuple[float, float, float]:
    """(q_d, dq_d, ddq_d) of one joint: offset + sum_k a_k sin(w_k t + phi_k), exact derivatives."""
    q = offset
    dq = 0.0
    ddq = 0.0
    for a, w, phi in terms:
        arg = w * t + phi
        s = math.sin(arg)
        q += a * s
        dq += a * w * math.cos(arg)
        ddq -= a * w * w * s
    return q, dq, ddq


def friction(viscous: float, coulomb: float, pos_amp: float, pos_freq: float, coulomb_vel: float,
             q: float, dq: float) -> float:
    """Eq (63): viscous dq + pos_amp sin(pos_freq q) + coulomb sgn(dq), sgn -> tanh(dq / v_c) if v_c > 0."""
    s = math.tanh(dq / coulomb_vel) if coulomb_vel > 0.0 else sgn(dq)
    return viscous * dq + pos_amp * math.sin(pos_freq * q) + coulomb * s


# ---------------------------------------------------------------------------------------------
# one joint module's nominal local model
# ---------------------------------------------------------------------------------------------

def _f_nominal(p: list, q: float, dq: float) -> float:
    """f_i = -(G_i(q_i) + F_i(q_i, dq_i)) / M_i, or 0 when the nominal model is off."""
    if p[L.USE_NOMINAL] == 0.0:
        return 0.0
    grav = p[L.GRAV_SIN] * math.sin(q) + p[L.GRAV_COS] * math.cos(q) + p[L.GRAV_CONST]
    fr = friction(p[L.FV], p[L.FC], p[L.FP_AMP], p[L.FP_FREQ], p[L.FVC], q, dq)
    return -(grav + fr) / p[L.M_NOM]


def _clip_g(p: list, g: float) -> float:
    gn = 1.0 / p[L.M_NOM]
    lo = p[L.G_LO] * gn
    hi = p[L.G_HI] * gn
    if g < lo:
        return lo
    if g > hi:
        return hi
    return g


def _g_step_allowed(p: list, g_raw: float, step: float) -> bool:
    gn = 1.0 / p[L.M_NOM]
    return not ((g_raw <= p[L.G_LO] * gn and step < 0.0) or (g_raw >= p[L.G_HI] * gn and step > 0.0))


# ---------------------------------------------------------------------------------------------
# one joint module: observer estimate -> controller -> observer propagation
# ---------------------------------------------------------------------------------------------

class _Nets:
    """RBF layouts as plain tuples, and the weight columns of a state row."""

    def __init__(self, networks):
        def lay(n):
            centres = [tuple(float(v) for v in row) for row in np.asarray(n.centres)]
            inv = tuple(1.0 / (2.0 * (float(w) * float(w))) for w in np.asarray(n.widths))
            return centres, inv

        self.f = lay(networks.f)
        self.g = lay(networks.g)
        self.po = lay(networks.p_obs)
        self.pc = lay(networks.p_ctrl)
        kf, kg, kpo, kpc = (len(self.f[0]), len(self.g[0]), len(self.po[0]), len(self.pc[0]))
        self.thfo = L.WEIGHTS
        self.thgo = self.thfo + kf
        self.thpo = self.thgo + kg
        self.thf = self.thpo + kpo
        self.thg = self.thf + kf
        self.thp = self.thg + kg
        self.width = self.thp + kpc


def joint_step(p: list, x: list, q: float, dq: float, qd: float, dqd: float, ddqd: float,
               nets: _Nets, Ts: float) -> float:
    """One sample of one joint module; mutates its state row ``x`` (a list), returns u_i."""
    sig_f = rbf(nets.f[0], nets.f[1], q, dq)
    sig_g = rbf(nets.g[0], nets.g[1], q, 0.0)

    # --- observer estimate, Eqs (25)-(26) -----------------------------------------------------
    gn = 1.0 / p[L.M_NOM]
    e2 = dq - x[L.X2_HAT]
    v2s = p[L.KAPPA2] * e2 / (abs(e2) + p[L.SIGMA])
    g_raw_o = gn + dot(x, nets.thgo, sig_g)
    g_hat_o = _clip_g(p, g_raw_o)
    fa_hat = (v2s + x[L.DELTA_HAT]) / g_hat_o

    # --- controller, Eqs (34)-(55) --------------------------------------------------------------
    k1 = p[L.K1]
    rho1 = p[L.RHO1]
    e_p = qd - q
    s_p = e_p + k1 * x[L.INT_EP]
    w_d = dqd + k1 * e_p + rho1 * s_p
    e_v = w_d - dq
    s_v = e_v + p[L.K2] * x[L.INT_EV]
    de_p = dqd - dq
    dw_d = ddqd + k1 * de_p + rho1 * (de_p + k1 * e_p)
    f_hat = _f_nominal(p, q, dq) + dot(x, nets.thf, sig_f)
    g_raw = gn + dot(x, nets.thg, sig_g)
    g_hat = _clip_g(p, g_raw)
    sig_pc = rbf(nets.pc[0], nets.pc[1], abs(s_v), 0.0)
    v_c = -sgn(s_v) * dot(x, nets.thp, sig_pc)
    u_c = (-f_hat - v_c + dw_d + p[L.K2] * e_v + p[L.MU] * s_v
           + p[L.RHO2] * switching(s_v, p[L.PHI])) / g_hat
    u = u_c - p[L.COMPENSATE] * fa_hat
    ef = -Ts * p[L.ETA_F] * s_v
    j = nets.thf
    for s in sig_f:
        x[j] += ef * s
        j += 1
    step = -Ts * p[L.ETA_G] * s_v * x[L.UC]         # regressor: the previous sample's u_c
    if _g_step_allowed(p, g_raw, step):
        j = nets.thg
        for s in sig_g:
            x[j] += step * s
            j += 1
    excess = abs(s_v) - p[L.P_DEADZONE]              # dead zone of theta_p
    if excess > 0.0:
        ep = Ts * p[L.ETA_P] * excess
        pmax = p[L.P_MAX]
        j = nets.thp
        for s in sig_pc:
            x[j] = min(x[j] + ep * s, pmax)
            j += 1
    x[L.INT_EP] += Ts * e_p
    x[L.INT_EV] += Ts * e_v
    x[L.S_P] = s_p
    x[L.S_V] = s_v
    x[L.UC] = u_c

    # --- observer propagation, Eqs (8), (9), (17), (21)-(24) -----------------------------------
    e1 = q - x[L.X1_HAT]
    f_hat_o = _f_nominal(p, q, dq) + dot(x, nets.thfo, sig_f)
    sig_po = rbf(nets.po[0], nets.po[1], abs(e2), 0.0)
    v_o = sgn(e2) * dot(x, nets.thpo, sig_po)
    x1 = x[L.X1_HAT] + Ts * (x[L.X2_HAT] + p[L.KAPPA1] * sgn(e1))
    x2 = x[L.X2_HAT] + Ts * (f_hat_o + g_hat_o * u + v_o + v2s + x[L.DELTA_HAT])
    ef = Ts * p[L.ETA_FO] * e2
    j = nets.thfo
    for s in sig_f:
        x[j] += ef * s
        j += 1
    step = Ts * p[L.ETA_GO] * e2 * x[L.U]           # regressor: the torque held over the last period
    if _g_step_allowed(p, g_raw_o, step):
        j = nets.thgo
        for s in sig_g:
            x[j] += step * s
            j += 1
    ep = Ts * p[L.ETA_PO] * abs(e2)
    pomax = p[L.PO_MAX]
    j = nets.thpo
    for s in sig_po:
        x[j] = min(max(x[j] + ep * s, 0.0), pomax)
        j += 1
    x[L.DELTA_HAT] += Ts * p[L.LAMBDA] * e2
    x[L.X1_HAT] = x1
    x[L.X2_HAT] = x2

    x[L.U] = u
    x[L.FA_HAT] = fa_hat
    x[L.G_HAT_O] = g_hat_o
    x[L.E2] = e2
    return u


# ---------------------------------------------------------------------------------------------
# plant: closed-form 2-link arm + friction + actuator faults, RK4 with the torque held
# ---------------------------------------------------------------------------------------------

def accelerations(cf: tuple, fric: list, faults: list, t: float, q0: float, q1: float,
                  dq0: float, dq1: float, u0: float, u1: float, step: int | None = None) -> tuple[float, float]:
    """ddq of the 2-link arm under the command u plus the active fault torques, minus friction.

    A fault is active from its onset time (``step`` None, continuous time) or, inside the fixed-step
    RK4, in every stage of the plant steps from its onset step on (as the engine does).
    """
    tau = [u0, u1]
    qq = (q0, q1)
    dd = (dq0, dq1)
    for j, onset, onset_k, prog in faults:
        if (t >= onset) if step is None else (step >= onset_k):
            tau[j] += prog.evaluate(qq[j], dd[j], t, max(t - onset, 0.0))
    r0 = tau[0] - friction(*fric[0], q0, dq0)
    r1_ = tau[1] - friction(*fric[1], q1, dq1)
    m1, lc1, I1, l1, m2, lc2, I2, g = cf
    a = m1 * lc1 * lc1 + I1 + m2 * (l1 * l1 + lc2 * lc2) + I2
    b = m2 * l1 * lc2
    d = m2 * lc2 * lc2 + I2
    c2 = math.cos(q1)
    s2 = math.sin(q1)
    M11 = a + 2.0 * b * c2
    M12 = d + b * c2
    M22 = d
    h = -b * s2
    s12 = math.sin(q0 + q1)
    G1 = -(m1 * lc1 + m2 * l1) * g * math.sin(q0) - m2 * lc2 * g * s12
    G2 = -m2 * lc2 * g * s12
    r1 = r0 - (h * dq1 * dq0 + h * (dq0 + dq1) * dq1) - G1
    r2 = r1_ - (-h * dq0 * dq0) - G2
    det = M11 * M22 - M12 * M12
    return (M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


def rk4_step(cf, fric, faults, t, q, dq, u, dt, k):
    """RK4 plant step number k, of size dt from (q, dq) with the torque u held; returns (q, dq) lists."""
    q0, q1 = q
    v0, v1 = dq
    u0, u1 = u
    a10, a11 = accelerations(cf, fric, faults, t, q0, q1, v0, v1, u0, u1, k)
    h = 0.5 * dt
    s0 = v0 + h * a10
    s1 = v1 + h * a11
    a20, a21 = accelerations(cf, fric, faults, t + 0.5 * dt, q0 + h * v0, q1 + h * v1, s0, s1, u0, u1, k)
    k2q0, k2q1 = s0, s1
    s0 = v0 + h * a20
    s1 = v1 + h * a21
    a30, a31 = accelerations(cf, fric, faults, t + 0.5 * dt, q0 + h * k2q0, q1 + h * k2q1, s0, s1, u0, u1, k)
    k3q0, k3q1 = s0, s1
    s0 = v0 + dt * a30
    s1 = v1 + dt * a31
    a40, a41 = accelerations(cf, fric, faults, t + dt, q0 + dt * k3q0, q1 + dt * k3q1, s0, s1, u0, u1, k)
    k4q0, k4q1 = s0, s1
    w = dt / 6.0
    return ([q0 + w * (v0 + 2.0 * k2q0 + 2.0 * k3q0 + k4q0),
             q1 + w * (v1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1)],
            [v0 + w * (a10 + 2.0 * a20 + 2.0 * a30 + a40),
             v1 + w * (a11 + 2.0 * a21 + 2.0 * a31 + a41)])


# ---------------------------------------------------------------------------------------------
# the closed loop
# ---------------------------------------------------------------------------------------------

def take_inputs(loop, scenario):
    """Set what both references take from ``dftc.engine.sim.build(scenario)`` on ``loop`` (scenario, timing,
    faults as (joint, onset, onset step, program)); returns the Built. Configuration A and
    expression faults only."""
    b = sim.build(scenario)
    who = type(loop).__name__
    if b.plant.n != 2 or b.plant.kind != 0:
        raise ValueError(f"{who} covers the closed-form 2-link plant (robot.model = 'config_a')")
    if any(f.get("kind", "expression") != "expression" for f in scenario.faults):
        raise ValueError(f"{who} covers expression faults only")
    if scenario.observer["level"] != "local" or scenario.controller["kind"] != "dftc":
        raise ValueError(f"{who} covers the paper's DSMO and DFTC controller only (observer.level = 'local', "
                         "controller.kind = 'dftc')")
    loop.scenario, loop.built, loop.n = scenario, b, 2
    loop.dt = float(scenario.simulation["dt"])
    loop.ctrl_every = int(b.ctrl_every)
    loop.Ts = loop.dt * loop.ctrl_every
    loop.n_steps = int(b.n_steps)
    loop.faults = [(f["joint"] - 1, float(f["onset"]), onset_step(f["onset"], loop.dt), prog)
                   for f, prog in zip(scenario.faults, scenario.programs)]
    return b


class ReferenceLoop:
    """Configuration A's closed loop in plain Python; inputs from ``dftc.engine.sim.build(scenario)``.

    ``states`` (2, W) holds both joint modules' state rows (layout of ``dftc.engine.layout``); every
    ``run_*`` method starts again from the initial state.
    """

    def __init__(self, scenario):
        b = take_inputs(self, scenario)
        self.params = [[float(v) for v in row] for row in b.params]
        self.nets = _Nets(b.networks)
        terms, counts, offsets = b.trajectory
        self.traj = [([tuple(float(v) for v in terms[i, k]) for k in range(int(counts[i]))], float(offsets[i]))
                     for i in range(self.n)]
        self.cf = tuple(float(v) for v in b.plant.cf_params)
        self.fric = [tuple(float(v) for v in row) for row in b.plant.friction[:, :5]]   # Eq (63); no Stribeck term (ideal arms)
        self.q0 = [float(v) for v in b.q0]
        self.dq0 = [float(v) for v in b.dq0]
        self.states = np.zeros((self.n, self.nets.width))
        self.reset()

    # --- pieces ---------------------------------------------------------------------------------
    def initial_states(self) -> np.ndarray:
        """Zero weights and integrals; each observer starts at its joint's initial state."""
        x = np.zeros((self.n, self.nets.width))
        x[:, L.X1_HAT] = self.q0
        x[:, L.X2_HAT] = self.dq0
        return x

    def reset(self) -> None:
        self.states[:] = self.initial_states()

    def _control(self, rows: list, t: float, q, dq) -> list:
        """Both joint modules at time t on their own signals; mutates the row lists ``rows``."""
        u = []
        for i in range(self.n):
            terms, offset = self.traj[i]
            qd, dqd, ddqd = reference(terms, offset, t)
            u.append(joint_step(self.params[i], rows[i], q[i], dq[i], qd, dqd, ddqd, self.nets, self.Ts))
        return u

    def controller(self, t: float, q, dq) -> np.ndarray:
        """One controller sample of both joint modules (mutates ``states``); returns u."""
        rows = self.states.tolist()
        u = self._control(rows, float(t), [float(v) for v in q], [float(v) for v in dq])
        self.states[:] = rows
        return np.array(u)

    def rhs(self, t: float, q, dq, u) -> np.ndarray:
        """Plant accelerations ddq under the held command u plus the active fault torques."""
        return np.array(accelerations(self.cf, self.fric, self.faults, float(t), float(q[0]), float(q[1]),
                                      float(dq[0]), float(dq[1]), float(u[0]), float(u[1])))

    # --- fixed-step RK4, as the compiled engine ------------------------------------------------
    def run_rk4(self, n_steps: int | None = None):
        """``n_steps`` plant steps of dt (default: the scenario's); returns (t, q, dq, u) at every
        controller sample, recorded before the plant step of that sample, as the engine does."""
        n_steps = self.n_steps if n_steps is None else int(n_steps)
        self.reset()
        rows = self.states.tolist()
        cf, fric, faults, dt = self.cf, self.fric, self.faults, self.dt
        q, dq = list(self.q0), list(self.dq0)
        u = [0.0] * self.n
        ts, qs, dqs, us = [], [], [], []
        for k in range(n_steps):
            t = k * dt
            if k % self.ctrl_every == 0:
                u = self._control(rows, t, q, dq)
                ts.append(t)
                qs.append(q)
                dqs.append(dq)
                us.append(u)
            q, dq = rk4_step(cf, fric, faults, t, q, dq, u, dt, k)
        self.states[:] = rows
        return np.array(ts), np.array(qs).reshape(-1, 2), np.array(dqs).reshape(-1, 2), np.array(us).reshape(-1, 2)

    # --- scipy solve_ivp between samples -------------------------------------------------------
    def run_solve_ivp(self, n_steps: int | None = None, **solver_kwargs):
        """``n_steps`` controller samples; between samples k and k+1 the plant y = [q, dq] is
        integrated by ``scipy.integrate.solve_ivp`` over [t_k, t_k + Ts] with u held (one call per
        sample, ``solver_kwargs`` passed on: default RK45, rtol 1e-3). Returns (t, q, dq, u) at the
        samples, recorded before the step."""
        from scipy.integrate import solve_ivp

        n_samples = self._default_samples() if n_steps is None else int(n_steps)
        self.reset()
        rows = self.states.tolist()
        cf, fric, faults = self.cf, self.fric, self.faults

        def fun(t, y, u0, u1):
            a0, a1 = accelerations(cf, fric, faults, t, y[0], y[1], y[2], y[3], u0, u1)
            return [y[2], y[3], a0, a1]

        y = np.array(self.q0 + self.dq0)
        ts, qs, dqs, us = [], [], [], []
        for k in range(n_samples):
            t = (k * self.ctrl_every) * self.dt
            q, dq = y[:2].tolist(), y[2:].tolist()
            u = self._control(rows, t, q, dq)
            ts.append(t)
            qs.append(q)
            dqs.append(dq)
            us.append(u)
            sol = solve_ivp(fun, (t, t + self.Ts), y, args=(u[0], u[1]), **solver_kwargs)
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
            y = sol.y[:, -1]
        self.states[:] = rows
        return np.array(ts), np.array(qs).reshape(-1, 2), np.array(dqs).reshape(-1, 2), np.array(us).reshape(-1, 2)

    # --- python-control discrete-time system ----------------------------------------------------
    def python_control_system(self):
        """The closed loop as a discrete-time ``control.NonlinearIOSystem`` (dt = Ts).

        State z = [q (2), dq (2), joint module 1's state row, joint module 2's state row]; no
        inputs; outputs [q, dq]. The update function works from z alone: it runs both joint modules
        at t, then the ctrl_every RK4 plant steps of the sample period with the new torque held.
        """
        import control

        n, W, dt, ce, Ts = self.n, self.nets.width, self.dt, self.ctrl_every, self.Ts
        cf, fric, faults = self.cf, self.fric, self.faults

        def update(t, z, u_in, params):
            zl = np.asarray(z, dtype=float).tolist()
            q, dq = zl[0:n], zl[n:2 * n]
            rows = [zl[2 * n + i * W:2 * n + (i + 1) * W] for i in range(n)]
            k0 = int(round(t / Ts)) * ce                 # plant step index of this sample
            u = self._control(rows, k0 * dt, q, dq)
            for j in range(ce):
                q, dq = rk4_step(cf, fric, faults, (k0 + j) * dt, q, dq, u, dt, k0 + j)
            return np.array(q + dq + rows[0] + rows[1])

        def output(t, z, u_in, params):
            return np.asarray(z[:2 * n])

        return control.nlsys(update, output, inputs=0, outputs=2 * n, states=2 * n + n * W, dt=Ts,
                             name="dftc_reference_loop")

    def run_python_control(self, n_steps: int | None = None):
        """``n_steps`` controller samples through ``control.input_output_response`` with
        T = Ts * arange(n_steps + 1); returns (t, q, dq) at the n_steps + 1 times of T."""
        import control

        n_samples = self._default_samples() if n_steps is None else int(n_steps)
        sys_ = self.python_control_system()
        z0 = np.concatenate([self.q0, self.dq0, self.initial_states().ravel()])
        T = self.Ts * np.arange(n_samples + 1)
        resp = control.input_output_response(sys_, T, 0.0, z0)
        y = np.asarray(resp.outputs)
        return np.asarray(resp.time), y[:2].T.copy(), y[2:4].T.copy()

    def _default_samples(self) -> int:
        return (self.n_steps + self.ctrl_every - 1) // self.ctrl_every


def _timings(duration: float = 0.05, repeat: int = 3) -> dict:
    """µs per controller sample of each integration on a ``duration`` run of paper_config_a,
    best of ``repeat`` (imports done beforehand, so the figures are the loops' own cost)."""
    import control  # noqa: F401
    import scipy.integrate  # noqa: F401

    from dftc.io import scenario

    sc = scenario.shipped("paper_config_a").replace({"simulation.duration": duration, "faults": []})
    ref = ReferenceLoop(sc)
    n = ref._default_samples()
    out = {}
    for name, fn in [("run_rk4", lambda: ref.run_rk4()),
                     ("run_solve_ivp(RK45, rtol=1e-3)", lambda: ref.run_solve_ivp(n)),
                     ("run_solve_ivp(DOP853, rtol=1e-10, atol=1e-12)",
                      lambda: ref.run_solve_ivp(n, method="DOP853", rtol=1e-10, atol=1e-12)),
                     ("run_python_control", lambda: ref.run_python_control(n))]:
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        out[name] = best / n * 1e6
    return out


if __name__ == "__main__":
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 0.05
    for k, v in _timings(dur).items():
        print(f"{k:48s} {v:10.1f} us/sample")
