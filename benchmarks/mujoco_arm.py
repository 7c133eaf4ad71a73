"""Configuration A's 2-link arm in MuJoCo: the physics-engine floor for `make bench`.

The same arm as dftc's closed-form model (masses, centres of mass, inertias about the joint axes,
gravity, angles from the upright), stepped by MuJoCo's Euler integrator at the same dt with a
trivial PD torque computed inside MuJoCo (position actuators with kp, kv), so that
``mj_step(model, data, nstep)`` keeps the whole loop in C. ``check_dynamics`` compares MuJoCo's
mass matrix and bias forces with dftc's closed form at random states.
"""
from __future__ import annotations

import time
from contextlib import contextmanager

import mujoco
import numpy as np

from dftc.robot.closed_form import config_a_params, two_link_C, two_link_G, two_link_M


def mjcf(params=None, dt: float = 1e-4, kp: float = 100.0, kv: float = 20.0) -> str:
    """MJCF text of the arm: links along +y at q = 0, hinges about z, gravity along -y.

    MuJoCo requires a physical inertia (A + B >= C), so the two minor principal moments are set to
    the joint-axis one; they do not enter a planar arm's dynamics.
    """
    m1, lc1, I1, l1, m2, lc2, I2, g = (float(v) for v in (config_a_params() if params is None else params))
    dt, kp, kv = float(dt), float(kp), float(kv)
    return f"""<mujoco model="config_a">
  <option timestep="{dt!r}" integrator="Euler" gravity="0 {-g!r} 0"><flag contact="disable"/></option>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <inertial pos="0 {lc1!r} 0" mass="{m1!r}" diaginertia="{I1!r} {I1!r} {I1!r}"/>
      <body name="link2" pos="0 {l1!r} 0">
        <joint name="j2" type="hinge" axis="0 0 1" damping="0" armature="0"/>
        <inertial pos="0 {lc2!r} 0" mass="{m2!r}" diaginertia="{I2!r} {I2!r} {I2!r}"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position joint="j1" kp="{kp!r}" kv="{kv!r}"/>
    <position joint="j2" kp="{kp!r}" kv="{kv!r}"/>
  </actuator>
</mujoco>"""


def check_dynamics(samples: int = 50, seed: int = 0) -> dict:
    """Max relative difference of M(q) and C(q, dq) dq + G(q) between MuJoCo and dftc."""
    params = config_a_params()
    model = mujoco.MjModel.from_xml_string(mjcf(params))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    Mm = np.zeros((2, 2))
    M, C, G = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
    err_M = err_b = 0.0
    for _ in range(samples):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        data.qpos[:], data.qvel[:] = q, dq
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, Mm)
        two_link_M(params, q, M)
        two_link_C(params, q, dq, C)
        two_link_G(params, q, G)
        bias = C @ dq + G
        err_M = max(err_M, np.max(np.abs(Mm - M)) / np.max(np.abs(M)))
        err_b = max(err_b, np.max(np.abs(data.qfrc_bias - bias)) / max(np.max(np.abs(bias)), 1e-12))
    return {"mass_matrix_rel": float(err_M), "bias_rel": float(err_b)}


def us_per_step(duration: float = 20.0, dt: float = 1e-4, repeat: int = 3) -> float:
    """Best-of-``repeat`` µs per MuJoCo Euler step over ``duration`` s, the loop in C (nstep)."""
    model = mujoco.MjModel.from_xml_string(mjcf(dt=dt))
    n = int(round(duration / dt))
    best = np.inf
    for _ in range(repeat):
        data = mujoco.MjData(model)
        data.qpos[:] = [0.1, -0.1]
        data.ctrl[:] = [0.3, -0.2]
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=n)
        best = min(best, time.perf_counter() - t0)
        if not np.all(np.isfinite(data.qpos)):
            raise RuntimeError("MuJoCo run diverged")
    return best / n * 1e6


@contextmanager
def rollouts(n_runs: int = 16, duration: float = 2.0, dt: float = 1e-4, threads: int = 2):
    """A function that runs MuJoCo's own multi-threaded batch stepper (``mujoco.rollout``, one
    MjData per thread) once on the same arm and returns its scenario-steps per second: ``n_runs``
    rollouts of ``duration`` s from different initial states, Euler at ``dt``, the states of every
    step kept."""
    from mujoco import rollout
    model = mujoco.MjModel.from_xml_string(mjcf(dt=dt))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start = np.zeros((n_runs, mujoco.mj_stateSize(model, spec)))
    for b in range(n_runs):
        d = mujoco.MjData(model)
        d.qpos[:] = [0.1 + 0.01 * b, -0.1]
        mujoco.mj_getState(model, d, start[b], spec)
    nstep = int(round(duration / dt))
    control = np.tile([0.3, -0.2], (n_runs, 1, 1))
    with rollout.Rollout(nthread=threads) as pool:
        def once() -> float:
            t0 = time.perf_counter()
            state, _ = pool.rollout(model, datas, start, control, nstep=nstep)
            wall = time.perf_counter() - t0
            if not np.all(np.isfinite(state)):
                raise RuntimeError("MuJoCo rollout diverged")
            return n_runs * nstep / wall
        yield once


def rollout_steps_per_s(n_runs: int = 16, duration: float = 2.0, dt: float = 1e-4, threads: int = 2,
                        repeat: int = 3) -> float:
    """Best of ``repeat`` batches of ``rollouts``: scenario-steps per second of ``mujoco.rollout``."""
    with rollouts(n_runs, duration, dt, threads) as once:
        return max(once() for _ in range(repeat))


if __name__ == "__main__":
    print(check_dynamics())
    print(f"{us_per_step():.3f} µs per step")
    print(f"{rollout_steps_per_s():.3g} scenario-steps/s through mujoco.rollout on 2 threads")
