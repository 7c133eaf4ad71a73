"""RBF networks: the separable grid kernel equals the direct one; Gaussian properties."""
import numpy as np
import pytest

from dftc.engine.networks import Networks
from dftc.components.rbf import RBFLayout, rbf_eval, rbf_eval_grid2


@pytest.mark.parametrize("shape", [(5, 5), (3, 7), (1, 4), (6, 1)])
def test_grid_kernel_equals_direct_evaluation(shape):
    layout = RBFLayout.grid([(-1.5, 1.5, shape[0]), (-4.0, 4.0, shape[1])], 1.0)
    rng = np.random.default_rng(3)
    direct = np.zeros(layout.size)
    grid = np.zeros(layout.size)
    for x0, x1 in rng.uniform(-5, 5, size=(50, 2)):
        rbf_eval(layout.centres, layout.inv_two_b2, x0, x1, direct)
        axis0 = np.zeros(shape[0])
        rbf_eval_grid2(layout.axes[0], layout.axes[1], layout.inv_two_b2, x0, x1, grid, axis0, True)
        np.testing.assert_allclose(grid, direct, rtol=1e-14, atol=1e-300)
        one = RBFLayout.grid([(-1.5, 1.5, shape[0])], 1.0)      # the same axis as a 1-input network
        assert one.is_axis_of(layout, 0)
        single = np.zeros(one.size)
        rbf_eval(one.centres, one.inv_two_b2, x0, 0.0, single)
        assert np.array_equal(axis0, single)                    # bit-identical: the shared g network


def test_gaussian_is_one_at_its_centre_and_symmetric():
    layout = RBFLayout.grid([(-1.0, 1.0, 3), (-2.0, 2.0, 3)], 1.0)
    out = np.zeros(layout.size)
    rbf_eval_grid2(layout.axes[0], layout.axes[1], layout.inv_two_b2, 0.0, 0.0, out, out, False)
    assert out[4] == 1.0                         # the centre node (0, 0)
    np.testing.assert_allclose(out, out[::-1], rtol=1e-15)   # symmetric grid about the origin
    # one grid spacing away along q (width = spacing): exp(-1/2)
    np.testing.assert_allclose(out[1], np.exp(-0.5), rtol=1e-15)


def test_a_different_g_axis_is_not_shared():
    f = RBFLayout.grid([(-1.5, 1.5, 5), (-4.0, 4.0, 5)], 1.0)
    for g in (RBFLayout.grid([(-1.5, 1.5, 4)], 1.0), RBFLayout.grid([(-1.5, 1.5, 5)], 0.5),
              RBFLayout.grid([(-1.0, 1.5, 5)], 1.0)):
        assert not g.is_axis_of(f, 0)


def test_networks_refuse_a_scattered_f_layout():
    g = RBFLayout.grid([(-1.0, 1.0, 3)], 1.0)
    scattered = RBFLayout(np.zeros((4, 2)), np.ones(2))
    with pytest.raises(ValueError, match="networks.f"):
        Networks(f=scattered, g=g, p_obs=g, p_ctrl=g)
