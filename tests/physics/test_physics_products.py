"""The written-out 3x3 products (physics.kinematics.func_mat3_mul, func_mat3_vec) keep the
bits of Taichi's ``@``, which they replace in the kernels (issue 22: the kernel builds
faster): a refactoring that keeps the arithmetic must keep every result."""

import numpy as np
import pytest
import taichi as ti

from physics.kinematics import F, func_mat3_mul, func_mat3_vec, mat3, vec3
from runner.taichi_env import fast_math

pytestmark = pytest.mark.skipif(
    fast_math(), reason="under fast math LLVM may round each form its own way (TI_FAST_MATH=1)"
)


@ti.kernel
def kernel_products(
    a: ti.types.ndarray(), b: ti.types.ndarray(), v: ti.types.ndarray(), out: ti.types.ndarray()
):
    for i in range(a.shape[0]):
        ma, mb = mat3(0.0), mat3(0.0)
        x = vec3(0.0)
        for r in ti.static(range(3)):
            x[r] = v[i, r]
            for c in ti.static(range(3)):
                ma[r, c] = a[i, r, c]
                mb[r, c] = b[i, r, c]
        ours, theirs = func_mat3_mul(ma, mb), ma @ mb
        ours_v, theirs_v = func_mat3_vec(ma, x), ma @ x
        for r in ti.static(range(3)):
            for c in ti.static(range(3)):
                out[i, 0, r * 3 + c] = ours[r, c]
                out[i, 1, r * 3 + c] = theirs[r, c]
            out[i, 0, 9 + r] = ours_v[r]
            out[i, 1, 9 + r] = theirs_v[r]


def test_written_out_products_keep_the_bits_of_taichis_matmul():
    rng = np.random.default_rng(7)
    n = 4096
    scale = 10.0 ** rng.integers(-150, 150, (n, 1, 1))  # far apart exponents: rounding shows
    a = rng.standard_normal((n, 3, 3)) * scale
    b = rng.standard_normal((n, 3, 3)) * 10.0 ** rng.integers(-8, 8, (n, 3, 3))
    v = rng.standard_normal((n, 3)) * 10.0 ** rng.integers(-8, 8, (n, 3))
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 1e308, -1e308])
    a[:64] = rng.choice(special, (64, 3, 3))  # signed zeros, subnormals, overflow to inf
    b[:64] = rng.choice(special, (64, 3, 3))
    v[:64] = rng.choice(special, (64, 3))
    out = np.zeros((n, 2, 12), dtype=np.float64)
    kernel_products(a, b, v, out)
    assert F == ti.f64
    assert np.array_equal(out[:, 0].view(np.uint64), out[:, 1].view(np.uint64))
    # and they multiply: within a few roundings of the sum of the terms' magnitudes
    ref = np.einsum("nij,njk->nik", a[64:], b[64:]).reshape(-1, 9)
    bound = np.einsum("nij,njk->nik", np.abs(a[64:]), np.abs(b[64:])).reshape(-1, 9)
    assert np.all(np.abs(out[64:, 0, :9] - ref) <= 1e-15 * bound)
