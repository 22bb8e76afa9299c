"""``cpg replay``: a saved champion re-simulated by the evaluation kernel and recorded.

The champion (``champions.npz``, ``runner.evolution``) is decoded and evaluated
exactly as during the evolution: ``runner.episode.Evaluator`` (the fused
episode kernel) scored by ``runner.evolution.score``, under the run
directory's ``config.toml``. With no parameter changed, the replayed fitness
equals the recorded one bit for bit.

The kernel lets nothing out but the episode's result, so frames come from the
same kernel too: frame ``t`` is the state it leaves after an episode of ``t``
physics steps (every episode restarts from the same initial state, and the
kernel is deterministic), so the recorded motion is the evaluated one, not a
re-implementation. That costs ``T^2 / 2`` physics steps for ``T`` frames: a
few seconds for the paper's 8 s episodes. Frame 0 is the initial pose after
the network's warm-up; frames stop where the episode ended (a fall).

Changed parameters (``--mass-scale``, ``--slope``, ``--seconds``) become
``--set`` overrides of ``physics.mass_scale``, ``physics.slope_deg`` and
``fitness.episode``, checked like any config.
"""

import dataclasses
from pathlib import Path

import numpy as np
import taichi as ti

from runner import saved

REPLAYS = "replays"


class ReplayError(Exception):
    """A champion that cannot be selected or replayed (one line)."""


@dataclasses.dataclass(frozen=True)
class Champion:
    """One saved champion: its run's key (``<strategy>_<replicate:03d>``), the
    recorded fitness (m) and its decoded parameters."""

    key: str
    strategy: str
    replicate: int
    seed: int
    fitness: float
    weight: np.ndarray
    tau: np.ndarray
    bias0: np.ndarray


def _champion(key: str, arrays: dict) -> Champion:
    strategy, _, replicate = key.rpartition("_")
    f = np.asarray(arrays["generation_fitness"], dtype=np.float64)
    return Champion(
        key=key,
        strategy=strategy,
        replicate=int(replicate),
        seed=int(arrays["seed"]),
        fitness=float(np.nanmax(f)),
        weight=np.asarray(arrays["final_weight"]),
        tau=np.asarray(arrays["final_tau"]),
        bias0=np.asarray(arrays["final_bias0"]),
    )


def select(
    run_dir: str | Path, strategy: str | None = None, run: int | None = None, rank: int = 0
) -> Champion:
    """The champion of ``strategy`` (default: the best of all strategies) from
    replicate ``run``, or else the ``rank``-th best run of that strategy (0 = best)."""
    champs = [_champion(k, a) for k, a in saved.champions(run_dir).items()]
    if not champs:
        raise ReplayError(f"{run_dir}: champions.npz holds no champion")
    strategies = sorted({c.strategy for c in champs})
    if strategy is None:
        strategy = max(champs, key=lambda c: c.fitness).strategy
    pool = [c for c in champs if c.strategy == strategy]
    if not pool:
        raise ReplayError(f"no champions of strategy {strategy!r}; saved: {', '.join(strategies)}")
    if run is not None:
        hit = [c for c in pool if c.replicate == run]
        if not hit:
            have = ", ".join(str(c.replicate) for c in pool)
            raise ReplayError(f"no run {run} of strategy {strategy!r}; saved runs: {have}")
        return hit[0]
    order = sorted(pool, key=lambda c: (-c.fitness, c.replicate))
    if not 0 <= rank < len(order):
        raise ReplayError(f"--rank {rank}: strategy {strategy!r} has {len(order)} runs")
    return order[rank]


def replay_config(
    run_dir: str | Path,
    mass_scale: float | None = None,
    slope_deg: float | None = None,
    seconds: float | None = None,
):
    """The run's config with the replay's changes (``runner.config.ConfigError`` if bad)."""
    from runner.schema import load_config

    sets = []
    for key, value in (
        ("physics.mass_scale", mass_scale),
        ("physics.slope_deg", slope_deg),
        ("fitness.episode", seconds),
    ):
        if value is not None:
            sets.append(f"{key}={float(value)!r}")
    path = Path(run_dir) / "config.toml"
    if not path.is_file():
        raise saved.MissingData(f"{path}: missing")
    return load_config(path, sets)


def _evaluator_class():
    from runner.episode import Evaluator

    class FrameEvaluator(Evaluator):
        """The evaluator with a settable episode length (in physics steps)."""

        steps_override: int | None = None

        @property
        def n_steps(self) -> int:
            if self.steps_override is not None:
                return self.steps_override
            return super().n_steps

    return FrameEvaluator


def _args(cfg, champ: Champion) -> tuple:
    from ctrnn.settings import RULE_CODES

    c = cfg.ctrnn
    adapt = np.array([int(champ.strategy == "adaptive")])
    return (
        champ.weight[None] if champ.weight.ndim == 2 else champ.weight,
        champ.tau.reshape(1, -1),
        champ.bias0.reshape(1, -1),
        adapt,
        RULE_CODES[c.adaptation],
        c.coef,
        c.bias_range if c.clip_bias else 0.0,
    )


_EVALUATORS: dict = {}


def make_evaluator(cfg):
    """An evaluator of the evolution's own capacity (``evolution.batch_bipeds``:
    a biped's episode does not depend on its batch). One per ``[physics]`` table
    and capacity is kept for the process, since each new one compiles the kernel
    anew; like ``runner.evolution.Evolution``, it takes this ``cfg``'s episode,
    coupling and fitness settings."""
    key = (cfg.physics, cfg.evolution.batch_bipeds)
    evaluator = _EVALUATORS.get(key)
    if evaluator is None:
        evaluator = _EVALUATORS[key] = _evaluator_class()(cfg, cfg.evolution.batch_bipeds)
    evaluator.cfg = cfg
    evaluator.steps_override = None
    return evaluator


def evaluate(cfg, champ: Champion, evaluator=None) -> tuple[float, dict]:
    """(fitness, the evaluator's result) of one champion, as the evolution scores it."""
    from runner.evolution import score

    evaluator = evaluator or make_evaluator(cfg)
    result = evaluator.evaluate(*_args(cfg, champ))
    fitness, _ = score(result, cfg.fitness.on_termination)
    return float(fitness[0]), result


class _FrameBuffers:
    """Biped 0's state after a launch, copied out by a small kernel (reading whole
    fields of the evolution's capacity once per frame would dominate)."""

    def __init__(self, model, evaluator):
        st = evaluator.state
        nb = model.n_bodies
        self.pos = np.zeros((nb, 3))
        self.rot = np.zeros((nb, 3, 3))
        self.com = np.zeros((nb, 3))
        self.q = np.zeros(st.joint_q.shape[1])
        self.cpos = np.zeros((st.contact_pos.shape[1], 3))
        self.count = np.zeros(1, dtype=np.int32)
        self.y = np.zeros(model.n_joints)
        self.bias = np.zeros(model.n_joints)

    def read(self, evaluator) -> None:
        _kernel_frame(
            evaluator.state, evaluator.net, self.pos, self.rot, self.com, self.q,
            self.cpos, self.count, self.y, self.bias,
        )  # fmt: skip


@ti.kernel
def _kernel_frame(
    state: ti.template(),
    net: ti.template(),
    pos: ti.types.ndarray(),
    rot: ti.types.ndarray(),
    com: ti.types.ndarray(),
    q: ti.types.ndarray(),
    cpos: ti.types.ndarray(),
    count: ti.types.ndarray(),
    y: ti.types.ndarray(),
    bias: ti.types.ndarray(),
):
    """Copy biped 0's body frames, joint angles, contacts and network state."""
    for i_b in range(pos.shape[0]):
        for a in ti.static(range(3)):
            pos[i_b, a] = state.xpos[0, i_b][a]
            com[i_b, a] = state.xcom[0, i_b][a]
            for c in ti.static(range(3)):
                rot[i_b, a, c] = state.xrot[0, i_b][a, c]
    for i_j in range(q.shape[0]):
        q[i_j] = state.joint_q[0, i_j]
    for i_c in range(cpos.shape[0]):
        for a in ti.static(range(3)):
            cpos[i_c, a] = state.contact_pos[0, i_c][a]
    count[0] = state.n_contacts[0]
    for i_n in range(y.shape[0]):
        y[i_n] = net.neuron_y[0, i_n]
        bias[i_n] = net.neuron_bias[0, i_n]


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def frames(cfg, champ: Champion, evaluator):
    """The episode as a ``BipedTrajectory``: frame t is the kernel's state after
    an episode of t steps (t = 0 .. steps run)."""
    from runner.trajectory import BipedTrajectory, mat_to_quat

    model = evaluator.model
    args = _args(cfg, champ)
    mass = model.body_mass
    evaluator.steps_override = None
    n_total = evaluator.n_steps
    out = {k: [] for k in ("pos", "quat", "com", "act", "q", "cpos", "ccount")}
    buf = _FrameBuffers(model, evaluator)
    try:
        for t in range(n_total + 1):
            evaluator.steps_override = t
            result = evaluator.evaluate(*args)
            buf.read(evaluator)
            if int(result["steps"][0]) < t:  # the episode ended before step t
                break
            out["pos"].append(buf.pos.copy())
            out["quat"].append(mat_to_quat(buf.rot))
            out["com"].append((buf.com * mass[:, None]).sum(0) / mass.sum())
            out["act"].append(_sigmoid(buf.y + buf.bias))
            out["q"].append(buf.q[: model.n_joints].copy())
            out["cpos"].append(buf.cpos.copy())
            out["ccount"].append(int(buf.count[0]) if t else 0)
    finally:
        evaluator.steps_override = None
    return BipedTrajectory(
        body_pos=np.array(out["pos"]),
        body_quat=np.array(out["quat"]),
        com=np.array(out["com"]),
        activation=np.array(out["act"]),
        joint_q=np.array(out["q"]),
        contact_pos=np.array(out["cpos"]),
        contact_count=np.array(out["ccount"]),
        dt=float(cfg.physics.dt),
    )


def replay(
    run_dir: str | Path,
    strategy: str | None = None,
    run: int | None = None,
    rank: int = 0,
    mass_scale: float | None = None,
    slope_deg: float | None = None,
    seconds: float | None = None,
    out: str | Path | None = None,
    record_frames: bool = True,
) -> dict:
    """Re-simulate a champion; write ``replays/<name>.rrd`` (or ``out``) and its
    trajectory ``.npz``. Returns what was done (fitness replayed and recorded)."""
    from runner import recording, trajectory
    from runner.rundir import RunDir

    run_dir = Path(run_dir)
    champ = select(run_dir, strategy, run, rank)
    cfg = replay_config(run_dir, mass_scale, slope_deg, seconds)
    changed = any(v is not None for v in (mass_scale, slope_deg, seconds))
    evaluator = make_evaluator(cfg)
    fitness, result = evaluate(cfg, champ, evaluator)
    info = {
        "champion": champ.key,
        "seed": champ.seed,
        "fitness_recorded": champ.fitness,
        "fitness_replayed": fitness,
        "bit_identical": bool(fitness == champ.fitness),
        "changed": changed,
        "steps": int(result["steps"][0]),
        "mass_scale": cfg.physics.mass_scale,
        "slope_deg": cfg.physics.slope_deg,
        "episode_s": cfg.fitness.episode,
        "biped": cfg.physics.biped,
        "coef": cfg.ctrnn.coef,
    }
    if not record_frames:
        return info
    traj = frames(cfg, champ, evaluator)
    name = champ.key + _suffix(mass_scale, slope_deg, seconds)
    rrd = Path(out) if out else run_dir / REPLAYS / f"{name}.rrd"
    same = "" if changed else f", bit-identical: {fitness == champ.fitness}"
    text = (
        f"# {champ.key}\n\nfitness {fitness:.4f} m (recorded during evolution: "
        f"{champ.fitness:.4f} m){same}"
        f"\n\nbiped {cfg.physics.biped}, mass x{cfg.physics.mass_scale:g}, slope "
        f"{cfg.physics.slope_deg:g} deg, {cfg.fitness.episode:g} s, coef {cfg.ctrnn.coef:g}\n"
    )
    recording.write_replay(rrd, evaluator.model, traj, cfg.physics.slope_deg, name, info=text)
    trajectory.save(RunDir(rrd.parent), f"{rrd.stem}.npz", evaluator.model, traj, **info)
    info.update(rrd=str(rrd), npz=str(rrd.with_suffix(".npz")), frames=traj.n_steps)
    return info


def _suffix(mass_scale, slope_deg, seconds) -> str:
    parts = []
    if mass_scale is not None:
        parts.append(f"mass{mass_scale:g}")
    if slope_deg is not None:
        parts.append(f"slope{slope_deg:g}")
    if seconds is not None:
        parts.append(f"{seconds:g}s")
    return "".join(f"-{p}" for p in parts)
