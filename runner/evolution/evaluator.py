"""The evaluator: the episode kernel's containers, loaded with batches of networks and their
trial draws (``runner.evolution.episode`` holds the kernel and its maths' wiring).

``Evaluator`` owns Taichi fields of one fixed capacity (every new capacity is a new
compile), splits larger batches into launches of ``LAUNCH_STEPS`` physics steps, and
returns per biped the distance, how the episode ended and the steps run. A batch comes
with its trials' draws (``runner.evolution.trials.Draws``: node-noise keys, initial
state, push, motor and mass factors); without them each network runs the paper's
deterministic episode, its node noise (if any) keyed by its own parameters
(``genome_ids``).
"""

import contextlib
import dataclasses
import math
import zlib

import numpy as np

from ctrnn.fields import CTRNNFields
from physics import api as physics_api
from physics import settings as solver_settings
from physics.bodies import BODY_FIELDS, bodies_of, load_bodies, scaled
from physics.model import build_model
from runner.config.schema_sensors import MAX_SENSORS
from runner.evolution import trials
from runner.evolution.episode import (
    LAUNCH_STEPS,
    EpisodeFields,
    EpisodeSettings,
    kernel_episode,
)

MAX_BODY_MODELS = 4096  # morphologies an evaluator keeps built (a few generations' worth)


def genome_ids(weight, tau, bias0) -> np.ndarray:
    """A noise key per network from its parameters (CRC-32 of their float32 bytes): the
    node noise of a network depends on the network, not on its batch or slot, so a replay
    sees the same noise. ``[B, ...] -> [B]`` uint32.

    Only episodes without draws use it (``Evaluator.unperturbed``: a champion's replay,
    ``cpg champion``, a recording); the evolution's evaluations, the validation and the
    robustness replays carry draws whose key comes from ``runner.evolution.trials``. Two
    distinct networks share a noise stream when their keys are equal: for n networks,
    about n (n - 1) / 2**33 pairs (2.6e-6 for a study's 150 champions, 1.2 at 10**5
    networks). A wider key would not lower that: ``ctrnn.kernels.func_noise_key`` folds
    (seed, key, step) into one 32-bit hash state, so two 64-bit keys collide there with the
    same 2**-32; only a 64-bit hash state would, and it would change every noise stream
    (Fig. 2, the trials, the held-out replays). A shared stream gives each network a
    correct draw of the noise; only a comparison that assumes the two independent sees
    it."""
    rows = [
        np.ascontiguousarray(np.concatenate([np.ravel(w), np.ravel(t), np.ravel(b)]), np.float32)
        for w, t, b in zip(weight, tau, bias0, strict=True)
    ]
    return np.array([zlib.crc32(r.tobytes()) for r in rows], dtype=np.uint32)


def build_biped(physics_cfg):
    """The ``physics.model.BipedModel`` of a ``[physics]`` config table."""
    kwargs = dict(
        density=physics_cfg.density,
        mass_scale=physics_cfg.mass_scale,
        motor_max_torque=physics_cfg.motor_max_torque,
        joint_armature=physics_cfg.armature,
        foot_arc_deg=physics_cfg.foot_arc_deg,
        foot_segment_length=physics_cfg.foot_segment_length,
        contact_points=physics_cfg.contact_points,
        thigh_length=physics_cfg.thigh_length,
        shank_length=physics_cfg.shank_length,
        leg_radius=physics_cfg.leg_radius,
        leg_spacing=physics_cfg.leg_spacing,
    )
    body = physics_cfg.body
    return build_model(body.kind, **kwargs, **dict(body.options))


class Evaluator:
    """Owns the Taichi containers of a fixed ``capacity`` and evaluates batches of networks.

    Args:
        cfg: the ``runner.config.schema.Config`` (its ``physics``, ``ctrnn``, ``fitness`` and
            ``coupling`` tables are read).
        capacity: bipeds per launch; larger batches are split. Keep it fixed for a
            process: every new capacity is a new compilation. ``configure`` takes another
            config of the same body structure without one.
    """

    def __init__(self, cfg, capacity: int):
        p = cfg.physics
        self.capacity = int(capacity)
        self.model = build_biped(p)
        self.n_neurons = self.model.n_joints
        self.model_fields = physics_api.ModelFields(self.model)
        self._bodies: dict = {}  # body()'s, by their dimensions
        self.params = physics_api.SimParams(**self._sim_values(p))
        self.state = physics_api.StateFields(self.model_fields, self.capacity, p.max_contacts)
        self.net = CTRNNFields(self.capacity, self.n_neurons)
        self.episode = EpisodeFields(self.capacity, self.n_neurons)
        self.settings = EpisodeSettings(**EpisodeSettings.values_from_config(cfg, self.model))
        self.physics_cfg = p
        self.cfg = cfg  # the config of the last configure (read it, never assign it)

    @staticmethod
    def _sim_values(p) -> dict:
        """``physics.api.SimParams``'s settings from a ``[physics]`` table."""
        return dict(
            dt=p.dt,
            gravity=solver_settings.GRAVITY,
            ground=p.ground_profile,
            friction=p.friction,
            n_iter=p.iterations,
            beta=p.erp,
            slop=p.slop,
            cfm=p.cfm,
            contact_margin=p.contact_margin,
            speculative_contacts=p.speculative_contacts,
            speculative_limits=p.speculative_limits,
            friction_model=p.friction_model,
            friction_cfm=p.friction_cfm,
        )

    def accepts(self, cfg) -> bool:
        """Whether ``configure(cfg)`` can reuse this evaluator's compiled kernels: the
        same body structure (``physics.api.ModelFields.structure``) and contact capacity."""
        p = cfg.physics
        if p == self.physics_cfg:
            return True
        if p.max_contacts != self.physics_cfg.max_contacts:
            return False
        mf = self.model_fields
        return mf.structure(build_biped(p)) == mf.structure(mf.model)

    def configure(self, cfg) -> None:
        """Take ``cfg``'s settings: episode, network, coupling and fitness, and a
        ``[physics]`` table of the same body structure (masses, sole, slope, armature,
        contact softness are values in fields: no recompile). ValueError otherwise."""
        p = cfg.physics
        if p != self.physics_cfg:
            if not self.accepts(cfg):
                raise ValueError("the evaluator was built for another body structure")
            model = build_biped(p)
            self.model_fields.assign(model)
            self.params.set(**self._sim_values(p))
            self.physics_cfg, self.model = p, model
            self._bodies.clear()
        self.cfg = cfg
        self.settings.set(**EpisodeSettings.values_from_config(cfg, self.model))

    @contextlib.contextmanager
    def noise(self, variance: float):
        """The episodes run inside take node noise of ``variance`` (a training curriculum's,
        ``fitness.noise_at``); afterwards the config's ``ctrnn.noise_variance`` again."""
        self.settings.set(noise_std=math.sqrt(variance))
        try:
            yield
        finally:
            self.settings.set(noise_std=math.sqrt(self.cfg.ctrnn.noise_variance))

    @property
    def n_steps(self) -> int:
        """Physics steps of an episode: episode / physics.dt (800 for 8 s at 0.01 s)."""
        return int(self.settings.value("n_steps"))

    def unperturbed(self, weight, tau, bias0) -> trials.Draws:
        """The draws of the paper's deterministic episode for these networks (node noise,
        if any, keyed by each network's own parameters: ``genome_ids``)."""
        slope = self.physics_cfg.ground_profile.slope_at(0.0)
        return trials.unperturbed(self.model, slope, genome_ids(weight, tau, bias0))

    def evaluate(
        self,
        weight,
        tau,
        bias0,
        adapt,
        sensor_weight=None,
        coef_gain=None,
        draws=None,
        bodies=None,
    ):
        """Run the episodes of a batch of networks under the configured settings
        (``configure``: adaptation rule, coef schedule, bias clip, coupling, band).

        Args:
            weight: [B, n, n] (``weight[i_e, i_post, i_pre]``), tau [B, n] (network time
                units), bias0 [B, n]: decoded parameters (``runner.evolution.genome.decode``).
            adapt: [B] int, 1 for adaptive networks.
            sensor_weight: [B, n, MAX_SENSORS] sensor-to-input weights, coef_gain [B]
                (``runner.evolution.genome.decode_sensors``); None: zeros (no sensors).
            draws: the B bipeds' trial draws (``runner.evolution.trials.Draws``); None:
                ``unperturbed``.
            bodies: per biped a dict of ``[physics]`` dimensions (``[morphology]``'s
                genes), each biped the body they give, in its own standing pose under its
                draw; None: every biped the configured body.

        Returns:
            dict of arrays: ``distance`` [B] (m, float64), ``ended`` (END_*), ``steps``
            (physics steps run), ``errno`` (physics error code, 0 = ok), and
            ``segment_distance`` [B, MAX_KNOTS] (``EpisodeFields``).
        """
        n_total = len(weight)
        out = {k: [] for k in ("distance", "ended", "steps", "errno", "segment_distance")}
        for lo in range(0, n_total, self.capacity):
            hi = min(lo + self.capacity, n_total)
            sw = None if sensor_weight is None else sensor_weight[lo:hi]
            gain = None if coef_gain is None else coef_gain[lo:hi]
            part = None if draws is None else draws.rows(slice(lo, hi))
            body = None if bodies is None else bodies[lo:hi]
            self.start(weight[lo:hi], tau[lo:hi], bias0[lo:hi], adapt[lo:hi], sw, gain, part, body)
            t = 0
            while t < self.n_steps:
                t = self.advance(t, min(t + LAUNCH_STEPS, self.n_steps))
            for k, v in self.result().items():
                out[k].append(v)
        return {k: np.concatenate(v) for k, v in out.items()}

    def _pad(self, a: np.ndarray, fill: float) -> np.ndarray:
        """``a`` extended along axis 0 to the capacity (unused slots are never simulated)."""
        pad = np.full((self.capacity - len(a),) + a.shape[1:], fill, dtype=np.float64)
        return np.concatenate([np.asarray(a, dtype=np.float64), pad])

    def start(
        self,
        weight,
        tau,
        bias0,
        adapt,
        sensor_weight=None,
        coef_gain=None,
        draws=None,
        bodies=None,
    ) -> None:
        """Load a batch (at most ``capacity`` networks) and reset the bipeds; then
        ``advance`` runs the warm-up and the steps (arguments as ``evaluate``)."""
        b = len(weight)
        if b > self.capacity:
            raise ValueError(f"{b} networks exceed the capacity {self.capacity}")
        self._batch = b
        n = self.n_neurons
        self.net.synapse_weight.from_numpy(self._pad(weight, 0.0).astype(np.float32))
        self.net.neuron_tau.from_numpy(self._pad(tau, 1.0).astype(np.float32))
        self.net.neuron_bias.from_numpy(self._pad(bias0, 0.0).astype(np.float32))
        self.net.neuron_y.from_numpy(np.zeros((self.capacity, n), np.float32))
        self.net.neuron_input.from_numpy(np.zeros((self.capacity, n), np.float32))
        if draws is None:
            draws = self.unperturbed(weight, tau, bias0)
        if len(draws) != b:
            raise ValueError(f"{len(draws)} draws for {b} networks")
        ids = np.zeros(self.capacity, dtype=np.uint32)
        ids[:b] = draws.net_id
        self.net.net_id.from_numpy(ids)
        self.episode.adapt.from_numpy(self._pad(adapt, 0).astype(np.int32))
        if sensor_weight is None:
            sensor_weight = np.zeros((b, n, MAX_SENSORS))
        if coef_gain is None:
            coef_gain = np.zeros(b)
        self.episode.sensor_weight.from_numpy(self._pad(sensor_weight, 0.0).astype(np.float32))
        self.episode.coef_gain.from_numpy(self._pad(coef_gain, 0.0).astype(np.float32))
        physics_api.kernel_clear(self.model_fields, self.state)
        if bodies is not None:
            draws = self._own_bodies(draws, bodies)
        pad_rows = np.minimum(np.arange(self.capacity), b - 1)  # slots past b: unused
        pad = draws.rows(pad_rows)
        self.state.base_pos.from_numpy(pad.base_pos)
        self.state.base_quat.from_numpy(pad.base_quat)
        self.state.joint_q.from_numpy(pad.joint_q)
        self.state.qvel.from_numpy(pad.qvel)
        # kernel_clear gave every slot the model's body: load only what differs from it.
        if bodies is not None:
            rows = [self.body(bodies[i])[1] for i in pad_rows]
            stacked = {k: np.concatenate([r[k] for r in rows]) for k in BODY_FIELDS}
            load_bodies(self.state, scaled(stacked, pad.mass_scale))
        elif np.any(pad.mass_scale != 1.0):
            own = {
                "body_mass": self.model.body_mass[None],
                "body_inertia": self.model.body_inertia[None],
            }
            load_bodies(self.state, scaled(own, pad.mass_scale))
        bound = float(self.physics_cfg.motor_max_torque)
        self.state.joint_max_torque.from_numpy(bound * pad.motor_scale)
        self.episode.motor_scale.from_numpy(pad.motor_scale)
        self.episode.push_step.from_numpy(pad.push_step)
        self.episode.push_dv.from_numpy(pad.push_dv)

    def body(self, dims: dict) -> tuple:
        """(model, its body rows at mass scale 1 (``physics.bodies.bodies_of``), its
        standing pose) of the configured body with the ``[physics]`` dimensions ``dims``,
        built once per process and kept: a population's elite and every trial share them."""
        key = tuple(sorted(dims.items()))
        entry = self._bodies.get(key)
        if entry is None:
            if len(self._bodies) > MAX_BODY_MODELS:
                self._bodies.clear()
            model = build_biped(dataclasses.replace(self.physics_cfg, **dims))
            rows = bodies_of(self.model_fields, [model], np.ones((1, model.n_bodies)))
            pose = model.standing_pose(self.physics_cfg.ground_profile.slope_at(0.0))
            entry = self._bodies[key] = (model, rows, pose)
        return entry

    def _own_bodies(self, draws: trials.Draws, bodies) -> trials.Draws:
        """``draws`` with each biped's initial pose of its own body (the same joint offset)
        and its push's velocity change for its own mass (the same impulse)."""
        slope = self.physics_cfg.ground_profile.slope_at(0.0)
        poses = []
        dv = np.array(draws.push_dv, dtype=np.float64)
        shared = (self.model.body_mass[None] * draws.mass_scale).sum(axis=1)
        for i, dims in enumerate(bodies):
            model, _, pose = self.body(dims)
            offset = draws.joint_offset[i]
            poses.append(model.standing_pose(slope, offset) if offset.any() else pose)
            if dv[i].any():
                dv[i] *= shared[i] / float((model.body_mass * draws.mass_scale[i]).sum())
        base_pos, base_quat, joint_q = (np.array([p[k] for p in poses]) for k in range(3))
        return dataclasses.replace(
            draws, base_pos=base_pos, base_quat=base_quat, joint_q=joint_q, push_dv=dv
        )

    def advance(self, t_begin: int, t_end: int, begin: bool | None = None) -> int:
        """Physics steps t_begin .. t_end-1 of the loaded batch, after the warm-up when
        ``begin`` (default: t_begin == 0). Returns t_end."""
        if begin is None:
            begin = t_begin == 0
        kernel_episode(
            self.model_fields,
            self.state,
            self.params,
            self.net,
            self.episode,
            self.settings,
            self._batch,
            int(begin),
            t_begin,
            t_end,
        )
        return t_end

    def result(self) -> dict:
        """The loaded batch's episode results so far (see ``evaluate``)."""
        b = self._batch
        return {
            "distance": self.episode.distance.to_numpy()[:b],
            "ended": self.episode.ended.to_numpy()[:b],
            "steps": self.episode.steps.to_numpy()[:b],
            "errno": self.state.errno.to_numpy()[:b],
            "segment_distance": self.episode.segment_distance.to_numpy()[:b],
        }
