"""Many runs of one arm in one compiled call, in parallel over cores (numba prange).

Every run is the same ``run_loop`` as a single simulation, on its own slices of the stacked
inputs, so each result is bit-identical to running that scenario alone. A run that stops early
(a divergence, a non-finite command) stops only itself: nothing in the loop raises, so no
exception can cross the parallel loop, and the other runs complete.
"""
from __future__ import annotations

from numba import njit, prange

from .loop import run_loop


@njit(cache=True, parallel=True)
def run_batch(plant_cf, plant_chain, work, friction, local, faults, fault_start, terms, counts, offsets,
              jp, js, networks, q0, dq0, dt, n_steps, ctrl_every, rec_every, div_limit, rec_t, rec, out):
    """Run B scenarios; run b reads row b of every stacked array and the faults
    ``fault_start[b]:fault_start[b+1]`` of the combined fault table. ``out[b]`` receives
    (n_recorded, steps_done, status, bad_joint)."""
    joint, onset, onset_k, kind, params, stuck, is_const, value, code, consts, co, ko = faults
    for b in prange(jp.shape[0]):
        s = fault_start[b]
        e = fault_start[b + 1]
        fb = (joint[s:e], onset[s:e], onset_k[s:e], kind[s:e], params[s:e], stuck[s:e], is_const[s:e], value[s:e],
              code, consts, co[s:e + 1], ko[s:e + 1])
        got, steps, status, bad = run_loop(plant_cf, plant_chain, work[b], friction[b], local, fb,
                                           (terms[b], counts[b], offsets[b]), jp[b], js[b], networks,
                                           q0[b], dq0[b], dt, n_steps, ctrl_every, rec_every, div_limit[b],
                                           rec_t[b], rec[b])
        out[b, 0] = got
        out[b, 1] = steps
        out[b, 2] = status
        out[b, 3] = bad
