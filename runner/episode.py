"""The fused evaluation kernel: a whole population's episodes in one launch (Sect. 6).

One thread owns one biped (``i_e``) for its whole episode:

1. ``warmup_steps`` CTRNN steps with the biped held in its initial pose (Sect. 6: "each
   network controller was iterated a given number of steps (100) before taking the
   control of the biped joints");
2. then up to ``n_steps`` times: ``ctrnn.kernels.func_step`` (one network step per
   physics step) -> joint commands (``func_joint_command``, one neuron per joint, neuron
   order = joint order) -> ``physics.solver.func_step`` -> fitness update: the height
   along the ground normal of the centre of mass (COM; or, ``fitness.height_of =
   "base"``, of the base body's own COM) is checked against [height_lo, height_hi] times
   its initial value and, while inside, the forward displacement of the COM along the
   ground's walking direction is recorded.

The loop ends at the first pose outside the height band or at a physics error code, so
a fallen biped's thread finishes early. Nothing leaves the kernel but, per biped, the
forward distance at the last in-band pose, how the episode ended and the steps run; the
host (``runner.fitness``) turns those into a score. The maths of bodies and neurons stay
in ``physics`` and ``ctrnn``; this module only wires them together.

Bit-reproducibility: a biped reads and writes only its own rows of every field, the
noise is a counter hash of (seed, net_id, step, i_n), and the containers keep a fixed
capacity (field shapes are compile-time constants in Taichi), so a biped's result does
not depend on the batch it shares, its slot in it, or the thread count.
"""

import numpy as np
import taichi as ti

from ctrnn import kernels as ctrnn_kernels
from ctrnn.fields import CTRNNFields
from physics import api as physics_api
from physics.kinematics import func_forward_kinematics
from physics.solver import func_step as physics_step

MAPPING_VELOCITY = 0
MAPPING_SERVO = 1
MAPPING_CODES = {"velocity": MAPPING_VELOCITY, "servo": MAPPING_SERVO}

HEIGHT_COM = 0  # the height band applies to the whole body's centre of mass
HEIGHT_BASE = 1  # ... to the centre of mass of the base body (hip or trunk)
HEIGHT_CODES = {"com": HEIGHT_COM, "base": HEIGHT_BASE}

END_TIME = 0  # ran the whole episode
END_LOW = 1  # COM fell below height_lo * h0
END_HIGH = 2  # COM rose above height_hi * h0
END_ERROR = 3  # physics error code (errno != 0)
END_NAMES = {END_TIME: "time", END_LOW: "low", END_HIGH: "high", END_ERROR: "error"}


@ti.data_oriented
class EpisodeFields:
    """Per-biped episode inputs and outputs (struct of arrays, ``[i_e]``).

    Attributes:
        adapt: [capacity] i32, 1 where the network's biases adapt (Eq. 4), else 0.
        distance: [capacity] f64, m, forward COM displacement at the last in-band pose.
        ended: [capacity] i32, one of END_TIME / END_LOW / END_HIGH / END_ERROR.
        steps: [capacity] i32, physics steps simulated.
        height0: [capacity] f64, m, initial COM height along the ground normal.
    """

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.adapt = ti.field(ti.i32, capacity)
        self.distance = ti.field(ti.f64, capacity)
        self.ended = ti.field(ti.i32, capacity)
        self.steps = ti.field(ti.i32, capacity)
        self.height0 = ti.field(ti.f64, capacity)


@ti.func
def func_com(model: ti.template(), state: ti.template(), i_e):
    """Centre of mass of biped i_e (world, m) from the body frames of the last kinematics."""
    total = ti.cast(0.0, ti.f64)
    com = ti.Vector.zero(ti.f64, 3)
    for i_b in ti.static(range(model.n_bodies)):
        m = model.body_mass[i_b]
        total += m
        com += m * state.xcom[i_e, i_b]
    return com / total


@ti.func
def func_height_point(state: ti.template(), i_e, com, height_ref):
    """The point whose height the band checks: the COM, or the base body's own COM."""
    point = com
    if height_ref == HEIGHT_BASE:
        point = state.xcom[i_e, 0]
    return point


@ti.func
def func_joint_command(model: ti.template(), state: ti.template(), i_e, out, mapping, vmax, gain):
    """Target joint rates (rad/s) from neuron outputs ``out`` (ti.Vector(n), in (0, 1)).

    velocity: rate = vmax (2 o - 1); servo: rate = clamp(gain (lo + o (hi - lo) - q), +-vmax).
    """
    for i_j in ti.static(range(model.n_joints)):
        o = ti.cast(out[i_j], ti.f64)
        rate = vmax * (2.0 * o - 1.0)
        if mapping == MAPPING_SERVO:
            lo = model.joint_limit_lo[i_j]
            hi = model.joint_limit_hi[i_j]
            target = lo + o * (hi - lo)
            rate = ti.math.clamp(gain * (target - state.joint_q[i_e, i_j]), -vmax, vmax)
        state.joint_target_vel[i_e, i_j] = rate


@ti.kernel
def kernel_episode(
    model: ti.template(),
    state: ti.template(),
    params: ti.template(),
    net: ti.template(),
    ep: ti.template(),
    n_envs: ti.i32,
    n_warmup: ti.i32,
    n_steps: ti.i32,
    dt_net: ti.f32,
    coef: ti.f32,
    bias_limit: ti.f32,
    noise_std: ti.f32,
    rule: ti.i32,
    seed: ti.u32,
    mapping: ti.i32,
    vmax: ti.f64,
    gain: ti.f64,
    height_lo: ti.f64,
    height_hi: ti.f64,
    height_ref: ti.i32,
):
    """Evaluate bipeds 0 .. n_envs-1 (see the module docstring); results in ``ep``."""
    for i_e in range(n_envs):
        y, bias, weight, rate, inp = ctrnn_kernels.func_load_network(net, i_e, dt_net)
        adapt = ep.adapt[i_e]
        net_id = net.net_id[i_e]
        for t in range(n_warmup):
            y, bias = ctrnn_kernels.func_step(
                y, bias, weight, rate, inp, coef, bias_limit, noise_std, adapt, rule, seed,
                net_id, ti.cast(t, ti.u32),
            )  # fmt: skip
        normal = params.plane_normal[None]
        forward = params.plane_tangent1[None]
        func_forward_kinematics(model, state, i_e)
        com0 = func_com(model, state, i_e)
        h0 = func_height_point(state, i_e, com0, height_ref).dot(normal)
        x0 = com0.dot(forward)
        distance = ti.cast(0.0, ti.f64)
        ended = END_TIME
        n_done = 0
        for t in range(n_steps):
            y, bias = ctrnn_kernels.func_step(
                y, bias, weight, rate, inp, coef, bias_limit, noise_std, adapt, rule, seed,
                net_id, ti.cast(n_warmup + t, ti.u32),
            )  # fmt: skip
            out = ctrnn_kernels.func_sigmoid(y + bias)
            func_joint_command(model, state, i_e, out, mapping, vmax, gain)
            physics_step(model, state, params, i_e)
            n_done += 1
            if state.errno[i_e] != 0:
                ended = END_ERROR
            else:
                func_forward_kinematics(model, state, i_e)
                com = func_com(model, state, i_e)
                h = func_height_point(state, i_e, com, height_ref).dot(normal)
                if h < height_lo * h0:
                    ended = END_LOW
                elif h > height_hi * h0:
                    ended = END_HIGH
                else:
                    distance = com.dot(forward) - x0
            if ended != END_TIME:
                break
        ctrnn_kernels.func_store_network(net, i_e, y, bias)
        ep.distance[i_e] = distance
        ep.ended[i_e] = ended
        ep.steps[i_e] = n_done
        ep.height0[i_e] = h0


def build_biped(physics_cfg):
    """The ``physics.model.BipedModel`` of a ``[physics]`` config table."""
    from physics.model import build_model

    kwargs = dict(
        density=physics_cfg.density,
        mass_scale=physics_cfg.mass_scale,
        motor_max_torque=physics_cfg.motor_max_torque,
        foot_arc_deg=physics_cfg.foot_arc_deg,
        foot_segment_length=physics_cfg.foot_segment_length,
    )
    if physics_cfg.biped == "chain":
        kwargs["chain_links"] = physics_cfg.chain_links
    return build_model(physics_cfg.biped, **kwargs)


class Evaluator:
    """Owns the Taichi containers of a fixed ``capacity`` and evaluates batches of networks.

    Args:
        cfg: the ``runner.schema.Config`` (its ``physics``, ``ctrnn``, ``fitness`` and
            ``coupling`` tables are read).
        capacity: bipeds per launch; larger batches are split. Keep it fixed for a
            process: every new capacity is a new compilation.
    """

    def __init__(self, cfg, capacity: int):
        p = cfg.physics
        self.cfg = cfg
        self.capacity = int(capacity)
        self.model = build_biped(p)
        self.n_neurons = self.model.n_joints
        self.model_fields = physics_api.ModelFields(self.model)
        self.params = physics_api.SimParams(
            p.dt,
            -9.81,
            p.slope_deg,
            p.friction,
            p.iterations,
            physics_api.DEFAULT_BETA,
            physics_api.DEFAULT_SLOP,
            physics_api.DEFAULT_CFM,
        )
        self.state = physics_api.StateFields(self.model_fields, self.capacity, p.max_contacts)
        self.net = CTRNNFields(self.capacity, self.n_neurons)
        self.ep = EpisodeFields(self.capacity)
        base_pos, base_quat, joint_q = self.model.standing_pose(p.slope_deg)
        cap = self.capacity
        self._pose = (
            np.tile(base_pos, (cap, 1)),
            np.tile(base_quat, (cap, 1)),
            np.tile(joint_q, (cap, 1)),
            np.full((cap, self.model.n_joints), float(p.motor_max_torque)),
        )

    @property
    def n_steps(self) -> int:
        """Physics steps of an episode: episode / physics.dt (800 for 8 s at 0.01 s)."""
        return int(round(self.cfg.fitness.episode / self.cfg.physics.dt))

    def evaluate(self, weight, tau, bias0, adapt, rule: int, coef: float, bias_limit: float):
        """Run the episodes of a batch of networks.

        Args:
            weight: [B, n, n] (``weight[i_e, i_post, i_pre]``), tau [B, n] (network time
                units), bias0 [B, n]: decoded parameters (``runner.genome.decode``).
            adapt: [B] int, 1 for adaptive networks.
            rule: ``ctrnn.settings.RULE_LITERAL`` or ``RULE_RELAX``.
            coef: Eq. 4's adaptation coefficient; bias_limit: clip (0 = none).

        Returns:
            dict of [B] arrays: ``distance`` (m, float64), ``ended`` (END_*), ``steps``
            (physics steps run), ``errno`` (physics error code, 0 = ok).
        """
        n_total = len(weight)
        out = {k: [] for k in ("distance", "ended", "steps", "errno")}
        for lo in range(0, n_total, self.capacity):
            hi = min(lo + self.capacity, n_total)
            chunk = self._run_chunk(
                weight[lo:hi], tau[lo:hi], bias0[lo:hi], adapt[lo:hi], rule, coef, bias_limit
            )
            for k, v in chunk.items():
                out[k].append(v)
        return {k: np.concatenate(v) for k, v in out.items()}

    def _pad(self, a: np.ndarray, fill: float) -> np.ndarray:
        """``a`` extended along axis 0 to the capacity (unused slots are never simulated)."""
        pad = np.full((self.capacity - len(a),) + a.shape[1:], fill, dtype=np.float64)
        return np.concatenate([np.asarray(a, dtype=np.float64), pad])

    def _run_chunk(self, weight, tau, bias0, adapt, rule, coef, bias_limit) -> dict:
        b = len(weight)
        n = self.n_neurons
        c = self.cfg
        self.net.synapse_weight.from_numpy(self._pad(weight, 0.0).astype(np.float32))
        self.net.neuron_tau.from_numpy(self._pad(tau, 1.0).astype(np.float32))
        self.net.neuron_bias.from_numpy(self._pad(bias0, 0.0).astype(np.float32))
        self.net.neuron_y.from_numpy(np.zeros((self.capacity, n), np.float32))
        self.net.neuron_input.from_numpy(np.zeros((self.capacity, n), np.float32))
        self.net.net_id.from_numpy(np.arange(self.capacity, dtype=np.uint32))
        self.ep.adapt.from_numpy(self._pad(adapt, 0).astype(np.int32))
        physics_api.kernel_clear(self.state)
        base_pos, base_quat, joint_q, max_torque = self._pose
        self.state.base_pos.from_numpy(base_pos)
        self.state.base_quat.from_numpy(base_quat)
        self.state.joint_q.from_numpy(joint_q)
        self.state.joint_max_torque.from_numpy(max_torque)
        kernel_episode(
            self.model_fields,
            self.state,
            self.params,
            self.net,
            self.ep,
            b,
            c.fitness.warmup_steps,
            self.n_steps,
            c.ctrnn.dt,
            coef,
            bias_limit,
            0.0,
            rule,
            0,
            MAPPING_CODES[c.coupling.mapping],
            c.coupling.max_velocity,
            c.coupling.gain,
            c.fitness.height_lo,
            c.fitness.height_hi,
            HEIGHT_CODES[c.fitness.height_of],
        )
        return {
            "distance": self.ep.distance.to_numpy()[:b],
            "ended": self.ep.ended.to_numpy()[:b],
            "steps": self.ep.steps.to_numpy()[:b],
            "errno": self.state.errno.to_numpy()[:b],
        }
