"""Body dimensions as genes (issue 25, ``[morphology]``): the table's checks, the genes'
decoding, each biped of a batch in its own body, and an evolved champion replayed in the
body it evolved, from its run directory and from its champion file, at its recorded
fitness bit for bit.

The episodes run on the simple biped's production kernel (the capacity of the committed
champions' configs, so the session compiles it once for this module and
``test_champions``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from runner.config.loader import ConfigError
from runner.config.schema import load_config
from runner.config.schema_morphology import MORPHOLOGY_KEYS, Morphology
from runner.evolution import champions, genome, trials
from runner.evolution.evolve import Evolution
from runner.progress import Progress
from runner.rundir import RunDir

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "experiments" / "walker_quick.toml"
SMALL = [
    "fitness.episode=1.0",
    "evolution.runs=1",
    "evolution.population=6",
    "evolution.generations=2",
    "fitness.trials=2",
    "robustness.trials=0",
]


def _cfg(*sets: str):
    return load_config(QUICK, [*SMALL, *sets])


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (
            "morphology.foot_segment_length=[0.01,0.2]",
            "morphology.foot_segment_length: reaches a 1.2 m sole (6 arcs): at most 0.16 per arc",
        ),
        (
            "morphology.leg_radius=[0.05,0.35]",
            "morphology.leg_radius: reaches 0.35 m: a radius must stay below the shortest leg "
            "segment (0.3 m)",
        ),
        ("morphology.thigh_length=[0.4,1.5]", "morphology.thigh_length: must stay within 1 m"),
        ("morphology.leg_spacing=[0.3,0.2]", "morphology.leg_spacing: must be increasing"),
        ("morphology.shank_length=[-0.1,0.5]", "morphology.shank_length[0]: must be > 0"),
        (
            'morphology.evolve=["thigh_length","thigh_length"]',
            "morphology.evolve: must not repeat",
        ),
    ],
)
def test_unphysical_ranges_are_refused_with_the_key(sets, message):
    with pytest.raises(ConfigError) as e:
        _cfg('morphology.mode="evolved"', sets)
    assert message in str(e.value), str(e.value)


def test_genes_decode_onto_their_ranges_and_a_fixed_body_has_none():
    m = dataclasses.replace(Morphology(), mode="evolved")
    genes = np.array([[-1.0] * 6, [1.0] * 6, [0.0] * 6])
    body = m.decode(genes)
    lo = [getattr(m, k)[0] for k in MORPHOLOGY_KEYS]
    hi = [getattr(m, k)[1] for k in MORPHOLOGY_KEYS]
    np.testing.assert_allclose(body[0], lo, rtol=1e-15)
    np.testing.assert_allclose(body[1], hi, rtol=1e-15)
    np.testing.assert_allclose(body[2], (np.array(lo) + hi) / 2, rtol=1e-15)
    fixed, evolved = _cfg(), _cfg('morphology.mode="evolved"')
    spec = genome.get_strategy("adaptive")
    n = fixed.ctrnn.n_neurons
    plain = genome.genome_length(spec, n, fixed.sensors, fixed.morphology)
    assert plain == spec.n_genes(n)
    assert genome.genome_length(spec, n, evolved.sensors, evolved.morphology) == plain + 6


DIMS_A = {"foot_segment_length": 0.1, "thigh_length": 0.45, "leg_spacing": 0.25}
DIMS_B = {"foot_segment_length": 0.06, "thigh_length": 0.55, "leg_radius": 0.04}


def _networks(n_nets: int, n: int):
    rng = np.random.default_rng(5)
    weight = np.repeat(rng.uniform(-8, 8, (1, n, n)), n_nets, axis=0)
    tau = np.repeat(rng.uniform(0.5, 5, (1, n)), n_nets, axis=0)
    bias = np.repeat(rng.uniform(-8, 8, (1, n)), n_nets, axis=0)
    return weight, tau, bias, np.ones(n_nets, dtype=int)


def test_each_biped_of_a_batch_walks_in_its_own_body():
    """Bipeds given bodies A, B, A in one batch end bit for bit as the same network in a
    batch configured for body A alone, and for body B alone."""
    cfg = _cfg()
    ev = champions.make_evaluator(cfg)
    nets = _networks(3, cfg.ctrnn.n_neurons)
    mixed = ev.evaluate(*nets, bodies=[DIMS_A, DIMS_B, DIMS_A])
    alone = {}
    for name, dims in (("A", DIMS_A), ("B", DIMS_B)):
        ev.configure(dataclasses.replace(cfg, physics=dataclasses.replace(cfg.physics, **dims)))
        alone[name] = ev.evaluate(*(a[:1] for a in nets))
    ev.configure(cfg)
    for key in ("distance", "steps", "ended"):
        got = mixed[key]
        np.testing.assert_array_equal(got, [alone[c][key][0] for c in "ABA"], err_msg=key)
    assert mixed["distance"][0] != mixed["distance"][1]  # another body, another episode


def _repeat(args, k: int):
    return [None if a is None else np.repeat(a, k, axis=0) for a in args]


def test_an_evolved_champion_replays_in_its_body_at_its_recorded_fitness(tmp_path):
    cfg = _cfg('morphology.mode="evolved"')
    ev = champions.make_evaluator(cfg)
    evo = Evolution(cfg, RunDir.create(tmp_path / "run"), Progress(quiet=True), evaluator=ev)
    evo.run()
    champ = champions.select(tmp_path / "run", "adaptive", 0)
    body = dict(champ.body)
    assert tuple(body) == MORPHOLOGY_KEYS
    for key, value in body.items():
        lo, hi = getattr(cfg.morphology, key)
        assert lo <= value <= hi
    c_cfg = champions.body_config(cfg, champ)
    assert c_cfg.morphology.mode == "fixed"
    assert {k: getattr(c_cfg.physics, k) for k in body} == body
    # The recorded fitness is the min of 2 noisy trials: replay them under their draws.
    g = (
        champ.generation
        if champ.generation is not None
        else int(np.nanargmax(evo.history[0, :, 0]))
    )
    k = cfg.fitness.trials
    args = champions.episode_args(c_cfg, champ, ev)  # the evaluator now in the champion's body
    draws = trials.training(c_cfg, ev.model, champ.seed, g)  # its poses, as in the evolution
    result = ev.evaluate(*_repeat(args, k), draws=draws)
    score = trials.aggregate(champions.score(result, c_cfg)[0].reshape(1, k), cfg.fitness)
    assert score[0] == champ.fitness
    path = tmp_path / "champion.toml"
    path.write_text(champions.champion_toml(cfg, champ))
    f_cfg, f_champ, _ = champions.load_champion_file(path)
    assert f_cfg.physics == c_cfg.physics and f_champ.body == ()
    args = champions.episode_args(f_cfg, f_champ, ev)
    again = ev.evaluate(*_repeat(args, k), draws=draws)
    np.testing.assert_array_equal(again["distance"], result["distance"])
    ev.configure(_cfg())


def test_the_bodies_table_compares_the_points():
    from runner.experiments import bodies

    def champ(walkers, fitness, body=None):
        return {"robustness": {"walkers": walkers}, "fitness": fitness, "body": body or {}}

    evolved = {k: 0.1 for k in MORPHOLOGY_KEYS}
    results = [
        {"label": "literal", "values": {"foot_segment_length": 0.005},
         "champions": [champ(0, 0.5), champ(1, 0.7), champ(0, 0.6)]},
        {"label": "coevolved", "values": {"foot_segment_length": 0.005},
         "champions": [champ(14, 9.0, evolved), champ(12, 8.0, evolved), champ(16, 10.0, evolved)]},
    ]  # fmt: skip
    assert bodies.has_bodies(results) and not bodies.has_bodies(results[:1])
    text = bodies.table(results)
    assert "| literal | 0, 1, 0 | 0.50, 0.70, 0.60 | 0.005 | fixed |" in text
    assert "| coevolved | 14, 12, 16 | 9.00, 8.00, 10.00 | 0.100 ± 0.000 |" in text
    assert "| literal | coevolved | held-out walking | 0 |" in text
    assert "| literal | coevolved | distance | 0 |" in text


def test_the_report_has_a_co_evolution_section_for_runs_with_evolved_bodies(tmp_path):
    """``cpg report`` adds "Beyond the paper: co-evolution" for a run whose champions
    carry evolved bodies, with its ground and its arms' table (steps climbed on stairs),
    and no such section without one."""
    import json

    from runner import report
    from runner.claims import load_run

    def champ(walkers, fitness, climbed, body=None):
        return {"robustness": {"walkers": walkers}, "fitness": fitness, "body": body or {},
                "gait": {"steps_climbed": climbed}}  # fmt: skip

    evolved = {k: 0.1 for k in MORPHOLOGY_KEYS}
    points = [
        {"label": "walkable", "values": {"foot_segment_length": 0.1},
         "champions": [champ(0, 1.2, 0), champ(2, 1.6, 1)]},
        {"label": "coevolved", "values": {"foot_segment_length": 0.005},
         "champions": [champ(9, 4.0, 5, evolved), champ(16, 6.0, 9, evolved)]},
    ]  # fmt: skip
    run = tmp_path / "coevo"
    run.mkdir()
    (run / "config.toml").write_text(
        '[experiment]\nkind = "paper_evolution"\n[physics]\nground = "stairs"\n'
    )
    (run / "results.json").write_text(json.dumps({"claim": "", "points": points, "rows": []}))
    text = report.build([load_run(run)])
    section = text.split("## Beyond the paper: co-evolution", 1)[1]
    assert f"### `{run}` (ground: stairs)" in section
    assert "| coevolved | 9, 16 | 4.00, 6.00 | 5, 9 | 0.100 ± 0.000 |" in section
    assert "| walkable | coevolved | steps climbed | 0 |" in section
    for p in points:
        for c in p["champions"]:
            c["body"] = {}
    (run / "results.json").write_text(json.dumps({"claim": "", "points": points, "rows": []}))
    assert "Beyond the paper" not in report.build([load_run(run)])
