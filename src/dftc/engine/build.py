"""Assemble a scenario into what the compiled loop takes: the plant, its model, faults, one parameter row
per joint module; and wrap what the loop recorded as a Trace."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dftc.engine import arm_model
from dftc.engine import layout as L
from dftc.engine import trajectory as traj_mod
from dftc.engine.loop import BAD_COMMAND, BAD_ESTIMATE, DIVERGED, N_RECORDED, OK, R_DQ, R_FA, R_FAHAT, R_Q, R_U
from dftc.components.faults import FaultTable
from dftc.components import registry
from dftc.components.local_model import MODEL
from dftc.engine.generate import loops
from dftc.engine.networks import Networks
from dftc.components.rbf import RBFLayout
from dftc.robot.arms import plant_of
from dftc.robot.plant import Plant
from dftc.io.scenario import Scenario, ScenarioError
from dftc.io.schema import recording
from dftc.io.trace import SIGNALS, Trace


@dataclass
class Built:
    """Everything the compiled loop needs, assembled from one scenario."""

    scenario: Scenario
    plant: Plant         # the truth: the arm, its payload and its full friction
    model: Plant         # the modules' nominal model of it (engine/arm_model.py)
    hw: np.ndarray       # (n, N_HW) the modules' sensors and actuators (engine/hardware.py)
    key: np.ndarray      # (seed, run) of the noise streams
    pickup: np.ndarray   # the payload pick-up (arm_model.true_plant)
    faults: FaultTable
    trajectory: tuple
    networks: Networks
    local: list[dict]    # the plant's local split of Eq (2), one entry per joint
    params: np.ndarray   # (n, N_PARAMS): one row per joint module, from the nominal model
    q0: np.ndarray
    dq0: np.ndarray
    n_steps: int
    ctrl_every: int


def networks_of(sc: Scenario) -> Networks:
    nw = sc.networks
    return Networks(
        f=RBFLayout.grid([tuple(nw["f"]["q"]), tuple(nw["f"]["dq"])], nw["f"]["width"]),
        g=RBFLayout.grid([tuple(nw["g"]["q"])], nw["g"]["width"]),
        p_obs=RBFLayout.grid([tuple(nw["p_observer"]["x"])], nw["p_observer"]["width"]),
        p_ctrl=RBFLayout.grid([tuple(nw["p_controller"]["x"])], nw["p_controller"]["width"]),
    )


def component_values(sc: Scenario, c) -> dict:
    """The validated parameter values of component ``c`` in scenario ``sc`` (its declared table).

    A component registered after the scenario was read is not one it selects (it could not name
    it): its block takes the declared defaults, 0 where a parameter has none."""
    top, _, rest = c.table.partition(".")
    table = getattr(sc, top)
    given = table.get(rest) if rest else table
    if given is None:
        return {p.name: (0.0 if p.required else p.default) for p in c.params}
    return given


def module_header(sc: Scenario, lay) -> list[float]:
    """A module's header (layout.py): the codes of its observer and controller, the state columns
    of its recorded signals, and what it needs beyond its own joint."""
    obs = registry.get("observer", sc.observer["level"])
    ctrl = registry.get("controller", sc.controller["kind"])
    running = [registry.get("observer", b) for b in obs.beside] + [obs, ctrl]
    rec = []
    for name in L.RECORDED:
        col = L.ZERO
        for c in running:
            if name in c.records:
                col = lay.state_column(c.kind, c.name, c.records[name])
        rec.append(float(col))
    return [float(registry.code("observer", obs.name)), float(registry.code("controller", ctrl.name)), *rec,
            float(obs.needs_torque_sensor), L.given_fault(obs.centre), float(ctrl.centre == "torque")]


def joint_params(sc: Scenario, plant: Plant, split: list[dict]) -> np.ndarray:
    """One parameter row per joint (engine/layout.py): the module's header, its nominal local model
    and every registered observer's and controller's block, from the scenario's (shared) values.

    ``plant`` is the modules' nominal model (arm_model.model_plant) and ``split`` its local split of
    Eq (2): without [uncertainty] it is the plant itself, and every estimate error is coupling.
    """
    lay = loops().layout
    armature = plant.chain.arrays().armature
    for i, local in enumerate(split):
        if not (np.isfinite(local["M"]) and local["M"] > 0.0):
            raise ScenarioError(f"robot: joint {i + 1} has no inertia about its axis (M_{i + 1} = {local['M']:g} "
                                "kg m^2): give the links after it mass off the axis or inertia, or the joint a "
                                "rotor_inertia")
    ct = sc.controller
    header = module_header(sc, lay)
    values = {c: component_values(sc, c) for c in lay.components}
    rows = np.zeros((plant.n, lay.n_params))
    for i, local in enumerate(split):
        fv, fc, fp_amp, fp_freq, fvc = plant.friction[i, :5]
        model = {"M": local["M"], "grav_sin": local["grav_sin"], "grav_cos": local["grav_cos"],
                 "grav_const": local["grav_const"], "fv": fv, "fc": fc, "fp_amp": fp_amp, "fp_freq": fp_freq,
                 "fvc": fvc, "g_nom": 1.0 / local["M"], "u_max": sc.joints[i]["torque_limit"], "j_rot": armature[i],
                 "use_nominal": 1.0 if ct["nominal_model"] else 0.0, "g_lo": ct["g_band"][0], "g_hi": ct["g_band"][1]}
        p = rows[i]
        p[:L.MODEL_START] = header
        p[L.MODEL_START:L.MODEL_END] = [model[k] for k in MODEL]
        for c in lay.components:
            a, b = lay.params[c.kind, c.name]
            p[a:b] = c.row_values(values[c], model)
    finite = np.isfinite(rows)
    finite[:, L.U_MAX] = True             # no torque limit is inf
    if not finite.all():
        i, col = (int(x) for x in np.argwhere(~finite)[0])
        raise ScenarioError(f"robot: the parameters of joint {i + 1}'s module are not finite (column {col} of its "
                            "row, dftc.engine.layout); its arm or gains are out of range")
    return rows


def build(sc: Scenario) -> Built:
    """Scenario -> arrays for the compiled loop (no simulation yet)."""
    plant = plant_of(sc.robot, sc.robot_spec, sc.joints)
    terms, counts, offsets = traj_mod.pack(sc.trajectory)
    sim = sc.simulation
    start = np.array([traj_mod.reference(terms, counts, offsets, i, 0.0)[:2] for i in range(plant.n)])
    q0 = np.array(sim["q0"], dtype=float) if sim["q0"] is not None else start[:, 0]
    dq0 = np.array(sim["dq0"], dtype=float) if sim["dq0"] is not None else start[:, 1]
    n_steps, ctrl_every = recording(sim)[:2]
    truth, pickup = arm_model.true_plant(sc, plant)
    model = arm_model.model_plant(sc, plant)
    split = truth.local_split()
    nominal = split if model is truth else model.local_split()
    key = np.array([sc.seed, sc.run], dtype=np.int64)
    return Built(sc, truth, model, arm_model.hardware_rows(sc, plant.n), key, pickup,
                 FaultTable.from_scenario(sc.faults, sc.programs), (terms, counts, offsets),
                 networks_of(sc), split, joint_params(sc, model, nominal), q0, dq0, n_steps, ctrl_every)


def initial_states(b: Built) -> np.ndarray:
    """Zero weights and integrals; each component's states start at their declared values
    (the DSMO at its joint's measured state, the torque-sensor integral unset)."""
    lay = loops().layout
    js = np.zeros((b.plant.n, lay.state_width(b.networks.sizes)))
    for i in range(b.plant.n):
        lay.initial_state(js[i], b.q0[i], b.dq0[i])
    return js


def record_every(sc: Scenario) -> int:
    """Controller samples per recorded sample: the scenario's ``record_every``, or by default the
    smallest one that records at most ``max_samples`` samples (memory stays bounded)."""
    return recording(sc.simulation)[2]


def record_buffers(b: Built, runs: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """(rec_t (*runs, N), rec (*runs, 19, N, n)) for the loop: schema.record_bytes per run, N the
    recorded samples of schema.recording."""
    n_rec = recording(b.scenario.simulation)[3]
    return np.zeros((*runs, n_rec)), np.zeros((*runs, N_RECORDED, n_rec, b.plant.n))


def make_trace(b: Built, every: int, rec_t, rec, got: int, steps: int, status: int, bad: int,
               wall: float, tally=None) -> Trace:
    """Wrap what the loop recorded (views, no copy) and tallied (engine/inputs.py Tally) as a Trace;
    a run that stopped early gets ``completed = False`` and the message of ``stop_message``."""
    sc = b.scenario
    sim = sc.simulation
    message = "" if status == OK else stop_message(b, rec_t, rec, got, steps, status, bad)
    signals = {name: rec[k, :got] for k, name in enumerate(SIGNALS)}
    return Trace(scenario=sc.name, dt=sim["dt"], control_period=sim["control_period"],
                 record_period=sim["control_period"] * every, duration=sim["duration"],
                 fault_joints=[f["joint"] for f in sc.faults], fault_onsets=[f["onset"] for f in sc.faults],
                 t=rec_t[:got], signals=signals, completed=status == OK, message=message,
                 wall_time_s=wall, steps=int(steps), tally=None if tally is None else tally._asdict(), ran=sc)


def stop_message(b: Built, rec_t, rec, got: int, steps: int, status: int, j: int) -> str:
    """When, on which joint, why and in what state a run stopped: the state is the one run_loop
    left in the record slot after the kept samples, or the last kept sample if the record was full."""
    lim = b.scenario.simulation["divergence_limit"]
    bounds = f"|q| > {lim:g} rad or |dq| > {100 * lim:g} rad/s, or not finite"
    why = {BAD_COMMAND: "its torque command is not finite", BAD_ESTIMATE: "its fault estimate is not finite"}
    kept = got < rec_t.shape[0]
    at = got if kept else got - 1
    if at < 0:
        why_, state = why.get(status, bounds), "no sample recorded"
    else:
        q, dq, u, fa, fh = (float(rec[r, at, j]) for r in (R_Q, R_DQ, R_U, R_FA, R_FAHAT))
        pos = f"q = {q:.4g} rad, dq = {dq:.4g} rad/s"
        if not kept:
            why_, state = why.get(status, bounds), f"{pos}, u = {u:.4g} N m at the last sample"
        elif status == BAD_COMMAND:
            why_, state = why[status], f"the command u = {u:.4g} N m at {pos}"
        elif status == BAD_ESTIMATE:
            why_, state = why[status], f"the fault estimate f_a_hat = {fh:.4g} N m at {pos}"
        else:
            why_ = ("its state is not finite" if not (np.isfinite(q) and np.isfinite(dq)) else
                    f"|q| > {lim:g} rad" if abs(q) > lim else f"|dq| > {100 * lim:g} rad/s") + " after a plant step"
            state = f"{pos} under the command u = {u:.4g} N m and f_a = {fa:.4g} N m"
            with np.errstate(invalid="ignore"):
                out = ~((np.abs(rec[R_Q, at]) <= lim) & (np.abs(rec[R_DQ, at]) <= 100 * lim))
            others = [str(i + 1) for i in np.flatnonzero(out) if i != j]
            if others:
                more = f" and {len(others) - 8} more" if len(others) > 8 else ""
                state += f" (also out of bounds: joint{'s' if len(others) > 1 else ''} {', '.join(others[:8])}{more})"
    last = f", the last at t = {rec_t[got - 1]:.10g} s" if got else ""
    return (f"diverged at t = {steps * b.scenario.simulation['dt']:.10g} s on joint {j + 1} ({why_}); {state}; "
            f"the trace keeps the {got} samples before it{last}"
            f"{_user_hint(b.scenario) if status != DIVERGED or 'not finite' in why_ else ''}")


def _user_hint(sc: Scenario) -> str:
    """For a run stopped by a value that is not a number, where it used user components: a step of
    theirs that raises gives NaN (engine/slots.py)."""
    sc_kinds = [("controller", sc.controller["kind"]), ("observer", sc.observer["level"])]
    sc_kinds += [("fault", f.get("kind", "expression")) for f in sc.faults]
    users = sorted({name for kind, name in sc_kinds if not registry.get(kind, name).builtin})
    if not users:
        return ""
    return (f" (user component{'s' if len(users) > 1 else ''} {', '.join(users)}: a step that raises, or returns NaN, "
            "stops the run so; dftc --debug runs it uncompiled and shows the line)")


def engine_kind(b: Built) -> str:
    """What one compiled version of the loop serves (numba compiles one per kind of plant)."""
    return "the closed-form configuration A" if b.plant.compiled()[1] is None else "serial-chain arms"
