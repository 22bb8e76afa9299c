"""Shared test fixtures: Taichi is initialised once per session on the CPU."""

import pytest
import taichi as ti


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """Initialise Taichi once for the whole session (CPU, offline cache on)."""
    ti.init(arch=ti.cpu, offline_cache=True, random_seed=0, log_level=ti.WARN)
    yield
