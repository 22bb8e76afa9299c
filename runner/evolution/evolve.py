"""Evolution runs: strategies x seeds, batched evaluation, checkpoints, resume (Sect. 6, 7.1).

An experiment expands into runs (``expand_runs``): for every strategy of
``evolution.strategies`` and every replicate k < ``evolution.runs`` one GA run whose seed
is derived from (experiment seed, strategy, k) alone. Per generation, every run's
population is decoded (``runner.evolution.genome``), all of them are evaluated by
``runner.evolution.evaluator.Evaluator`` (``evolution.batch_bipeds`` per kernel launch), scored
(``score``), summarised, and told to their GA (``runner.evolution.ga``). Then the whole state is
written atomically to ``checkpoint.npz`` and ``generations.csv`` is rewritten.

A run's results depend only on its config and seed: each individual's episode is
independent of its batch (see ``runner.evolution.episode``), each run's GA draws from its own
generator, and the checkpoint holds everything carried between generations, so
``cpg resume`` after a kill continues with the same bits.

Fitness (Sect. 6): the forward COM displacement at the last pose inside the height band,
0 for backward walkers (``max(distance, 0)``), 0 with a failure count for physics errors;
``fitness.on_termination = "zero"`` scores 0 for every episode ended by the band.

Trials (issue 21): each genome runs ``fitness.trials`` episodes per generation, each under
a training draw of the perturbations keyed by (run seed, generation, trial) and shared by
every genome of that run's generation (``runner.evolution.trials``); its fitness is the
``fitness.aggregate`` of their scores. The trials are extra bipeds of the same launches.
The history's episode counts (``ended_*``, ``failed*``) count every trial.

A curriculum (``fitness.noise_generations``, ``noise_variances``) ramps the training node
noise over the generations: from a deterministic evaluation, where walkers are found, to
the noise they must survive. A generation with neither node noise nor body perturbations
runs each genome's identical trials once.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np

import ctrnn
from runner.config import seeds as config_seeds
from runner.config.schema import dump_config, same_config, steps
from runner.config.schema_execution import without_execution
from runner.evolution import ga, genome, trials
from runner.evolution.episode import END_ERROR, END_HIGH, END_LOW, END_TIME
from runner.evolution.evaluator import Evaluator

CHECKPOINT = "checkpoint.npz"
GENERATIONS_CSV = "generations.csv"
CHAMPIONS = "champions.npz"
HISTORY_COLUMNS = (
    "best",
    "mean",
    "std",
    "failed",
    "oscillating",
    "ended_time",
    "ended_low",
    "ended_high",
    "failed_nan",
    "failed_velocity",
    "failed_position",
    "failed_contacts",
)
# Physics error codes (physics.api.ERROR_NAMES) counted in the failed_* columns, in order.
FAILED_ERRNO = (1, 2, 3, 4)
OSCILLATION_WINDOW = 400  # network steps at the end of the episode checked for activity


class CheckpointMismatch(Exception):
    """The checkpoint was written under another config."""


@dataclass(frozen=True)
class RunSpec:
    """One GA run: ``index`` in the experiment's run list, its strategy, replicate, seed."""

    index: int
    strategy: str
    replicate: int
    seed: int

    @property
    def name(self) -> str:
        return f"{self.strategy}-{self.replicate:03d}"


def run_seed(experiment_seed: int, strategy: str, replicate: int) -> int:
    """The seed of run (strategy, replicate): a uint32 from a SeedSequence of the three
    (the strategy by its ``seed_code``)."""
    code = genome.get_strategy(strategy).seed_code
    seq = np.random.SeedSequence([int(experiment_seed), code, replicate])
    return int(seq.generate_state(1, np.uint32)[0])


def expand_runs(cfg) -> list[RunSpec]:
    """Strategy-major list of the experiment's runs."""
    out = []
    for strategy in cfg.evolution.strategies:
        for k in range(cfg.evolution.runs):
            seed = run_seed(cfg.experiment.seed, strategy, k)
            out.append(RunSpec(len(out), strategy, k, seed))
    return out


def score(result: dict, cfg) -> tuple[np.ndarray, np.ndarray]:
    """(fitness [B] float64 m, failed [B] bool) from ``Evaluator.evaluate``'s output under
    ``cfg.fitness`` (``kind``, ``on_termination``)."""
    f = cfg.fitness
    ended = result["ended"]
    failed = ended == END_ERROR
    if f.kind == "speed_tracking":
        fitness = speed_tracking(result, cfg)
    else:
        fitness = result["distance"].astype(np.float64)
    fitness = np.maximum(fitness, 0.0)
    fitness[failed] = 0.0
    if f.on_termination == "zero":
        fitness[(ended == END_LOW) | (ended == END_HIGH)] = 0.0
    return fitness, failed


def segments(cfg) -> np.ndarray:
    """[K + 1] s: the bounds of the coef schedule's segments in the episode (0, the knots
    after the first, the episode's end)."""
    times = list(cfg.ctrnn.schedule.times[1:])
    return np.array([0.0, *times, cfg.fitness.episode], dtype=np.float64)


def segment_walked(result: dict, cfg) -> np.ndarray:
    """[B, K] m: the distance walked within each segment of the coef schedule (0 in the
    segments after the episode ended)."""
    bounds = segments(cfg)
    k = len(bounds) - 1
    cum = np.array(result["segment_distance"][:, :k], dtype=np.float64)
    first_step = np.round(bounds[:-1] / cfg.physics.dt)
    reached = result["steps"][:, None] > first_step[None, :]
    for j in range(1, k):  # a segment never reached ends where the one before it did
        cum[:, j] = np.where(reached[:, j], cum[:, j], cum[:, j - 1])
    return np.diff(cum, axis=1, prepend=0.0)


def speed_tracking(result: dict, cfg) -> np.ndarray:
    """[B] m: sum over the coef schedule's segments of v T - |d - v T| (d walked in the
    segment, v its ``fitness.target_speed``, T its length)."""
    bounds = segments(cfg)
    commanded = np.asarray(cfg.fitness.target_speed, dtype=np.float64) * np.diff(bounds)
    walked = segment_walked(result, cfg)
    return (commanded[None, :] - np.abs(walked - commanded[None, :])).sum(axis=1)


def network_steps(cfg) -> int:
    """Network steps of an episode: the warm-up, then ``ctrnn.net_steps`` per physics step."""
    c, f = cfg.ctrnn, cfg.fitness
    return f.warmup_steps + steps(f.episode, cfg.physics.dt) * c.net_steps


def oscillating(cfg, strategy: str, weight, tau, bias0) -> np.ndarray:
    """[B] bool: the network alone is rhythmic. Some neuron's output changes by more than
    ``census.activity_threshold`` (summed |delta o|) over the last ``OSCILLATION_WINDOW``
    of the episode's network steps (``network_steps``), run without the body.

    This is the paper's "all the individuals of the genetic population presented rhythmic
    behavior" (Sect. 7.1; Table 2's oscillating column): a property of the network, so it
    is measured without what the episode adds from outside it: no node noise (under
    variance 1e-4 a network at rest moves its outputs by ~0.9 over the window, 17 times
    the threshold, so every network would pass), no sensor input, and coef at its first
    value (a coef schedule is an external control, Sect. 7.2; a number, as in every
    Table 2 file, is the episode's coef throughout).
    """
    spec = genome.get_strategy(strategy)
    settings = genome.settings_for(cfg, spec.ctrnn_variant)
    n_steps = network_steps(cfg)
    window = min(OSCILLATION_WINDOW, n_steps)
    record = ctrnn.Record(window=0, summary_window=window)
    params = ctrnn.Params(weight, tau, bias0)
    res = ctrnn.simulate(params, np.zeros(tau.shape), n_steps, settings, record=record)
    return (res.summary.abs_diff_sum > cfg.census.activity_threshold).any(axis=-1)


def seed_genomes(cfg, strategy: str, nets: list[dict]) -> np.ndarray | None:
    """The genomes [k, genome_length] of the seed champions ``nets``
    (``runner.config.seeds.seeds``) for ``strategy``'s runs: network, sensor and body
    genes; None without seeds (generation 0 is then uniform random)."""
    if not nets:
        return None
    c, morph, spec = cfg.ctrnn, cfg.morphology, genome.get_strategy(strategy)
    rows = []
    for net in nets:
        core = genome.encode(
            spec, net["weight"], net["tau"], net["bias0"], c.weight_range, c.bias_range,
            c.tau_range,
        )  # fmt: skip
        sensors = cfg.sensors.encode(net["sensor_weight"], net["coef_gain"], c.n_neurons)
        rows.append(np.concatenate([core, sensors, morph.encode(config_seeds.body_of(cfg, net))]))
    return np.array(rows)


class Evolution:
    """All runs of an experiment (or some of them), advanced generation by generation.

    Args:
        cfg: the validated config; rundir: ``runner.rundir.RunDir``; progress:
            ``runner.progress.Progress``; evaluator: an ``Evaluator`` to reuse (tests share
            one, since every new capacity compiles the kernel again); runs: some of
            ``expand_runs(cfg)`` (default all), e.g. the one run of a Dask task
            (``runner.evolution.runs``). Arrays are in the order of ``runs``; checkpoint
            keys keep each run's ``RunSpec.index``.
    """

    def __init__(
        self,
        cfg,
        rundir,
        progress,
        evaluator: Evaluator | None = None,
        runs: list[RunSpec] | None = None,
    ):
        self.cfg = cfg
        self.rundir = rundir
        self.progress = progress
        evo = cfg.evolution
        self.runs = expand_runs(cfg) if runs is None else list(runs)
        self.n_neurons = cfg.ctrnn.n_neurons
        self._evaluator = evaluator
        if evaluator is not None:
            evaluator.configure(cfg)  # episode, coupling and fitness settings of this config
        self.ga_params = {
            s: ga.GAParams.from_config(
                evo,
                genome.genome_length(
                    genome.get_strategy(s), self.n_neurons, cfg.sensors, cfg.morphology
                ),
            )
            for s in evo.strategies
        }
        self.config_text = dump_config(without_execution(cfg))  # where it ran is no record
        g, n_runs = evo.generations, len(self.runs)
        self.history = np.full((n_runs, g, len(HISTORY_COLUMNS)), np.nan)
        self.champions = [
            np.full((g, self.ga_params[r.strategy].n_genes), np.nan) for r in self.runs
        ]
        nets = config_seeds.seeds(cfg)
        seeded = {s: seed_genomes(cfg, s, nets) for s in evo.strategies}
        self.states = [ga.init(self.ga_params[r.strategy], r.seed, seeded[r.strategy])
                       for r in self.runs]  # fmt: skip
        self.generation = 0
        self.saved_generation = 0
        self.generation_s: list[dict] = []  # timings of this process's generations

    @property
    def evaluator(self) -> Evaluator:
        """The episode evaluator, built on first use (assembling saved runs needs none)."""
        if self._evaluator is None:
            self._evaluator = Evaluator(self.cfg, self.cfg.evolution.batch_bipeds)
        return self._evaluator

    # -- state on disk ------------------------------------------------------------------

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "config": np.array(self.config_text),
            "generation": np.array(self.generation, dtype=np.int64),
            "history": self.history,
        }
        for i, (r, state) in enumerate(zip(self.runs, self.states, strict=True)):
            arrays.update(state.to_arrays(f"r{r.index}_"))
            arrays[f"r{r.index}_champions"] = self.champions[i]
        return arrays

    def save(self) -> None:
        """Atomic checkpoint plus the per-generation CSV (both derived from the state)."""
        self.rundir.write_npz(CHECKPOINT, **self.checkpoint_arrays())
        self.saved_generation = self.generation
        self.rundir.write_csv(GENERATIONS_CSV, self.history_rows())

    def load(self) -> bool:
        """Restore from ``checkpoint.npz`` if there is one; True if restored."""
        path = self.rundir.path / CHECKPOINT
        if not path.exists():
            return False
        with np.load(path, allow_pickle=False) as data:
            saved = str(data["config"])
            if saved != self.config_text and not same_config(saved, self.cfg):
                raise CheckpointMismatch(
                    f"{path}: written under another config than {self.rundir.path}/config.toml"
                )
            self.generation = self.saved_generation = int(data["generation"])
            history = np.array(data["history"])
            # A checkpoint from before the failed_* columns: those counts are unknown (NaN).
            self.history[..., : history.shape[-1]] = history
            for i, r in enumerate(self.runs):
                self.states[i] = ga.GAState.from_arrays(data, f"r{r.index}_")
                self.champions[i] = np.array(data[f"r{r.index}_champions"])
        return True

    def history_rows(self) -> list[dict]:
        rows = []
        for i, r in enumerate(self.runs):
            for g in range(self.generation):
                row = {"strategy": r.strategy, "run": r.replicate, "seed": r.seed, "generation": g}
                for c, name in enumerate(HISTORY_COLUMNS):
                    value = self.history[i, g, c]
                    count = name.startswith(("failed", "ended"))
                    row[name] = ("" if np.isnan(value) else int(value)) if count else value
                rows.append(row)
        return rows

    # -- one generation -----------------------------------------------------------------

    def decode(self, r: RunSpec, genomes: np.ndarray):
        """(weight, tau, bias0, sensor_weight, coef_gain, body) of run ``r``'s genomes;
        body [G, n] holds the ``morphology.genes`` dimensions (n = 0 when fixed)."""
        c, morph = self.cfg.ctrnn, self.cfg.morphology
        spec = genome.get_strategy(r.strategy)
        core, sensor_genes, body_genes = genome.split(
            spec, genomes, self.n_neurons, morph.n_genes()
        )
        net = genome.decode(
            spec, core, self.n_neurons, c.weight_range, c.bias_range, c.tau_range, r.seed
        )
        sensors = self.cfg.sensors.decode(sensor_genes, self.n_neurons)
        return net + sensors + (morph.decode(body_genes),)

    def evaluate_trials(self, networks, draws, k: int):
        """(fitness [G], scores [G k], failed [G k], the evaluator's result) of G networks
        ``(weight, tau, bias0, adapt, sensor_weight, coef_gain, body)``, each run k times,
        network j's trial t under ``draws`` row j k + t; fitness is ``fitness.aggregate`` of
        its k."""
        *nets, body = (np.repeat(a, k, axis=0) for a in networks)
        result = self.evaluator.evaluate(*nets, draws=draws, bodies=self._bodies(body))
        scores, failed = score(result, self.cfg)
        return trials.aggregate(scores.reshape(-1, k), self.cfg.fitness), scores, failed, result

    def _bodies(self, body: np.ndarray) -> list[dict] | None:
        """Per biped the ``[physics]`` dimensions its body genes decode to (None: every
        biped the config's body)."""
        keys = self.cfg.morphology.genes
        if not keys:
            return None
        return [dict(zip(keys, map(float, row), strict=True)) for row in body]

    def validate(self, r: RunSpec, genes: np.ndarray) -> np.ndarray:
        """[G] the score of each of run ``r``'s genomes ``genes`` (rows of NaN: NaN) on the
        run's validation draws (``runner.evolution.trials.validation``)."""
        out = np.full(len(genes), np.nan)
        rows = np.flatnonzero(~np.isnan(genes).any(axis=1))
        if len(rows):
            draws = trials.validation(self.cfg, self.evaluator.model, r.seed)
            weight, tau, bias0, sensor_weight, coef_gain, body = self.decode(r, genes[rows])
            adapt = np.full(len(rows), int(genome.get_strategy(r.strategy).adapts))
            nets = (weight, tau, bias0, adapt, sensor_weight, coef_gain, body)
            out[rows] = self.evaluate_trials(nets, draws.tile(len(rows)), len(draws))[0]
        return out

    def step(self) -> dict:
        """Evaluate the current generation of every run, record it, tell the GAs."""
        cfg, evo = self.cfg, self.cfg.evolution
        pop = evo.population
        decoded = [self.decode(r, ga.ask(s)) for r, s in zip(self.runs, self.states, strict=True)]
        weight, tau, bias0, sensor_weight, coef_gain, body = (
            np.concatenate([d[k] for d in decoded]) for k in range(6)
        )
        adapt = np.repeat([int(genome.get_strategy(r.strategy).adapts) for r in self.runs], pop)
        g, k = self.generation, cfg.fitness.trials
        model = self.evaluator.model
        noise = cfg.fitness.noise_at(g, cfg.ctrnn.noise_variance)
        # Without node noise or body perturbations a genome's trials are one episode run
        # k times: it runs once and its score stands for all k (the same bits).
        k_run = 1 if noise == 0 and not cfg.perturbation.acts else k
        # Biped (run i, genome j, trial t) is row (i * pop + j) * k + t: each genome's trials
        # side by side, under its run's draws of this generation.
        draws = trials.Draws.concat(
            [trials.training(cfg, model, r.seed, g).rows(slice(k_run)).tile(pop) for r in self.runs]
        )
        t0 = time.monotonic()
        with self.evaluator.noise(noise):
            fitness, scores, failed, result = self.evaluate_trials(
                (weight, tau, bias0, adapt, sensor_weight, coef_gain, body), draws, k_run
            )
        eval_s = time.monotonic() - t0
        bipeds, physics_steps = len(scores), int(result["steps"].sum())  # as run
        if k_run < k:
            scores, failed = np.repeat(scores, k), np.repeat(failed, k)
            result = {name: np.repeat(v, k, axis=0) for name, v in result.items()}
        told = []
        for i, r in enumerate(self.runs):
            sl, slk = slice(i * pop, (i + 1) * pop), slice(i * pop * k, (i + 1) * pop * k)
            f, ended = fitness[sl], result["ended"][slk]
            osc = oscillating(cfg, r.strategy, *(d[sl] for d in (weight, tau, bias0)))
            order = ga.rank(f)
            self.history[i, g] = (
                f[order[0]],
                f.mean(),
                f.std(),
                failed[slk].sum(),
                osc.mean(),
                (ended == END_TIME).sum(),
                (ended == END_LOW).sum(),
                (ended == END_HIGH).sum(),
                *((result["errno"][slk] == code).sum() for code in FAILED_ERRNO),
            )
            state = self.states[i]
            self.champions[i][g] = state.genomes[order[0]]
            told.append(ga.tell(state, f, self.ga_params[r.strategy]))
        self.states = told
        self.generation += 1
        return {
            "eval_s": eval_s,
            "bipeds": bipeds,
            "physics_steps": physics_steps,
            "best": float(np.nanmax(self.history[:, g, 0])),
        }

    # -- the loop -----------------------------------------------------------------------

    def run(self) -> None:
        """Run (or continue) every generation, checkpointing after each."""
        evo = self.cfg.evolution
        resumed = self.load()
        if self.generation >= evo.generations:  # done earlier (or on Dask workers)
            self.write_champions()
            return
        if resumed:
            self.progress.log(f"resuming at generation {self.generation} of {evo.generations}")
        n_runs = len(self.runs)
        total = n_runs * evo.generations
        best_so_far = np.nanmax(self.history[:, :, 0]) if self.generation else 0.0
        with self.progress.task("evolution (run x generation)", total) as task:
            task.advance(n_runs * self.generation)
            try:
                while self.generation < evo.generations:
                    t0 = time.monotonic()
                    info = self.step()
                    self.save()
                    dt = time.monotonic() - t0
                    self.generation_s.append(
                        {
                            "generation": self.generation - 1,
                            "wall_s": dt,
                            "eval_s": info["eval_s"],
                            "bipeds": info["bipeds"],
                            "physics_steps": info["physics_steps"],
                        }
                    )
                    best_so_far = max(best_so_far, info["best"])
                    task.advance(
                        n_runs,
                        gen=self.generation,
                        best=best_so_far,
                        bipeds_per_s=info["bipeds"] / max(info["eval_s"], 1e-9),
                    )
            except KeyboardInterrupt:
                self.progress.error(self.interrupted_message())
                raise
        self.write_champions()

    def interrupted_message(self) -> str:
        """The line a Ctrl-C prints: what is on disk. That is the checkpoint of the last
        completed generation (written atomically after each one; a generation cut short is
        redone on resume), or, cut before the first one was written, no checkpoint: resume
        then starts again from generation 0."""
        path, total = self.rundir.path, self.cfg.evolution.generations
        if not (path / CHECKPOINT).is_file():
            return (
                f"interrupted before the first checkpoint: no {CHECKPOINT} in {path} yet "
                f"(0 of {total} generations saved). Resume with: cpg resume {path} "
                "(it starts again from generation 0)"
            )
        return (
            f"interrupted; checkpoint at generation {self.saved_generation} of {total} "
            f"saved in {path / CHECKPOINT}. Resume with: cpg resume {path}"
        )

    def write_champions(self) -> None:
        """``champions.npz``: per run the final champion and every generation's best, as
        genomes and decoded parameters (weight, tau, bias0). The final champion is the
        generation best of the highest fitness, or (``robustness.champion = "validated"``)
        of the highest validation score (``validate``; saved as ``final_validation``);
        ``final_generation`` says which generation's it is."""
        arrays = {}
        validated = self.cfg.robustness.champion == "validated"
        phase = self.progress.phase("validation") if validated else contextlib.nullcontext()
        with phase:
            chosen = {}
            for i, r in enumerate(self.runs):
                if validated:
                    score_g = self.validate(r, self.champions[i])
                    arrays[f"{r.strategy}_{r.replicate:03d}_final_validation"] = score_g
                else:
                    score_g = self.history[i, :, 0]
                chosen[i] = int(np.nanargmax(score_g))
        for i, r in enumerate(self.runs):
            gens = self.champions[i]
            f = self.history[i, :, 0]
            final = gens[chosen[i]][None]
            key = f"{r.strategy}_{r.replicate:03d}"
            arrays[f"{key}_final_generation"] = np.array(chosen[i])
            for what, genes in (("final", final), ("generation", gens)):
                weight, tau, bias, sensor_weight, coef_gain, body = self.decode(r, genes)
                arrays[f"{key}_{what}_genome"] = genes
                arrays[f"{key}_{what}_weight"] = weight
                arrays[f"{key}_{what}_tau"] = tau
                arrays[f"{key}_{what}_bias0"] = bias
                if self.cfg.sensors.acts:
                    arrays[f"{key}_{what}_sensor_weight"] = sensor_weight
                    arrays[f"{key}_{what}_coef_gain"] = coef_gain
                if body.shape[1]:
                    arrays[f"{key}_{what}_body"] = body
            arrays[f"{key}_generation_fitness"] = f
            arrays[f"{key}_seed"] = np.array(r.seed)
            if self.cfg.morphology.genes:  # the [physics] keys of the body columns
                arrays[f"{key}_body_keys"] = np.array(self.cfg.morphology.genes)
        self.rundir.write_npz(CHAMPIONS, **arrays)
