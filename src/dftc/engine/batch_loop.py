"""Many runs of one arm in one compiled call, in parallel over cores (numba prange).

Every run is the same ``run_loop`` (engine/generate.py compiles both for the registered components) as a single simulation, on its own slices of the stacked
inputs, so each result is bit-identical to running that scenario alone. A run that stops early
(a divergence, a non-finite command) stops only itself: nothing in the loop raises, so no
exception can cross the parallel loop, and the other runs complete.
"""
from __future__ import annotations

from numba import njit, prange, types
from numba.extending import overload

from dftc.engine.inputs import Arm, Grid, Model, Modules, Record
from dftc.engine.loop import run_loop


def chain_of(kin, inert, b):
    """Run b's chain tuple (Plant.compiled order) from the shared kinematics (R0, p0, axis, gravity)
    and its own inertial arrays (mass, com, inertia, armature); None for the closed form."""
    if kin is None:
        return None
    return (kin[0], kin[1], kin[2], inert[0][b], inert[1][b], inert[2][b], kin[3], inert[3][b])


@overload(chain_of)
def _chain_of(kin, inert, b):
    # chosen when compiling, by the type of kin: the closed form's None stays None, not Optional
    if isinstance(kin, types.NoneType):
        return lambda kin, inert, b: None
    return lambda kin, inert, b: (kin[0], kin[1], kin[2], inert[0][b], inert[1][b], inert[2][b], kin[3],
                                  inert[3][b])


@njit(cache=True, parallel=True)
def run_batch(arms, models, faults, fault_start, trajs, modules, grids, record, out):
    """Run B scenarios; run b reads row b of every stacked array (engine/inputs.py records) and the
    faults ``fault_start[b]:fault_start[b+1]`` of the combined fault table. The plant and the
    modules' model share their kinematics over the batch; their inertial arrays are stacked per
    run (payloads and model errors differ by run). ``out[b]`` receives
    (n_recorded, steps_done, status, bad_joint)."""
    joint, onset, onset_k, kind, acts, params, state, is_const, value, code, consts, co, ko = faults
    plant_cf, plant_kin, plant_inert, work, friction, local, pickup = arms
    model_cf, model_kin, model_inert, model_friction = models
    terms, counts, offsets = trajs
    jp, js, networks, hw, key = modules
    q0, dq0, dt, n_steps, ctrl_every, rec_every, div_limit = grids
    rec_t, rec = record
    for b in prange(jp.shape[0]):
        s = fault_start[b]
        e = fault_start[b + 1]
        fb = (joint[s:e], onset[s:e], onset_k[s:e], kind[s:e], acts[s:e], params[s:e], state[s:e], is_const[s:e],
              value[s:e], code, consts, co[s:e + 1], ko[s:e + 1])
        got, steps, status, bad = run_loop(
            Arm(plant_cf, chain_of(plant_kin, plant_inert, b), work[b], friction[b], local[b], pickup[b]),
            Model(model_cf, chain_of(model_kin, model_inert, b), model_friction[b]), fb,
            (terms[b], counts[b], offsets[b]), Modules(jp[b], js[b], networks, hw[b], key[b]),
            Grid(q0[b], dq0[b], dt, n_steps, ctrl_every, rec_every, div_limit[b]), Record(rec_t[b], rec[b]))
        out[b, 0] = got
        out[b, 1] = steps
        out[b, 2] = status
        out[b, 3] = bad
