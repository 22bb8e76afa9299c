"""Counter-based node noise: known hash values, statistics, NumPy/Taichi identity."""

import numpy as np
import pytest
import taichi as ti

from ctrnn import kernels, noise

# Gaussian statistics over N draws; each bound is 5 standard errors (a false alarm rate of
# about 6e-7 per check for an ideal generator, so the test is not flaky).
_N_SIGMA = 5.0


def _draws(n_nets=1000, n_steps=50, n_neurons=6, seed=11):
    net_id = np.arange(n_nets, dtype=np.uint32) + np.uint32(12345)
    return np.stack([noise.node_noise(seed, net_id, s, n_neurons) for s in range(n_steps)], 1)


def test_mix32_matches_murmur3_fmix32():
    # Reference values of murmur3's fmix32 (and a bijection: distinct inputs, distinct outputs).
    assert noise.mix32(0)[0] == 0
    assert noise.mix32(1)[0] == 0x514E28B7
    values = noise.mix32(np.arange(1 << 16, dtype=np.uint32))
    assert np.unique(values).size == 1 << 16


def test_hash_wraps_and_accepts_large_keys():
    # Python ints are reduced modulo 2**32, so -1 and 2**32 - 1 are the same key.
    assert noise.hash_u32(-1, 3, 4, 5) == noise.hash_u32(2**32 - 1, 3, 4, 5)
    assert noise.hash_u32(1, 2**32 - 1, 2**31, 0).dtype == np.uint32


def test_standard_normal_moments():
    z = _draws().ravel()
    n = z.size
    # mean: SE = 1/sqrt(N); variance: SE = sqrt(2/N); fourth moment (3): SE = sqrt(96/N).
    assert abs(z.mean()) < _N_SIGMA / np.sqrt(n)
    assert abs(z.var() - 1.0) < _N_SIGMA * np.sqrt(2.0 / n)
    assert abs(np.mean(z**4) - 3.0) < _N_SIGMA * np.sqrt(96.0 / n)


def test_draws_are_uncorrelated_across_neurons_steps_and_nets():
    z = _draws()
    bound = _N_SIGMA / np.sqrt(z[:, :, 0].size)  # SE of a correlation near 0 is 1/sqrt(N)
    pairs = [
        (z[:, :, 0], z[:, :, 1]),  # neighbour neurons
        (z[:, :-1, 2], z[:, 1:, 2]),  # consecutive steps
        (z[:-1, :, 3], z[1:, :, 3]),  # consecutive network ids
    ]
    for a, b in pairs:
        assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < bound


def test_seeds_give_different_streams():
    assert not np.array_equal(_draws(n_nets=10, seed=1), _draws(n_nets=10, seed=2))


@ti.kernel
def _kernel_hash(
    seed: ti.u32,
    net_id: ti.types.ndarray(dtype=ti.u32, ndim=1),
    step: ti.types.ndarray(dtype=ti.u32, ndim=1),
    index: ti.types.ndarray(dtype=ti.u32, ndim=1),
    out: ti.types.ndarray(dtype=ti.u32, ndim=1),
):
    for i in range(out.shape[0]):
        out[i] = kernels.func_hash_u32(seed, net_id[i], step[i], index[i])


def test_taichi_hash_is_bit_identical():
    rng = np.random.default_rng(0)
    keys = [rng.integers(0, 2**32, 5000, dtype=np.uint32) for _ in range(3)]
    keys[0][:3] = [0, 2**32 - 1, 2**31]  # edge cases of the wraparound
    out = np.zeros(5000, np.uint32)
    _kernel_hash(0xDEADBEEF, *keys, out)
    np.testing.assert_array_equal(out, noise.hash_u32(0xDEADBEEF, *keys))


_TOL_BOX_MULLER_F32 = 2e-5  # float32 log/sqrt/cos of the transform; seen: 1.8e-6 over 6e6 draws


@pytest.mark.parametrize("seed", [0, 2**32 - 1])
def test_taichi_gaussians_equal_numpy(seed):
    net_id = np.array([0, 7, 999, 2**32 - 1], np.uint32)
    out = np.zeros((4, 300, 6), np.float32)
    kernels.kernel_standard_normal(seed, net_id, 100, out)
    want = np.stack([noise.node_noise(seed, net_id, 100 + s, 6) for s in range(300)], 1)
    np.testing.assert_allclose(out, want, rtol=0, atol=_TOL_BOX_MULLER_F32)
