"""Test-only bodies, registered as ``physics.biped`` choices by ``tests/conftest.py``
(and by any process a test starts: it imports this module first; Dask workers do so
because ``register_body`` records it).

``chain``: 2 passive-looking hinged links on a welded anchor, driven like a biped's joints
(``physics.model`` kind "chain"); its episode kernel compiles in a fraction of a biped's
time, so the runner tests evolve it. ``chain3``: the same with 3 links (another structure).
"""

from runner.config.schema_body import Body, register_body

CHAIN = Body(
    "chain", 2, "test-only: 2 hinged links on a welded anchor (compiles fast)",
    has_feet=False, options=(("chain_links", 2),), module=__name__,
)  # fmt: skip
CHAIN3 = Body(
    "chain", 3, "test-only: 3 hinged links on a welded anchor",
    has_feet=False, options=(("chain_links", 3),), module=__name__,
)  # fmt: skip

register_body("chain", CHAIN)
register_body("chain3", CHAIN3)

CPG = (
    "-c",
    "import sys, tests.bodies; from runner.cli import main; raise SystemExit(main(sys.argv[1:]))",
)
"""``[sys.executable, *CPG, *args]``: ``cpg args`` in a process that knows these bodies
(with the repository root on PYTHONPATH)."""
