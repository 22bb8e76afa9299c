"""The toy evolution the runner tests share.

Every toy here has the same ``[physics]``, ``[coupling]``, ``[fitness]`` and
``evolution.batch_bipeds`` (the test-only "chain" body, 0.3 s episodes, capacity 48), so
the test modules compile one episode kernel between them (and the offline cache keeps
it); they differ in seed, strategies and size only.
"""

KERNEL_TABLES = """
[physics]
biped = "chain"
[coupling]
mapping = "velocity"
[fitness]
episode = 0.3
warmup_steps = 10
height_lo = 0.8
height_hi = 1.1
"""


def toy(
    seed: int,
    *,
    strategies: str = "",
    runs: int = 2,
    generations: int = 4,
    extra_ctrnn: str = "",
) -> str:
    """A toy ``table2_strategies`` file (``strategies``: a TOML array, or the default)."""
    strategies_line = f"strategies = {strategies}\n" if strategies else ""
    return (
        f'[experiment]\nkind = "table2_strategies"\nname = "toy"\nseed = {seed}\n'
        f'[ctrnn]\nn_neurons = 2\nadaptation = "relax"\n{extra_ctrnn}'
        f"[evolution]\n{strategies_line}runs = {runs}\npopulation = 6\n"
        f"generations = {generations}\nbatch_bipeds = 48\nmutation_probability = 0.5\n"
        + KERNEL_TABLES
    )


def evolve(root, text: str):
    """(config, run directory path) of the toy ``text`` evolved in ``root/run`` by the
    evaluator the replays use (``runner.evolution.champions.make_evaluator``: one per process)."""
    from runner.config.schema import dump_config, load_config
    from runner.evolution import champions
    from runner.evolution.evolve import Evolution
    from runner.progress import Progress
    from runner.rundir import RunDir, new_manifest

    (root / "toy.toml").write_text(text)
    cfg = load_config(root / "toy.toml")
    rd = RunDir.create(root / "run")
    rd.write_text("config.toml", dump_config(cfg))
    e = cfg.experiment
    rd.write_json("manifest.json", new_manifest(e.seed, e.kind, "toy", ["test"]))
    Evolution(cfg, rd, Progress(quiet=True), evaluator=champions.make_evaluator(cfg)).run()
    return cfg, rd.path
