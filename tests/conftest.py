"""Shared test fixtures: Taichi is initialised once per session on the CPU."""

import pytest
import taichi as ti

from runner.taichi_env import OFFLINE_CACHE_BYTES


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """Initialise Taichi once for the whole session (CPU, offline cache on)."""
    ti.init(
        arch=ti.cpu,
        offline_cache=True,
        offline_cache_max_size_of_files=OFFLINE_CACHE_BYTES,
        random_seed=0,
        log_level=ti.WARN,
    )
    yield
