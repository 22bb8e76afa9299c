"""A champion's episode frame by frame, from the evaluation kernel itself, and its gait.

The episode kernel lets nothing out but the episode's result, so frames come from the same
kernel: the evaluator advances one physics step per launch, and after each a small kernel
(``_kernel_frame``) copies the first bipeds' state out. The recorded motion is therefore the
evaluated one, not a re-implementation, at O(T) steps for T frames. Frame 0 is the initial
pose after the network's warm-up; a biped's frames stop where its episode ended (a fall).

The frames give the champions' gaits (``gait_of``: walker, shuffler, lunger or faller,
``runner.measure.gait``), the held-out robustness replays (``runner.measure.robustness``)
and ``cpg replay``'s recordings (``runner.see.replay``).
"""

import numpy as np
import taichi as ti

from ctrnn.api import sigmoid
from physics.ground import Stairs
from runner.evolution.champions import Champion, episode_args
from runner.evolution.episode import END_NAMES, END_TIME
from runner.measure import gait
from runner.measure.trajectory import BipedTrajectory, mat_to_quat


class _FrameBuffers:
    """The first ``n`` bipeds' state after a launch, copied out by a small kernel (reading
    whole fields of the evolution's capacity once per frame would dominate)."""

    def __init__(self, model, evaluator, n: int):
        st = evaluator.state
        nb = model.n_bodies
        self.pos = np.zeros((n, nb, 3))
        self.rot = np.zeros((n, nb, 3, 3))
        self.com = np.zeros((n, nb, 3))
        self.q = np.zeros((n, st.joint_q.shape[1]))
        self.cpos = np.zeros((n, st.contact_pos.shape[1], 3))
        self.count = np.zeros(n, dtype=np.int32)
        self.y = np.zeros((n, model.n_joints))
        self.bias = np.zeros((n, model.n_joints))
        self.ended = np.zeros(n, dtype=np.int32)
        self.steps = np.zeros(n, dtype=np.int32)

    def read(self, evaluator) -> None:
        _kernel_frame(
            evaluator.state, evaluator.net, evaluator.episode, self.pos, self.rot, self.com,
            self.q, self.cpos, self.count, self.y, self.bias, self.ended, self.steps,
        )  # fmt: skip


@ti.kernel
def _kernel_frame(
    state: ti.template(),
    net: ti.template(),
    episode: ti.template(),
    pos: ti.types.ndarray(),
    rot: ti.types.ndarray(),
    com: ti.types.ndarray(),
    q: ti.types.ndarray(),
    cpos: ti.types.ndarray(),
    count: ti.types.ndarray(),
    y: ti.types.ndarray(),
    bias: ti.types.ndarray(),
    ended: ti.types.ndarray(),
    steps: ti.types.ndarray(),
):
    """Copy bipeds 0 .. n-1's body frames, joint angles, contacts, network state and
    episode status."""
    for i_e in range(pos.shape[0]):
        for i_b in range(pos.shape[1]):
            for a in ti.static(range(3)):
                pos[i_e, i_b, a] = state.xpos[i_e, i_b][a]
                com[i_e, i_b, a] = state.xcom[i_e, i_b][a]
                for c in ti.static(range(3)):
                    rot[i_e, i_b, a, c] = state.xrot[i_e, i_b][a, c]
        for i_j in range(q.shape[1]):
            q[i_e, i_j] = state.joint_q[i_e, i_j]
        for i_c in range(cpos.shape[1]):
            for a in ti.static(range(3)):
                cpos[i_e, i_c, a] = state.contact_pos[i_e, i_c][a]
        count[i_e] = state.n_contacts[i_e]
        for i_n in range(y.shape[1]):
            y[i_e, i_n] = net.neuron_y[i_e, i_n]
            bias[i_e, i_n] = net.neuron_bias[i_e, i_n]
        ended[i_e] = episode.ended[i_e]
        steps[i_e] = episode.steps[i_e]


def frames(cfg, champ: Champion, evaluator) -> BipedTrajectory:
    """The episode as a ``BipedTrajectory``: frame t is the kernel's state after t physics
    steps (t = 0 .. steps run), read between launches of one step each (O(T))."""
    return batch_frames(cfg, episode_args(cfg, champ, evaluator), evaluator)[0]


def frames_under(cfg, champ: Champion, evaluator, draws) -> list[BipedTrajectory]:
    """The champion's episodes under ``draws`` (``runner.evolution.trials.Draws``, one row
    per replay, at most the evaluator's capacity), side by side: one trajectory each."""
    n = len(draws)
    args = episode_args(cfg, champ, evaluator)
    batch = [None if a is None else np.repeat(a, n, axis=0) for a in args]
    return batch_frames(cfg, batch, evaluator, draws)


def batch_frames(cfg, args, evaluator, draws=None) -> list[BipedTrajectory]:
    """The episodes of a batch (``Evaluator.start`` arguments, at most its capacity) as
    ``BipedTrajectory``s, one per biped, each ending where its episode ended."""
    model = evaluator.model
    n = len(args[0])
    mass = model.body_mass[None, :] * (1.0 if draws is None else draws.mass_scale)
    keys = ("pos", "rot", "com", "y", "bias", "q", "cpos", "count")
    rec = {k: [] for k in keys}
    length = np.zeros(n, dtype=int)  # frames of each biped
    buf = _FrameBuffers(model, evaluator, n)
    evaluator.start(*args, draws=draws)
    evaluator.advance(0, 0, begin=True)  # the warm-up: frame 0
    live = np.ones(n, dtype=bool)
    for t in range(evaluator.n_steps + 1):
        if t:
            evaluator.advance(t - 1, t, begin=False)
        buf.read(evaluator)
        if t:  # a biped whose episode ended before step t has no frame t
            live &= (buf.ended == END_TIME) | (buf.steps >= t)
        if not live.any():
            break
        length += live
        for k in keys:
            rec[k].append(getattr(buf, k).copy())
    a = {k: np.stack(v, axis=1) for k, v in rec.items()}  # [n, T, ...]
    a["count"][:, 0] = 0  # frame 0: before the first step's contacts
    # Rows past a frame's contact count hold what earlier episodes left in the field: NaN,
    # so that a trajectory (and its saved .npz) depends on its episode alone.
    a["cpos"][np.arange(a["cpos"].shape[2])[None, None, :] >= a["count"][:, :, None]] = np.nan
    com = (a["com"] * mass[:, None, :, None]).sum(2) / mass.sum(1)[:, None, None]
    return [
        BipedTrajectory(
            body_pos=a["pos"][i, :m],
            body_quat=mat_to_quat(a["rot"][i, :m]),
            com=com[i, :m],
            activation=sigmoid(a["y"][i, :m] + a["bias"][i, :m]),
            joint_q=a["q"][i, :m, : model.n_joints],
            contact_pos=a["cpos"][i, :m],
            contact_count=a["count"][i, :m].astype(int),
            dt=float(cfg.physics.dt),
        )
        for i, m in enumerate(length)
    ]


def gait_of(cfg, champ: Champion, evaluator, ended: int | None = None, traj=None) -> dict:
    """The champion's gait (``runner.measure.gait.measure``) and its class, from its replayed
    frames (``traj``, or re-simulated); on stairs also ``steps_climbed``, the risers both
    ankles have passed at the episode's end (``physics.ground.Stairs.steps_under``)."""
    if traj is None:
        traj = frames(cfg, champ, evaluator)
    if ended is None:
        ended = int(evaluator.episode.ended[0])
    a = cfg.analysis
    out = gait.measure(
        traj,
        evaluator.model,
        dt=cfg.physics.dt,
        slope_deg=cfg.physics.ground_profile.slope_at(0.0),
        in_band_whole=ended == END_TIME,
    )
    out["ended"] = END_NAMES[ended]
    ground = cfg.physics.ground_profile
    if isinstance(ground, Stairs):
        ankles_x = gait.foot_forward(traj, evaluator.model, np.array([1.0, 0.0, 0.0]))[-1]
        out["steps_climbed"] = int(ground.steps_under(ankles_x.min()))
    out["gait_class"] = gait.classify(
        out,
        walker_distance=a.walker_distance,
        walker_steps=a.walker_steps,
        lunge_distance=a.lunge_distance,
    )
    return out
