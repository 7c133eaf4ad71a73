"""MuJoCo, an independent physics engine, against the closed-form configuration A arm."""
import importlib.util
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "mujoco_arm.py"
spec = importlib.util.spec_from_file_location("mujoco_arm", _PATH)
mujoco_arm = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mujoco_arm)


def test_mujoco_model_has_the_closed_form_dynamics():
    err = mujoco_arm.check_dynamics(samples=100, seed=1)
    assert err["mass_matrix_rel"] <= 1e-12
    assert err["bias_rel"] <= 1e-12


def test_mujoco_free_swing_matches_the_closed_form_plant():
    """No torque, no friction: MuJoCo's RK4 and dftc's closed form swing the same way for 0.5 s."""
    import mujoco

    from dftc.robot.closed_form import config_a_params, two_link_forward_dynamics
    from helpers import rk4

    model = mujoco.MjModel.from_xml_string(mujoco_arm.mjcf(kp=0.0, kv=0.0).replace(
        'integrator="Euler"', 'integrator="RK4"'))
    data = mujoco.MjData(model)
    q0 = np.array([0.4, -0.3])
    data.qpos[:] = q0
    steps = 5000
    mujoco.mj_step(model, data, nstep=steps)
    p = config_a_params()

    def f(x):
        out = np.zeros(2)
        two_link_forward_dynamics(p, x[:2], x[2:], np.zeros(2), out)
        return np.concatenate([x[2:], out])

    x = rk4(f, np.concatenate([q0, np.zeros(2)]), 1e-4, steps)
    assert np.max(np.abs(data.qpos - x[:2])) <= 1e-9
    assert np.max(np.abs(data.qvel - x[2:])) <= 1e-8
    assert np.max(np.abs(x[:2] - q0)) > 0.1          # it really swung
