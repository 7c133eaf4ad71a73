"""Layout of the flat float64 workspace shared by the compiled chain kernels."""

from __future__ import annotations

from numba import njit

# Offsets (in float64 entries) into the flat workspace, per joint count n:
#   Rw  9n   world rotation of every link frame
#   pw  3n   world origin of every link frame
#   S   6n   joint motion subspaces [z; p x z] (base frame, base origin)
#   Ib 13n   body spatial inertias (m, h = m c, Ibar about the base origin)
#   Ic 13n   composite spatial inertias (same packing)
#   v   6n   spatial velocities
#   a   6n   spatial accelerations
#   f   6n   spatial forces
#   F   6n   Ic_j S_j
#   M   n^2  mass matrix / Cholesky factor (forward_dynamics_crba)
#   b   n    bias torques
#   x   n    scratch vector
#   dM  n^3  dM_ij/dq_k
#
# forward_dynamics (ABA, aba.py) reuses the blocks as: S, Ib (first 10 of 13 per link:
# m, h, the 6 upper entries of Ibar), v <- c_i (velocity-product accelerations),
# a <- p_i (bias forces), f <- U_i, b <- 1/D_i, x <- u_i.


def workspace_size(n: int) -> int:
    """Length of the float64 workspace needed by the kernels: n^3 + n^2 + 70 n."""
    n = int(n)
    return n * n * n + n * n + 70 * n


@njit(cache=True, fastmath=False)
def _offsets(n):
    o_rw = 0
    o_pw = o_rw + 9 * n
    o_s = o_pw + 3 * n
    o_ib = o_s + 6 * n
    o_ic = o_ib + 13 * n
    o_v = o_ic + 13 * n
    o_a = o_v + 6 * n
    o_f = o_a + 6 * n
    o_F = o_f + 6 * n
    o_m = o_F + 6 * n
    o_b = o_m + n * n
    o_x = o_b + n
    o_dm = o_x + n
    return o_rw, o_pw, o_s, o_ib, o_ic, o_v, o_a, o_f, o_F, o_m, o_b, o_x, o_dm
