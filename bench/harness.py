"""The physics benchmark's harness: the workload, our solver and MuJoCo behind one
interface (``bench/physics.py`` measures them; ``bench/contact_scenes.py`` uses them)."""

import numpy as np

from bench.mjcf import build_mujoco, standing_qpos

DT = 0.01
SLOPE_DEG = 8.6  # the paper's slope (Fig. 7)
SIZES = (1, 100, 1000, 10000)
QUICK_SIZES = (1, 100, 1000)
THREADS = (1, 2)
BIG_N = 10_000  # from this N on, episodes have --steps-big steps (time budget)
FALLEN_Z = 0.6  # m: a base (hip) below this has fallen (it stands at 1.02 m)
MIN_TIME_S = 0.5  # repeat a measurement until it lasts this long (small N)
TARGETS = {"speedup": 2.0, "cold_compile_s": 30.0, "warm_start_s": 3.0, "rss_gib": 2.0}


# ----------------------------------------------------------------------------- workload


class Workload:
    """Per-biped, per-joint sinusoidal target velocities u = amp sin(2 pi freq t + phase).

    Attributes: freq Hz, phase rad, amp rad/s, each (n_envs, n_joints) float64.
    """

    def __init__(self, model, n_envs: int, seed: int = 0, amp_scale: float = 1.0):
        rng = np.random.Generator(np.random.PCG64(seed))
        shape = (n_envs, model.n_joints)
        self.freq = rng.uniform(0.5, 2.0, shape)
        self.phase = rng.uniform(0.0, 2.0 * np.pi, shape)
        span = (model.joint_limit_hi - model.joint_limit_lo)[None, :]
        self.amp = amp_scale * np.pi * self.freq * span

    def targets(self, n_steps: int, t0: int = 0) -> np.ndarray:
        """(n_envs, n_steps, n_joints) rad/s, float64, C order (MuJoCo's controls)."""
        t = ((t0 + np.arange(n_steps)) * DT)[None, :, None]
        arg = 2.0 * np.pi * self.freq[:, None, :] * t + self.phase[:, None, :]
        return np.ascontiguousarray(self.amp[:, None, :] * np.sin(arg))


# ----------------------------------------------------------------------------- our solver


def _episode_kernel():
    """Our side of the workload as the runner will run it: one launch per episode, the
    targets computed in the kernel before each physics.solver.func_step."""
    import taichi as ti

    from physics.solver import func_step

    @ti.kernel
    def kernel_episode_sine(
        model: ti.template(),
        state: ti.template(),
        params: ti.template(),
        freq: ti.types.ndarray(),
        phase: ti.types.ndarray(),
        amp: ti.types.ndarray(),
        t0: ti.i32,
        n_steps: ti.i32,
    ):
        ti.loop_config(block_dim=1)  # as physics.api.kernel_step and the runner's kernel
        for i_e in range(state.n_envs):
            for t in range(n_steps):
                time = (t0 + t) * params.dt[None]
                for i_j in ti.static(range(model.n_joints)):
                    arg = 2.0 * np.pi * freq[i_e, i_j] * time + phase[i_e, i_j]
                    state.joint_target_vel[i_e, i_j] = amp[i_e, i_j] * ti.sin(arg)
                func_step(model, state, params, i_e)

    return kernel_episode_sine


class Ours:
    """The one adapter between this benchmark and ``physics``'s Python API
    (``physics.api.BipedSim``); an API change is an edit here only."""

    _kernel = None

    def __init__(self, model, n_envs: int, *, slope_deg: float = 0.0, friction: float, dt=DT, **kw):
        from physics.api import BipedSim

        self.model = model
        self.sim = BipedSim(model, n_envs, dt=dt, slope_deg=slope_deg, friction=friction, **kw)

    def reset(self, base_pos, base_quat, joint_q, base_vel=None):
        """Every biped to one pose: base_pos (3,) m, base_quat (4,) wxyz, joint_q rad;
        base_vel (6,) = (linear m/s, angular rad/s), world frame."""
        qvel = None
        if base_vel is not None:
            qvel = np.concatenate([base_vel, np.zeros(self.model.n_joints)])
        self.sim.reset(base_pos, base_quat, joint_q, qvel)

    def run_episode(self, work: Workload, n_steps: int, t0: int = 0):
        """n_steps steps of the sinusoidal workload in one kernel launch."""
        if Ours._kernel is None:
            Ours._kernel = _episode_kernel()
        s = self.sim
        Ours._kernel(s.model, s.state, s.params, work.freq, work.phase, work.amp, t0, n_steps)

    def run(self, targets: np.ndarray, *, probe=None):
        """Step targets.shape[1] times from the host, with motor target velocities
        targets[:, t, :]; probe(t) is called after each step when given."""
        for t in range(targets.shape[1]):
            self.sim.set_motors(np.ascontiguousarray(targets[:, t, :]))
            self.sim.step(1)
            if probe is not None:
                probe(t)

    def base_pos(self) -> np.ndarray:
        """(n_envs, 3) m, the base body's position."""
        return self.sim.base_pose()[0]

    def penetration(self) -> float:
        """Deepest penetration (m, >= 0) of any contact point of any biped now."""
        return float(self.sim.penetration().max())

    def errors(self) -> np.ndarray:
        """(n_envs,) int, 0 where the biped is fine."""
        return self.sim.errno()


def init_taichi(threads: int, cache_dir: str | None = None) -> None:
    import taichi as ti

    from runner.taichi_env import compile_options

    kwargs = dict(arch=ti.cpu, cpu_max_num_threads=threads, offline_cache=True, **compile_options())
    if cache_dir is not None:
        kwargs["offline_cache_file_path"] = cache_dir
    ti.init(log_level=ti.WARN, **kwargs)


# ----------------------------------------------------------------------------- MuJoCo


class MuJoCo:
    """The same workload on MuJoCo via ``mujoco.rollout`` (batched, threaded in C)."""

    def __init__(
        self,
        model,
        *,
        threads: int,
        slope_deg: float = 0.0,
        friction: float,
        integrator: str = "Euler",
    ):
        import mujoco
        from mujoco import rollout

        self.mujoco = mujoco
        self.model = model
        self.mj, self.xml, self.kv = build_mujoco(
            model, dt=DT, slope_deg=slope_deg, friction=friction, integrator=integrator
        )
        self.threads = threads
        # nthread 0 runs on the calling thread: no pool hand-off for the 1-thread case.
        self.pool = rollout.Rollout(nthread=threads if threads > 1 else 0)
        self.datas = [mujoco.MjData(self.mj) for _ in range(max(1, threads))]
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.nstate = mujoco.mj_stateSize(self.mj, self.spec)

    def initial_state(self, n_envs: int, qpos=None, qvel=None) -> np.ndarray:
        d = self.mujoco.MjData(self.mj)
        d.qpos[:] = standing_qpos(self.model) if qpos is None else qpos
        if qvel is not None:
            d.qvel[:] = qvel
        s = np.zeros(self.nstate)
        self.mujoco.mj_getState(self.mj, d, s, self.spec)
        return np.ascontiguousarray(np.tile(s, (n_envs, 1)))

    def run(self, state0: np.ndarray, targets: np.ndarray, *, keep_state: bool = False):
        """Roll out; returns the states (n_envs, n_steps, nstate) when keep_state, else
        None (no per-step output written, as for our solver)."""
        n_envs, n_steps = targets.shape[:2]
        if keep_state:
            state, _ = self.pool.rollout(self.mj, self.datas, state0, targets)
            return state
        self.pool.rollout(
            [self.mj] * n_envs,
            self.datas,
            state0,
            targets,
            nstep=n_steps,
            skip_checks=True,
            state=None,
            sensordata=None,
        )
        return None

    def qpos_of(self, state: np.ndarray) -> np.ndarray:
        return state[..., 1 : 1 + self.mj.nq]  # FULLPHYSICS: time, qpos, qvel, ...

    def close(self):
        self.pool.close()
