"""Counter-based Gaussian noise for the node states (Fig. 2; Santos & Campo 2012, Sect. 4).

Every random number that affects a CTRNN run is a pure function of
``(seed, net_id, step, i_n)``: no generator state, so a network's noise does not depend on
how many networks share its batch, on the thread count, or on the order of evaluation.
The Taichi twin is ``ctrnn.kernels.func_gaussian``; both use exactly the same uint32
arithmetic, so the uniforms agree bit for bit and the Gaussians agree up to the float32
rounding of the Box-Muller transform on the Taichi side.

Construction (all arithmetic modulo 2**32):

- ``mix32`` is the murmur3 finaliser (``fmix32``), a bijection on uint32 with full avalanche.
- ``hash_u32(seed, net_id, step, index)`` folds the keys in one at a time:
  ``h = seed; for key in (net_id, step, index): h = mix32((h ^ key) + GOLDEN)``.
  Adding the golden-ratio constant keeps the all-zero key away from mix32's fixed point 0.
- Neuron ``i_n`` draws two hashes, indices ``2 * i_n`` and ``2 * i_n + 1``; the top 24 bits
  of each become a uniform on a 2**-24 grid (exact in float32 and float64):
  ``u1 = 1 - (h1 >> 8) * 2**-24`` in (0, 1] and ``u2 = (h2 >> 8) * 2**-24`` in [0, 1).
- Box-Muller: ``z = sqrt(-2 ln u1) * cos(2 pi u2)``, a standard normal truncated at
  ``|z| <= sqrt(2 ln 2**24) = 5.77`` (a tail mass of about 1e-8, irrelevant here).

The node noise of Fig. 2 is ``sqrt(noise_variance) * z``.
"""

import numpy as np

GOLDEN = 0x9E3779B9
"""Golden-ratio increment (2**32 / phi), added after each key is folded in."""

_M1 = np.uint32(0x85EBCA6B)
_M2 = np.uint32(0xC2B2AE35)
_U24 = 2.0**-24  # spacing of the uniform grid: the top 24 bits of a hash


def _u32(x) -> np.ndarray:
    """Return ``x`` as a uint32 array, reduced modulo 2**32 (Python ints of any size)."""
    arr = np.asarray(x)
    if arr.dtype == np.uint32:
        return arr
    return (np.asarray(arr, dtype=np.int64) & 0xFFFFFFFF).astype(np.uint32)


def mix32(h) -> np.ndarray:
    """murmur3 ``fmix32`` on uint32 arrays (wraps modulo 2**32, like C unsigned arithmetic)."""
    h = np.array(_u32(h), dtype=np.uint32, copy=True, ndmin=1)
    # In-place array ops keep dtype uint32 and wrap silently (scalar ops would warn).
    h ^= h >> np.uint32(16)
    h *= _M1
    h ^= h >> np.uint32(13)
    h *= _M2
    h ^= h >> np.uint32(16)
    return h


def hash_u32(seed, net_id, step, index) -> np.ndarray:
    """Hash of the key ``(seed, net_id, step, index)``, broadcast over array arguments.

    Args:
        seed: run seed, int or uint32 array (reduced modulo 2**32).
        net_id: global network id(s), uint32.
        step: Euler step index (the step that produces state ``t = step + 1``).
        index: stream index within a step, ``2 * i_n`` or ``2 * i_n + 1``.

    Returns:
        uint32 array of the broadcast shape of the arguments.
    """
    seed, net_id, step, index = np.broadcast_arrays(
        _u32(seed), _u32(net_id), _u32(step), _u32(index)
    )
    golden = np.uint32(GOLDEN)
    h = np.array(seed, dtype=np.uint32, copy=True, ndmin=1)
    for key in (net_id, step, index):
        h = mix32((h ^ key) + golden)
    return h.reshape(seed.shape)


def uniforms(seed, net_id, step, i_n) -> tuple[np.ndarray, np.ndarray]:
    """The two uniforms of neuron ``i_n``: ``u1`` in (0, 1] and ``u2`` in [0, 1), float64."""
    i_n = _u32(i_n)
    h1 = hash_u32(seed, net_id, step, np.uint32(2) * i_n)
    h2 = hash_u32(seed, net_id, step, np.uint32(2) * i_n + np.uint32(1))
    u1 = 1.0 - (h1 >> np.uint32(8)).astype(np.float64) * _U24
    u2 = (h2 >> np.uint32(8)).astype(np.float64) * _U24
    return u1, u2


def standard_normal(seed, net_id, step, i_n) -> np.ndarray:
    """Standard normal draw for key ``(seed, net_id, step, i_n)`` (Box-Muller), float64."""
    u1, u2 = uniforms(seed, net_id, step, i_n)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def node_noise(seed: int, net_id: np.ndarray, step: int, n_neurons: int) -> np.ndarray:
    """Standard normal draws of every neuron of every network for one Euler step.

    Args:
        seed: run seed (``Settings.noise_seed``).
        net_id: [n_nets] uint32 global network ids.
        step: Euler step index.
        n_neurons: neurons per network.

    Returns:
        [n_nets, n_neurons] float64; multiply by ``sqrt(noise_variance)``.
    """
    net_id = _u32(net_id)[:, None]
    i_n = np.arange(n_neurons, dtype=np.uint32)[None, :]
    return standard_normal(seed, net_id, step, i_n)
