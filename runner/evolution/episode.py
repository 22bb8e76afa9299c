"""The fused evaluation kernel: a whole population's episodes, launch by launch (Sect. 6).

One thread owns one biped (``i_e``) for its whole episode:

1. ``warmup_steps`` CTRNN steps with the biped held in its initial pose (Sect. 6: "each
   network controller was iterated a given number of steps (100) before taking the
   control of the biped joints");
2. then up to ``n_steps`` times: ``ctrnn.net_steps`` calls of ``ctrnn.kernels.func_step``
   (one by default: one network step per physics step) -> joint commands
   (``func_joint_command``: velocity motor, servo or torsional spring; one neuron per
   joint, neuron order = joint order) -> the physics step
   (``physics.solver.func_step_from_kinematics``: the body frames are computed once per
   step, after it, for the COM) -> fitness update:
   the height along the ground normal of the centre of mass (COM; or, ``fitness.height_of
   = "base"``, of the base body's own COM) is checked against [height_lo, height_hi]
   times its initial value and, while inside, the forward displacement of the COM along
   the ground's walking direction is recorded.

An episode runs in launches of at most ``LAUNCH_STEPS`` physics steps; everything it
carries from one launch to the next (network state, physics state, distance, how it
ended) lives in the fields, so the cut changes no result (tested), a signal is handled
between launches, and a replay reads the state after every step. The loop ends at the
first pose outside the height band or at a physics error code, so a fallen biped's
thread finishes early. Nothing leaves the kernel but, per biped, the forward distance at
the last in-band pose, how the episode ended and the steps run; the host
(``runner.evolution.evolve.score``) turns those into a score. The maths of bodies and neurons
stay in ``physics`` and ``ctrnn``; this module only wires them together.

Bit-reproducibility: a biped reads and writes only its own rows of every field, the
noise is a counter hash of (seed, net_id, step, i_n) with ``net_id`` the trial's key
(``runner.evolution.trials``) or a hash of the network's own parameters
(``runner.evolution.evaluator.genome_ids``), and the containers keep a fixed capacity
(field shapes are compile-time constants in Taichi), so a biped's result does not depend
on the batch it shares, its slot in it, or the thread count.
"""

import numpy as np
import taichi as ti

from ctrnn import kernels as ctrnn_kernels
from ctrnn.settings import RULE_CODES
from physics.contacts import func_ground_separation
from physics.kinematics import func_forward_kinematics
from physics.solver import func_step_from_kinematics as physics_step
from runner.config.schema import steps
from runner.config.schema_modulation import MAX_KNOTS
from runner.config.schema_sensors import MAX_SENSORS, SENSORS

MAPPING_VELOCITY = 0
MAPPING_SERVO = 1
MAPPING_SPRING = 2
MAPPING_SERVO_STAND = 3
MAPPING_CODES = {
    "velocity": MAPPING_VELOCITY,
    "servo": MAPPING_SERVO,
    "spring": MAPPING_SPRING,
    "servo_stand": MAPPING_SERVO_STAND,
}

HEIGHT_COM = 0  # the height band applies to the whole body's centre of mass
HEIGHT_BASE = 1  # ... to the centre of mass of the base body (hip or trunk)
HEIGHT_CODES = {"com": HEIGHT_COM, "base": HEIGHT_BASE}

END_TIME = 0  # ran the whole episode (or, between launches, still running)
END_LOW = 1  # COM fell below height_lo * h0
END_HIGH = 2  # COM rose above height_hi * h0
END_ERROR = 3  # physics error code (errno != 0)
END_NAMES = {END_TIME: "time", END_LOW: "low", END_HIGH: "high", END_ERROR: "error"}

# Physics steps per kernel launch: an episode is cut into launches of at most this many
# steps (its state stays in the fields between them), so a signal (Ctrl-C, SIGTERM) is
# handled within one launch and a replay can read the state after every step.
LAUNCH_STEPS = 100


@ti.data_oriented
class EpisodeFields:
    """Per-biped episode state and outputs (struct of arrays, ``[i_e]``); they persist
    between the launches of one episode.

    Attributes:
        adapt: [capacity] i32, 1 where the network's biases adapt (Eq. 4), else 0.
        distance: [capacity] f64, m, forward COM displacement at the last in-band pose.
        ended: [capacity] i32, one of END_TIME / END_LOW / END_HIGH / END_ERROR.
        steps: [capacity] i32, physics steps simulated.
        height0: [capacity] f64, m, initial height (along the ground normal) of the point
            the band checks.
        forward0: [capacity] f64, m, initial COM position along the walking direction.
        segment_distance: [capacity, MAX_KNOTS] f64, m, ``distance`` at the last step
            simulated in each segment of the coef schedule (segment k: from knot k to
            knot k + 1); 0 for segments not reached. A speed-tracking fitness reads it.
        sensor_weight: [capacity, n_neurons, MAX_SENSORS] f32, the weight of sensor s
            (``runner.config.schema_sensors.SENSORS`` order) into neuron i's input I_i.
        coef_gain: [capacity] f32, surface-driven coef: Eq. 4's coef is the schedule's
            value plus this times the sensed ground slope (rad), at least 0.
        push_step: [capacity] i32, the physics step before which the trial's push changes
            every body's velocity by push_dv ([capacity] vec3 f64, m/s, world); -1: none.
        motor_scale: [capacity, n_neurons] f64, factor on each motor's torque bound (the
            spring's bound too; ``runner.evolution.trials``).
    """

    def __init__(self, capacity: int, n_neurons: int):
        self.capacity = capacity
        self.adapt = ti.field(ti.i32, capacity)
        self.distance = ti.field(ti.f64, capacity)
        self.ended = ti.field(ti.i32, capacity)
        self.steps = ti.field(ti.i32, capacity)
        self.height0 = ti.field(ti.f64, capacity)
        self.forward0 = ti.field(ti.f64, capacity)
        self.segment_distance = ti.field(ti.f64, (capacity, MAX_KNOTS))
        self.sensor_weight = ti.field(ti.f32, (capacity, n_neurons, MAX_SENSORS))
        self.coef_gain = ti.field(ti.f32, capacity)
        self.push_step = ti.field(ti.i32, capacity)
        self.push_dv = ti.Vector.field(3, ti.f64, capacity)
        self.motor_scale = ti.field(ti.f64, (capacity, n_neurons))


@ti.data_oriented
class EpisodeSettings:
    """The episode's settings as 0-d fields, read by ``kernel_episode``: values, not
    compile-time constants, so one compiled kernel serves every setting. Built once from a
    config (``from_config``); ``set`` changes single values (the adaptation per call).

    Attributes (0-d fields):
        n_warmup: i32, network steps with the biped held (Sect. 6). n_steps: i32, physics
            steps of an episode. net_steps: i32, network steps per physics step.
        dt_net: f32, Euler step (network time units).
        coef_times, coef_values: [MAX_KNOTS] f32, Eq. 4's coefficient as a schedule
            (knot times in physics steps); coef_knots: i32, knots used; coef_linear: i32,
            1 for a ramp between knots (``func_coef_at``). Set as ``coef = (times in
            steps, values, linear)``.
        bias_limit: f32, clip of adapted biases (0 = none). noise_std: f32, node noise
            (Fig. 2). rule: i32, ``ctrnn.settings.RULE_*``. seed: u32, noise seed.
        mapping: i32, MAPPING_*. vmax: f64 rad/s. gain: f64 1/s (servo). stiffness: f64
            N m/rad, damping: f64 N m s/rad, max_torque: f64 N m (spring).
        height_lo, height_hi: f64, fractions of the initial height. height_ref: i32,
            HEIGHT_*.
        sensing: i32, 1 when the sensors act (inputs or a surface-driven coef; 0 keeps the
            inputs at 0 and coef the schedule's). sensor_scale: [MAX_SENSORS] f32, factor
            on each raw reading. foot_left, foot_right: i32, the foot bodies (-1: none).
    """

    _I32 = (
        "n_warmup", "n_steps", "net_steps", "rule", "mapping", "height_ref", "coef_knots",
        "coef_linear", "sensing", "foot_left", "foot_right",
    )  # fmt: skip
    _F32 = ("dt_net", "bias_limit", "noise_std")
    _F64 = ("vmax", "gain", "stiffness", "damping", "max_torque", "height_lo", "height_hi")
    _NAMES = frozenset(_I32 + _F32 + _F64 + ("seed", "coef", "sensor_scale"))

    def __init__(self, **values):
        for name in self._I32:
            setattr(self, name, ti.field(ti.i32, ()))
        for name in self._F32:
            setattr(self, name, ti.field(ti.f32, ()))
        for name in self._F64:
            setattr(self, name, ti.field(ti.f64, ()))
        self.seed = ti.field(ti.u32, ())
        self.coef_times = ti.field(ti.f32, MAX_KNOTS)
        self.coef_values = ti.field(ti.f32, MAX_KNOTS)
        self.sensor_scale = ti.field(ti.f32, MAX_SENSORS)
        self.set(**values)

    def set(self, **values) -> None:
        for name, value in values.items():
            if name not in self._NAMES:
                raise TypeError(f"EpisodeSettings has no setting {name!r}")
            if name == "coef":
                self._set_coef(*value)
            elif name == "sensor_scale":
                self.sensor_scale.from_numpy(np.asarray(value, np.float32))
            else:
                getattr(self, name)[None] = value

    def _set_coef(self, times, values, linear: bool) -> None:
        n = len(times)
        if not 1 <= n <= MAX_KNOTS or len(values) != n:
            raise ValueError(f"a coef schedule needs 1 to {MAX_KNOTS} (time, value) knots")
        pad = [0.0] * (MAX_KNOTS - n)
        self.coef_times.from_numpy(np.array(list(times) + pad, np.float32))
        self.coef_values.from_numpy(np.array(list(values) + pad, np.float32))
        self.coef_knots[None] = n
        self.coef_linear[None] = int(linear)

    def value(self, name: str):
        return getattr(self, name)[None]

    @classmethod
    def values_from_config(cls, cfg, model) -> dict:
        """The settings of a config's ``[ctrnn]``, ``[coupling]``, ``[fitness]``,
        ``[physics]`` and ``[sensors]`` tables for the body ``model``."""
        net, coupling, fitness = cfg.ctrnn, cfg.coupling, cfg.fitness
        physics, sensors = cfg.physics, cfg.sensors
        names = list(model.body_name)
        foot = {side: names.index(f"{side}_foot") if f"{side}_foot" in names else -1
                for side in ("left", "right")}  # fmt: skip
        schedule = net.schedule
        return dict(
            n_warmup=fitness.warmup_steps,
            n_steps=steps(fitness.episode, physics.dt),
            net_steps=net.net_steps,
            dt_net=net.dt,
            coef=(
                [t / physics.dt for t in schedule.times],
                schedule.values,
                schedule.interpolation == "linear",
            ),
            bias_limit=net.bias_range if net.clip_bias else 0.0,
            noise_std=float(np.sqrt(net.noise_variance)),
            rule=RULE_CODES[net.adaptation],
            seed=int(cfg.experiment.seed) % 2**32,
            mapping=MAPPING_CODES[coupling.mapping],
            vmax=coupling.max_velocity,
            gain=coupling.gain,
            stiffness=coupling.stiffness,
            damping=coupling.damping,
            max_torque=physics.motor_max_torque,
            height_lo=fitness.height_lo,
            height_hi=fitness.height_hi,
            height_ref=HEIGHT_CODES[fitness.height_of],
            sensing=int(sensors.acts),
            sensor_scale=sensors.scale_vector(),
            foot_left=foot["left"],
            foot_right=foot["right"],
        )


@ti.func
def func_com(model: ti.template(), state: ti.template(), i_e):
    """Centre of mass of biped i_e (world, m) from the body frames of the last kinematics."""
    total = ti.cast(0.0, ti.f64)
    com = ti.Vector.zero(ti.f64, 3)
    for i_b in ti.static(range(model.n_bodies)):
        m = state.body_mass[i_e, i_b]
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
def func_joint_command(
    model: ti.template(),
    state: ti.template(),
    i_e,
    out,
    settings: ti.template(),
    episode: ti.template(),
):
    """Joint commands from neuron outputs ``out`` (ti.Vector(n), in (0, 1)).

    velocity: motor rate = vmax (2 o - 1); servo: target angle lo + o (hi - lo), motor rate
    = clamp(gain (target - q), +-vmax); servo_stand: the same servo with o = 1/2 at the
    standing pose (q = 0), o -> 0 at lo and o -> 1 at hi, linear on each side; spring: the
    motor is off and the hinge is a torsional spring-damper toward the servo's target
    angle, torque = clamp(stiffness (target - q) - damping qdot, +-max_torque times the
    trial's motor factor) (Sect. 5: "simulated as torsional springs").
    """
    mapping = settings.mapping[None]
    vmax = settings.vmax[None]
    nbd = ti.static(model.n_base_dofs)
    for i_j in ti.static(range(model.n_joints)):
        o = ti.cast(out[i_j], ti.f64)
        rate = vmax * (2.0 * o - 1.0)
        if mapping != MAPPING_VELOCITY:
            lo = model.joint_limit_lo[i_j]
            hi = model.joint_limit_hi[i_j]
            target = lo + o * (hi - lo)
            if mapping == MAPPING_SERVO_STAND:
                target = lo * (1.0 - 2.0 * o) if o < 0.5 else hi * (2.0 * o - 1.0)
            error = target - state.joint_q[i_e, i_j]
            rate = ti.math.clamp(settings.gain[None] * error, -vmax, vmax)
            if mapping == MAPPING_SPRING:
                bound = settings.max_torque[None] * episode.motor_scale[i_e, i_j]
                torque = (
                    settings.stiffness[None] * error
                    - settings.damping[None] * state.qvel[i_e, nbd + i_j]
                )
                state.joint_applied[i_e, i_j] = ti.math.clamp(torque, -bound, bound)
                state.joint_max_torque[i_e, i_j] = 0.0
                rate = 0.0
        state.joint_target_vel[i_e, i_j] = rate


@ti.func
def func_coef_at(settings: ti.template(), t):
    """(coef, segment) at physics step ``t`` (f32) of the schedule in ``settings``: Eq. 4's
    coef is the first value before the first knot, the last after the last, and between
    knots the earlier value (step) or the straight line between the two (linear); the
    segment is the last knot at or before ``t`` (0 before the first)."""
    coef = settings.coef_values[0]
    segment = 0
    for k in range(1, settings.coef_knots[None]):
        t0 = settings.coef_times[k - 1]
        t1 = settings.coef_times[k]
        if t >= t1:
            coef = settings.coef_values[k]
            segment = k
        elif t >= t0 and settings.coef_linear[None] != 0:
            v0 = settings.coef_values[k - 1]
            coef = v0 + (settings.coef_values[k] - v0) * ((t - t0) / (t1 - t0))
    return coef, segment


@ti.func
def func_sensors(
    model: ti.template(), state: ti.template(), params: ti.template(), i_e, com, settings
):
    """(readings, slope): biped i_e's sensor readings in ``SENSORS`` order, each times its
    ``sensor_scale`` (ti.Vector(MAX_SENSORS), f32), and the raw slope (rad), from its state
    after the last physics step: the left and right foot in contact (1 when the foot has
    an active contact row of that step, else 0), the base body's pitch (rad, its rotation
    about +y from upright) and pitch rate (rad/s), and the slope (rad) of the ground plane
    nearest the COM ``com``."""
    left = 0.0
    right = 0.0
    for i_c in range(state.n_contacts[i_e]):
        i_b = model.cand_body[state.contact_cand[i_e, i_c]]
        if i_b == settings.foot_left[None]:
            left = 1.0
        elif i_b == settings.foot_right[None]:
            right = 1.0
    rot = state.xrot[i_e, 0]
    pitch = ti.atan2(rot[0, 2], rot[2, 2])
    spin = ti.Vector.zero(ti.f64, 3)
    for k in ti.static(range(model.n_base_dofs)):
        spin += state.dof_a[i_e, k] * state.qvel[i_e, k]
    _, normal = func_ground_separation(params, com)
    slope = ti.atan2(-normal[0], normal[2])
    # By name, laid out in SENSORS' order (which the sensor weights and scales follow): a
    # name of SENSORS that is not read here fails to compile.
    reading = {
        "contact_left": left, "contact_right": right, "pitch": pitch, "pitch_rate": spin[1],
        "slope": slope,
    }  # fmt: skip
    sensed = ti.Vector([reading[name] for name in ti.static(SENSORS)], ti.f32)
    for k in ti.static(range(MAX_SENSORS)):
        sensed[k] *= settings.sensor_scale[k]
    return sensed, slope


@ti.func
def func_step_settings(settings: ti.template(), adapt):
    """The ``ctrnn.kernels.StepSettings`` of a network (``adapt``: its variant adapts), at
    coef 0: the episode sets the coef of each step (its schedule)."""
    return ctrnn_kernels.StepSettings(
        coef=0.0, bias_limit=settings.bias_limit[None], noise_std=settings.noise_std[None],
        adapt=adapt, rule=settings.rule[None], seed=settings.seed[None],
    )  # fmt: skip


@ti.func
def func_network_steps(
    y, bias, weight, rate, inp, settings: ti.template(), step_settings, net_id, step0
):
    """``settings.net_steps`` CTRNN steps (numbered step0 ...) on register values."""
    for k in range(settings.net_steps[None]):
        step = ti.cast(step0 + k, ti.u32)
        y, bias = ctrnn_kernels.func_step(y, bias, weight, rate, inp, step_settings, net_id, step)
    return y, bias


@ti.kernel
def kernel_episode(
    model: ti.template(),
    state: ti.template(),
    params: ti.template(),
    net: ti.template(),
    episode: ti.template(),
    settings: ti.template(),
    n_envs: ti.i32,
    begin: ti.i32,
    t_begin: ti.i32,
    t_end: ti.i32,
):
    """Physics steps t_begin .. t_end-1 of bipeds 0 .. n_envs-1 (see the module docstring).

    With begin = 1 the launch first runs the warm-up and records the initial pose; other
    launches continue from the state left in the fields. Results in ``episode``.
    """
    # One biped per task: the episodes' lengths differ by orders of magnitude, and the few
    # that walk on are often neighbours (a genome's trials), so bigger tasks would leave
    # one thread with all of them (issue 22). Scheduling only: no bit changes.
    ti.loop_config(block_dim=1)
    for i_e in range(n_envs):
        y, bias, weight, rate, inp = ctrnn_kernels.func_load_network(
            net, i_e, settings.dt_net[None]
        )
        step_settings = func_step_settings(settings, episode.adapt[i_e])
        net_id = net.net_id[i_e]
        n_warmup = settings.n_warmup[None]
        net_steps = settings.net_steps[None]
        height_ref = settings.height_ref[None]
        forward = params.plane_tangent1[0]
        sensing = settings.sensing[None]
        gain = episode.coef_gain[i_e]
        if begin != 0:
            coef0, _ = func_coef_at(settings, 0.0)
            step_settings.coef = coef0
            for t in range(n_warmup):
                step = ti.cast(t, ti.u32)
                y, bias = ctrnn_kernels.func_step(
                    y, bias, weight, rate, inp, step_settings, net_id, step
                )
            func_forward_kinematics(model, state, i_e)
            com0 = func_com(model, state, i_e)
            h_point = func_height_point(state, i_e, com0, height_ref)
            episode.height0[i_e], _normal0 = func_ground_separation(params, h_point)
            episode.forward0[i_e] = com0.dot(forward)
            episode.distance[i_e] = 0.0
            for k in range(MAX_KNOTS):
                episode.segment_distance[i_e, k] = 0.0
            episode.ended[i_e] = END_TIME
            episode.steps[i_e] = 0
        h0 = episode.height0[i_e]
        x0 = episode.forward0[i_e]
        distance = episode.distance[i_e]
        ended = episode.ended[i_e]
        n_done = episode.steps[i_e]
        # The body frames are those of the current state here and after every step below
        # (the warm-up and each step compute them for the COM), so the physics step does
        # not compute them again, and the sensors read the COM carried over.
        com = func_com(model, state, i_e)
        for t in range(t_begin, t_end):
            if ended != END_TIME:
                break
            coef, segment = func_coef_at(settings, ti.cast(t, ti.f32))
            if sensing != 0:
                sensed, slope = func_sensors(model, state, params, i_e, com, settings)
                for i_n in ti.static(range(net.n_neurons)):
                    inp[i_n] = 0.0
                    for k in ti.static(range(MAX_SENSORS)):
                        inp[i_n] += episode.sensor_weight[i_e, i_n, k] * sensed[k]
                coef = ti.max(coef + gain * ti.cast(slope, ti.f32), 0.0)
            step_settings.coef = coef
            y, bias = func_network_steps(
                y,
                bias,
                weight,
                rate,
                inp,
                settings,
                step_settings,
                net_id,
                n_warmup + t * net_steps,
            )
            out = ctrnn_kernels.func_sigmoid(y + bias)
            func_joint_command(model, state, i_e, out, settings, episode)
            if ti.static(model.n_base_dofs == 6):
                if t == episode.push_step[i_e]:  # the push: a velocity change of the whole body
                    for k in ti.static(range(3)):
                        state.qvel[i_e, k] += episode.push_dv[i_e][k]
            physics_step(model, state, params, i_e)
            n_done += 1
            if state.errno[i_e] != 0:
                ended = END_ERROR
            else:
                func_forward_kinematics(model, state, i_e)
                com = func_com(model, state, i_e)
                h_point = func_height_point(state, i_e, com, height_ref)
                h, _normal = func_ground_separation(params, h_point)
                if h < settings.height_lo[None] * h0:
                    ended = END_LOW
                elif h > settings.height_hi[None] * h0:
                    ended = END_HIGH
                else:
                    distance = com.dot(forward) - x0
            episode.segment_distance[i_e, segment] = distance
        ctrnn_kernels.func_store_network(net, i_e, y, bias)
        episode.distance[i_e] = distance
        episode.ended[i_e] = ended
        episode.steps[i_e] = n_done
