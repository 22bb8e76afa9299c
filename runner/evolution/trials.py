"""Perturbation draws of an evaluation's trials, and a genome's fitness from its trials
(issue 21, robust walkers; ``runner.config.schema_perturbation``).

A *draw* fixes everything a trial perturbs: the node-noise key (``net_id``, Fig. 2's noise
of ``ctrnn.noise_variance`` keyed by the counter hash of ``ctrnn.noise``), the initial pose
and joint rates, the push (physics step and velocity change) and the factors on each
motor's torque bound and each segment's mass. ``Draws`` holds one row per biped and is
what ``runner.evolution.evaluator.Evaluator`` loads.

Keys (``numpy.random.SeedSequence`` words, each stream its own):

- training, ``(run seed, STREAM_TRAINING, generation, trial)``: every genome of a
  generation gets the same ``fitness.trials`` draws (common random numbers: the ranking
  compares genomes, not luck), and each generation new ones, so an elite cannot keep a
  lucky draw;
- validation, ``(run seed, STREAM_VALIDATION, trial)``: the draws that choose a run's
  champion among its generations' champions (``robustness.champion = "validated"``);
- held-out, ``(seed, STREAM_HELDOUT, replay)``: the robustness replays
  (``runner.measure.robustness``), never a training or validation draw.

Every draw takes the same numbers from its generator whichever perturbations act, so a
perturbation switched on or off leaves the others' draws as they were. With nothing
perturbed (no node noise, ``[perturbation]`` at its defaults) a trial is the paper's
deterministic episode, bit for bit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from runner.config.schema import steps
from runner.config.schema_perturbation import JITTER_CLIP

STREAM_TRAINING = 0x5452  # "TR"
STREAM_HELDOUT = 0x484F  # "HO"
STREAM_VALIDATION = 0x5641  # "VA"
NO_PUSH = -1  # push_step of a trial without a push


@dataclass(frozen=True, eq=False)
class Draws:
    """Per-biped trial draws (rows ``[B, ...]``).

    Attributes:
        net_id: [B] uint32, the node-noise key of each biped's network.
        base_pos: [B, 3] m, base_quat: [B, 4] (w, x, y, z), joint_q: [B, n_joints] rad,
            qvel: [B, n_dofs] the initial pose and generalised velocity.
        joint_offset: [B, n_joints] rad, the drawn offset of the initial joint angles (what
            ``joint_q`` adds to the standing pose before the limits' clip: a biped of
            another body stands in its own pose under the same draw).
        push_step: [B] int32, the physics step before which the push acts (NO_PUSH: none).
        push_dv: [B, 3] m/s, the push's change of every body's velocity (world).
        motor_scale: [B, n_joints], factor on each motor's torque bound.
        mass_scale: [B, n_bodies], factor on each body's mass and inertia.
    """

    net_id: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    joint_q: np.ndarray
    qvel: np.ndarray
    joint_offset: np.ndarray
    push_step: np.ndarray
    push_dv: np.ndarray
    motor_scale: np.ndarray
    mass_scale: np.ndarray

    def __len__(self) -> int:
        return len(self.net_id)

    def _map(self, f) -> Draws:
        return Draws(**{k.name: f(getattr(self, k.name)) for k in dataclasses.fields(self)})

    def rows(self, index) -> Draws:
        """The rows ``index`` (a slice or an index array)."""
        return self._map(lambda a: a[index])

    def tile(self, n: int) -> Draws:
        """The whole block repeated ``n`` times (row j of copy i is row i * len + j)."""
        return self._map(lambda a: np.concatenate([a] * n))

    @staticmethod
    def concat(parts: list[Draws]) -> Draws:
        names = [k.name for k in dataclasses.fields(Draws)]
        return Draws(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in names})


def unperturbed(model, slope_deg: float, net_id: np.ndarray) -> Draws:
    """Draws of the paper's episode for ``len(net_id)`` bipeds: the standing pose at rest,
    no push, the model's motors and masses; node noise (if any) keyed by ``net_id``."""
    n = len(net_id)
    base_pos, base_quat, joint_q = model.standing_pose(slope_deg)
    return Draws(
        net_id=np.asarray(net_id, dtype=np.uint32),
        base_pos=np.tile(base_pos, (n, 1)),
        base_quat=np.tile(base_quat, (n, 1)),
        joint_q=np.tile(joint_q, (n, 1)),
        qvel=np.zeros((n, model.n_dofs)),
        joint_offset=np.zeros((n, model.n_joints)),
        push_step=np.full(n, NO_PUSH, dtype=np.int32),
        push_dv=np.zeros((n, 3)),
        motor_scale=np.ones((n, model.n_joints)),
        mass_scale=np.ones((n, model.n_bodies)),
    )


def _factor(std: float, z: np.ndarray) -> np.ndarray:
    return np.clip(1.0 + std * z, 1.0 - JITTER_CLIP, 1.0 + JITTER_CLIP)


def draw(words, model, pert, slope_deg: float, dt: float, n_steps: int) -> Draws:
    """One trial's draw (one row) from the SeedSequence ``words`` under ``pert`` (a
    ``[perturbation]`` table) for an episode of ``n_steps`` physics steps of ``dt`` s."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(w) for w in words])))
    nj, nb = model.n_joints, model.n_bodies
    net_id = int(rng.integers(2**32, dtype=np.uint64))
    z_angle, z_rate = rng.standard_normal(nj), rng.standard_normal(nj)
    push_t, push_dir = rng.uniform(*pert.push_window), rng.uniform(0.0, 2.0 * np.pi)
    z_motor, z_mass = rng.standard_normal(nj), rng.standard_normal(nb)
    offset = pert.joint_angle_std * z_angle if pert.joint_angle_std > 0 else None
    base_pos, base_quat, joint_q = model.standing_pose(slope_deg, offset)
    qvel = np.zeros(model.n_dofs)
    qvel[model.n_base_dofs :] = pert.joint_rate_std * z_rate
    mass_scale = _factor(pert.mass_jitter, z_mass)
    push_step, push_dv = NO_PUSH, np.zeros(3)
    if pert.push_impulse > 0:
        push_step = min(int(round(push_t / dt)), n_steps - 1)
        mass = float((model.body_mass * mass_scale).sum())
        push_dv = pert.push_impulse / mass * np.array([np.cos(push_dir), np.sin(push_dir), 0.0])
    return Draws(
        net_id=np.array([net_id], dtype=np.uint32),
        base_pos=base_pos[None],
        base_quat=base_quat[None],
        joint_q=joint_q[None],
        qvel=qvel[None],
        joint_offset=(np.zeros(nj) if offset is None else offset)[None],
        push_step=np.array([push_step], dtype=np.int32),
        push_dv=push_dv[None],
        motor_scale=_factor(pert.motor_jitter, z_motor)[None],
        mass_scale=mass_scale[None],
    )


def _draws(cfg, model, keys) -> Draws:
    p = cfg.physics
    slope, n_steps = p.ground_profile.slope_at(0.0), steps(cfg.fitness.episode, p.dt)
    return Draws.concat([draw(w, model, cfg.perturbation, slope, p.dt, n_steps) for w in keys])


def training(cfg, model, run_seed: int, generation: int) -> Draws:
    """The ``fitness.trials`` training draws of one run's generation (shared by all its
    genomes)."""
    keys = [(run_seed, STREAM_TRAINING, generation, k) for k in range(cfg.fitness.trials)]
    return _draws(cfg, model, keys)


def validation(cfg, model, run_seed: int) -> Draws:
    """The ``robustness.validation_trials`` validation draws of one run."""
    n = cfg.robustness.validation_trials
    return _draws(cfg, model, [(run_seed, STREAM_VALIDATION, k) for k in range(n)])


def heldout(cfg, model, seed: int, n: int) -> Draws:
    """``n`` held-out draws (robustness replays) of ``cfg``'s perturbations."""
    return _draws(cfg, model, [(seed, STREAM_HELDOUT, k) for k in range(n)])


def aggregate(scores: np.ndarray, fitness_cfg) -> np.ndarray:
    """[G] a genome's fitness from its trials' scores [G, K] (``fitness.aggregate``)."""
    how = fitness_cfg.aggregate
    if how == "min":
        return scores.min(axis=1)
    if how == "quantile":
        return np.quantile(scores, fitness_cfg.quantile, axis=1)
    return scores.mean(axis=1)
