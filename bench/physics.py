"""Physics benchmark: our batched Taichi solver against MuJoCo on the same biped workload.

    python bench/physics.py            # N in {1, 100, 1000, 10000}, 1 and 2 threads
    python bench/physics.py --quick    # N in {1, 100, 1000}, 200 steps, fewer repeats

Workload: N simple bipeds (Table 1) start standing on flat ground and are driven for
``--steps`` steps of dt = 0.01 s by sinusoidal target joint velocities, each biped and
joint with its own frequency (0.5-2 Hz) and phase from a seeded PCG64 generator, and an
amplitude pi f (hi - lo) whose integral sweeps the joint's whole range: they fall and
kick on the ground. MuJoCo runs the MJCF of ``bench/mjcf.py`` through
``mujoco.rollout`` (its C thread pool, controls given up front) with the same thread
count; ours runs in a process whose Taichi pool has that many threads. Each
measurement alternates the two engines and keeps the best of the repeats, since the
machine is shared. Everything our side needs from ``physics`` is in ``Ours``.

Also measured, each in a fresh subprocess: the cold compile time of our step kernel
(empty offline cache in a temp dir), the warm start (same cache, process start to first
step done), peak RSS at N = 10,000, and contact quality on both engines (penetration of
a biped dropped from 0.5 m that falls over; resting penetration and creep of a box
standing 5 s on the flat and on the 8.6 degree slope).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench.mjcf import build_mujoco, standing_qpos  # noqa: E402
from physics.model import axis_angle_quat, build_model  # noqa: E402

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

    def __init__(self, model, n_envs: int, *, slope_deg: float = 0.0, friction: float, **kw):
        from physics.api import BipedSim

        self.model = model
        self.sim = BipedSim(model, n_envs, dt=DT, slope_deg=slope_deg, friction=friction, **kw)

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

    kwargs = dict(arch=ti.cpu, cpu_max_num_threads=threads, offline_cache=True)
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


# ----------------------------------------------------------------------------- workers


def _timed(fn, min_time: float) -> float:
    """Seconds per call of fn(), repeating until min_time has passed."""
    calls, t0 = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= min_time:
            return elapsed / calls


def worker_throughput(args) -> dict:
    """Biped-steps/s of the engines for each N, with this process's thread count.

    Engines: "ours" (the episode kernel: one launch, targets computed in the kernel),
    "ours-host" (BipedSim.set_motors + step(1) from Python each step), "mujoco".
    """
    model = build_model("simple")
    engines = args.engines.split(",")
    if any(e.startswith("ours") for e in engines):
        init_taichi(args.threads)
    mj = None
    if "mujoco" in engines:
        mj = MuJoCo(model, threads=args.threads, friction=args.friction, integrator=args.integrator)
    rows = []
    for n_envs in args.sizes:
        n_steps = args.steps if n_envs < BIG_N else args.steps_big
        work = Workload(model, n_envs, seed=args.seed, amp_scale=args.amp_scale)
        targets = work.targets(n_steps) if ("mujoco" in engines or "ours-host" in engines) else None
        biped_steps = n_envs * n_steps
        big = n_envs >= BIG_N
        reps, min_time = (1, 0.0) if big else (args.reps, MIN_TIME_S)
        runs = {}
        if mj is not None:
            state0 = mj.initial_state(n_envs)
            mj.run(state0[:1], targets[:1, :2])  # first call outside the timing
            runs["mujoco"] = lambda state0=state0, targets=targets: mj.run(state0, targets)
        ours = None
        if any(e.startswith("ours") for e in engines):
            ours = Ours(model, n_envs, friction=args.friction)
            pose = model.standing_pose()
            ours.reset(*pose)
            ours.run_episode(work, 2)  # compile outside the timing
            if "ours-host" in engines:
                ours.run(targets[:, :2])

            def run_ours(ours=ours, pose=pose, work=work, n_steps=n_steps):
                ours.reset(*pose)
                ours.run_episode(work, n_steps)

            def run_host(ours=ours, pose=pose, targets=targets):
                ours.reset(*pose)
                ours.run(targets)

            runs["ours"], runs["ours-host"] = run_ours, run_host
        best = {e: np.inf for e in engines}
        for _ in range(reps):
            for e in engines:  # alternate, so both see the same load
                best[e] = min(best[e], _timed(runs[e], min_time))
        row = dict(n_envs=n_envs, threads=args.threads, steps=n_steps, reps=reps)
        for e in engines:
            row[f"{e}_steps_per_s"] = biped_steps / best[e]
        row["loadavg_1min"] = os.getloadavg()[0]
        if ours is not None:
            row.update(_ours_health(ours, model, work, n_steps))
            del ours
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    if mj is not None:
        mj.close()
    return {"rows": rows}


def _ours_health(ours, model, work, n_steps: int, chunk: int = 10) -> dict:
    """Replays the episode in chunks to see which bipeds stopped with an error code.

    Our solver freezes a biped whose state blows up (errno != 0) and skips it from then
    on, so a biped-step after its error costs almost nothing: the throughput only
    compares like with like when live_fraction (biped-steps before any error, over all
    biped-steps) is near 1.
    """
    ours.reset(*model.standing_pose())
    n_envs = work.freq.shape[0]
    first = np.full(n_envs, n_steps)
    for t0 in range(0, n_steps, chunk):
        ours.run_episode(work, min(chunk, n_steps - t0), t0=t0)
        err = ours.errors()
        first[(err != 0) & (first == n_steps)] = t0
    err = ours.errors()
    codes, counts = np.unique(err[err != 0], return_counts=True)
    return {
        "ours_errors": int((err != 0).sum()),
        "ours_errno_counts": {int(c): int(k) for c, k in zip(codes, counts, strict=True)},
        "ours_first_error_step_median": float(np.median(first[err != 0])) if codes.size else None,
        "ours_live_fraction": float(first.sum() / (n_envs * n_steps)),
        "ours_fallen": float((ours.base_pos()[:, 2] < FALLEN_Z).mean()),
    }


def worker_workload_check(args) -> dict:
    """How the workload plays out on MuJoCo (final base heights), for the report."""
    model = build_model("simple")
    mj = MuJoCo(model, threads=1, friction=args.friction, integrator=args.integrator)
    targets = Workload(model, 100, seed=args.seed, amp_scale=args.amp_scale).targets(args.steps)
    state = mj.run(mj.initial_state(100), targets, keep_state=True)
    z = mj.qpos_of(state)[:, :, 2]
    return {
        "mujoco_fallen": float((z[:, -1] < FALLEN_Z).mean()),
        "mujoco_min_base_z": float(z.min()),
        "mujoco_nonfinite": int((~np.isfinite(state)).any(axis=(1, 2)).sum()),
        # MuJoCo resets an unstable simulation (its time restarts): count those episodes.
        "mujoco_resets": int((np.diff(state[:, :, 0], axis=1) < 0).any(axis=1).sum()),
    }


def worker_startup(args) -> dict:
    """Timings from this process's start to the first step done (see main)."""
    t0 = time.perf_counter()
    init_taichi(args.threads, cache_dir=args.cache_dir)
    t_init = time.perf_counter()
    model = build_model("simple")
    ours = Ours(model, 1, friction=args.friction)
    ours.reset(*model.standing_pose())
    t_built = time.perf_counter()
    targets = Workload(model, 1).targets(2)
    ours.run(targets[:, :1])  # the solver's own step kernel, BipedSim.step
    t_first = time.perf_counter()
    print("FIRST_STEP_DONE", flush=True)
    ours.run(targets[:, 1:2])
    t_second = time.perf_counter()
    return {
        "init_s": t_init - t0,
        "build_s": t_built - t_init,
        "first_step_s": t_first - t_built,
        "second_step_s": t_second - t_first,
    }


def _vm_hwm_gib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 2**20
    raise RuntimeError("no VmHWM in /proc/self/status")


def worker_rss(args) -> dict:
    """Peak RSS of a process that runs the workload at N = args.sizes[0]."""
    n_envs = args.sizes[0]
    model = build_model("simple")
    n_steps = args.steps if n_envs < BIG_N else args.steps_big
    out = {"n_envs": n_envs, "steps": n_steps}
    if args.engines == "ours":
        init_taichi(args.threads)
        out["after_init_gib"] = _vm_hwm_gib()
        ours = Ours(model, n_envs, friction=args.friction)
        ours.reset(*model.standing_pose())
        ours.run_episode(Workload(model, n_envs, seed=args.seed, amp_scale=args.amp_scale), n_steps)
    else:
        mj = MuJoCo(model, threads=args.threads, friction=args.friction)
        out["after_init_gib"] = _vm_hwm_gib()
        targets = Workload(model, n_envs, seed=args.seed, amp_scale=args.amp_scale).targets(n_steps)
        out["controls_gib"] = targets.nbytes / 2**30
        mj.run(mj.initial_state(n_envs), targets)
    out["peak_gib"] = _vm_hwm_gib()
    return out


# Contact quality: both engines on the same three scenes, N = 1, step by step.


def _mj_penetration(mujoco, d) -> float:
    depth = [-d.contact[i].dist for i in range(d.ncon)]
    return max([0.0, *depth])


def _mj_scene(model, slope_deg, friction, qpos, qvel, n_steps, integrator="Euler"):
    import mujoco

    mjm, _, _ = build_mujoco(
        model, dt=DT, slope_deg=slope_deg, friction=friction, integrator=integrator
    )
    d = mujoco.MjData(mjm)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    mujoco.mj_forward(mjm, d)
    pen, base = [], []
    for _ in range(n_steps):
        d.ctrl[:] = 0.0
        mujoco.mj_step(mjm, d)
        # mj_step leaves the contacts of the state before the step: detect them at the
        # new state, as ours measures it (mj_forward changes no state variable).
        mujoco.mj_forward(mjm, d)
        pen.append(_mj_penetration(mujoco, d))
        base.append(d.qpos[:3].copy())
    return np.array(pen), np.array(base)


def _ours_scene(model, slope_deg, friction, pose, base_vel, n_steps, **kw):
    ours = Ours(model, 1, slope_deg=slope_deg, friction=friction, **kw)
    ours.reset(*pose, base_vel=base_vel)
    pen, base, errno = [], [], []

    def probe(_t):
        pen.append(ours.penetration())
        base.append(ours.base_pos()[0].copy())
        errno.append(int(ours.errors()[0]))

    ours.run(np.zeros((1, n_steps, model.n_joints)), probe=probe)
    errno = np.array(errno)
    first_err = int(np.argmax(errno != 0)) if errno.any() else None
    return np.array(pen), np.array(base), int(errno[-1]), first_err


def _scenes(friction: float):
    """(name, model, slope_deg, pose, base_vel (world lin, world ang), n_steps)."""
    biped = build_model("simple")
    base_pos, base_quat, q = biped.standing_pose()
    drop = (base_pos + np.array([0.0, 0.0, 0.5]), base_quat, q)
    tip = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0])  # 1 rad/s pitch: it falls over
    box = build_model("box")
    # The box starts flat on the plane (rotated by the slope), touching it.
    s = np.deg2rad(SLOPE_DEG)
    normal = np.array([-np.sin(s), 0.0, np.cos(s)])
    half_h = box.geom_size[0][2]
    on_slope = (normal * half_h, axis_angle_quat((0.0, 1.0, 0.0), -s), np.zeros(0))
    return [
        ("biped dropped 0.5 m, falls over", biped, 0.0, drop, tip, 500),
        ("box resting 5 s, flat", box, 0.0, box.standing_pose(0.0), np.zeros(6), 500),
        (
            "box resting 5 s, 8.6 deg slope",
            box,
            SLOPE_DEG,
            on_slope,
            np.zeros(6),
            500,
        ),
    ]


def _summary(pen, base, slope_deg):
    tangent = np.array([np.cos(np.deg2rad(slope_deg)), 0.0, np.sin(np.deg2rad(slope_deg))])
    last = slice(len(pen) - 100, None)  # the last second
    return {
        "max_penetration_mm": 1e3 * float(pen.max()),
        "resting_penetration_mm": 1e3 * float(pen[last].mean()),
        # after the first second, so that settling is not counted as creep
        "creep_mm": 1e3 * float(abs((base[-1] - base[99]) @ tangent)),
        "drift_last_s_mm": 1e3 * float(np.linalg.norm(base[-1] - base[-101])),
    }


def worker_contact(args) -> dict:
    engines = args.engines.split(",")
    if "ours" in engines:
        init_taichi(1)
    out = []
    for name, model, slope, pose, vel, n_steps in _scenes(args.friction):
        row = {"scene": name}
        if "mujoco" in engines:
            qpos = np.concatenate([pose[0], pose[1], pose[2]])
            # MuJoCo's free joint: linear velocity in world, angular in the body frame
            # (the bodies start unrotated, so the two frames agree here).
            qvel = np.concatenate([vel, np.zeros(model.n_joints)])
            pen, base = _mj_scene(model, slope, args.friction, qpos, qvel, n_steps)
            row["mujoco"] = _summary(pen, base, slope)
        if "ours" in engines:
            pen, base, err, at = _ours_scene(model, slope, args.friction, pose, vel, n_steps)
            row["ours"] = dict(_summary(pen, base, slope), errno=err, error_step=at)
            if err != 0:
                # A biped with an error code is frozen: measure again with more room
                # (the error is reported with the row).
                pen, base, err2, at2 = _ours_scene(
                    model, slope, args.friction, pose, vel, n_steps, max_contacts=256
                )
                row["ours_256_contacts"] = dict(
                    _summary(pen, base, slope), errno=err2, error_step=at2
                )
        out.append(row)
    return {"rows": out}


WORKERS = {
    "throughput": worker_throughput,
    "check": worker_workload_check,
    "startup": worker_startup,
    "rss": worker_rss,
    "contact": worker_contact,
}


# ----------------------------------------------------------------------------- driver


def _worker_cmd(name: str, args, **over) -> list[str]:
    opts = dict(
        threads=args.threads_list[0],
        sizes=",".join(map(str, args.sizes)),
        steps=args.steps,
        steps_big=args.steps_big,
        reps=args.reps,
        seed=args.seed,
        friction=args.friction,
        engines=args.engines,
        integrator=args.integrator,
        amp_scale=args.amp_scale,
    )
    opts.update(over)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", name]
    for k, v in opts.items():
        if v is not None:
            cmd += [f"--{k.replace('_', '-')}", str(v)]
    return cmd


def _run_worker(name: str, args, **over) -> dict:
    cmd = _worker_cmd(name, args, **over)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode == 0:
        return json.loads(proc.stdout.strip().splitlines()[-1])
    sys.stderr.write(proc.stderr[-4000:])
    # Keep the rows a worker finished before it failed (it prints each to stderr).
    rows = []
    for line in proc.stderr.splitlines():
        if line.startswith('{"n_envs"'):
            rows.append(json.loads(line))
    last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else "failed"
    return {"error": last, "rows": rows}


def _startup(args, cache_dir: str) -> dict:
    """Wall time from spawning the process to its first step done, plus its breakdown."""
    cmd = _worker_cmd("startup", args, threads=2, cache_dir=cache_dir)
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT
    )
    first = None
    lines = []
    for line in proc.stdout:
        if line.startswith("FIRST_STEP_DONE") and first is None:
            first = time.perf_counter() - t0
        lines.append(line)
    err = proc.stderr.read()
    if proc.wait() != 0:
        return {"error": err.strip().splitlines()[-1] if err else "failed"}
    out = json.loads(lines[-1])
    out["to_first_step_s"] = first
    out["compile_s"] = out["first_step_s"] - out["second_step_s"]
    return out


def _fmt(x, spec=".0f"):
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def _get(d: dict, *keys):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def report(results: dict) -> str:
    """The results as Markdown (the tables of bench/RESULTS.md)."""
    host = "ours-host_steps_per_s"
    has_host = any(host in r for r in results["throughput"])
    head = (
        "| N | threads | steps | ours (biped-steps/s) | MuJoCo (biped-steps/s) | ours / MuJoCo "
        "| ours x live fraction |"
    )
    rule = "|---:|---:|---:|---:|---:|---:|---:|"
    if has_host:
        head += " ours, host loop | host / MuJoCo |"
        rule += "---:|---:|"
    lines = [head + " load (1 min) |", rule + "---:|"]
    for row in results["throughput"]:
        o, m = row.get("ours_steps_per_s"), row.get("mujoco_steps_per_s")
        cells = [str(row["n_envs"]), str(row["threads"]), str(row["steps"]), _fmt(o), _fmt(m)]
        cells.append(_fmt(o / m if o and m else None, ".2f"))
        live = row.get("ours_live_fraction")
        cells.append(_fmt(o * live if o and live is not None else None))
        if has_host:
            h = row.get(host)
            cells += [_fmt(h), _fmt(h / m if h and m else None, ".2f")]
        cells.append(_fmt(row.get("loadavg_1min"), ".1f"))
        lines.append("| " + " | ".join(cells) + " |")
    if results["throughput"]:
        lines.append("")
        lines.append("Best of the repeats (one repeat at N >= 10,000).")
        health = [r for r in results["throughput"] if "ours_errors" in r]
        if health:
            lines += [
                "",
                "| N | threads | ours: bipeds with errno != 0 | errno counts | median first "
                "error step | live fraction of biped-steps | fallen |",
                "|---:|---:|---:|---|---:|---:|---:|",
            ]
            for r in health:
                lines.append(
                    f"| {r['n_envs']} | {r['threads']} | {r['ours_errors']} | "
                    f"{r['ours_errno_counts']} | {_fmt(r['ours_first_error_step_median'])} | "
                    f"{r['ours_live_fraction']:.3f} | {r['ours_fallen']:.2f} |"
                )
    if "check" in results:
        lines.append(f"MuJoCo workload check (N = 100): {json.dumps(results['check'])}")
    lines.append("")
    for k, label in (("cold", "cold start (empty cache)"), ("warm", "warm start (same cache)")):
        r = results.get(k)
        if r is None:
            continue
        if "error" in r:
            lines.append(f"- {label}: failed: {r['error']}")
            continue
        lines.append(
            f"- {label}: process start to first step done {_fmt(r['to_first_step_s'], '.1f')} s "
            f"(ti.init {_fmt(r['init_s'], '.1f')} s, BipedSim {_fmt(r['build_s'], '.1f')} s, "
            f"first step {_fmt(r['first_step_s'], '.2f')} s, second "
            f"{_fmt(r['second_step_s'], '.4f')} s; step-kernel compile "
            f"{_fmt(r['compile_s'], '.1f')} s)"
        )
    for k, label in (("rss_ours", "ours"), ("rss_mujoco", "MuJoCo")):
        r = results.get(k)
        if r is None:
            continue
        if "error" in r:
            lines.append(f"- peak RSS, {label}: failed: {r['error']}")
            continue
        extra = f", of which controls {r['controls_gib']:.2f} GiB" if "controls_gib" in r else ""
        lines.append(
            f"- peak RSS, {label}, N = {r['n_envs']}, {r['steps']} steps: "
            f"{r['peak_gib']:.2f} GiB (after init {r['after_init_gib']:.2f} GiB{extra})"
        )
    rows = _get(results, "contact", "rows") or []
    if rows:
        lines += [
            "",
            "| scene | engine | max penetration (mm) | resting penetration, last 1 s (mm) "
            "| creep along the ground, 1-5 s (mm) | drift in the last 1 s (mm) |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for row in rows:
            engines = (
                ("ours", "ours"),
                ("ours_256_contacts", "ours, max_contacts 256"),
                ("mujoco", "MuJoCo"),
            )
            for e, label in engines:
                c = row.get(e)
                if c is None:
                    continue
                if c.get("errno"):
                    label += f" (errno {c['errno']} from step {c['error_step']})"
                lines.append(
                    f"| {row['scene']} | {label} | {_fmt(c['max_penetration_mm'], '.2f')} | "
                    f"{_fmt(c['resting_penetration_mm'], '.3f')} | {_fmt(c['creep_mm'], '.3f')} | "
                    f"{_fmt(c['drift_last_s_mm'], '.3f')} |"
                )
    if "contact" in results and "error" in results["contact"]:
        lines.append(f"contact: failed: {results['contact']['error']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="N up to 1000, 200 steps, 2 repeats")
    p.add_argument("--steps", type=int, default=None, help="steps per episode (default 800)")
    p.add_argument("--steps-big", type=int, default=None, help=f"steps per episode at N >= {BIG_N}")
    p.add_argument("--sizes", type=str, default=None, help="comma-separated N")
    p.add_argument("--threads", type=str, default=None, help="comma-separated thread counts")
    p.add_argument("--reps", type=int, default=None, help="repeats per measurement (best kept)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--amp-scale", type=float, default=1.0, help="scales the target velocities")
    p.add_argument("--friction", type=float, default=None, help="default: our solver's")
    p.add_argument("--engines", type=str, default="ours,mujoco")
    p.add_argument("--integrator", type=str, default="Euler", help="MuJoCo's: Euler|implicitfast")
    p.add_argument("--only", type=str, default="throughput,check,startup,rss,contact")
    p.add_argument("--json", type=str, default=None, help="also write the results here")
    p.add_argument("--worker", type=str, default=None, help=argparse.SUPPRESS)
    p.add_argument("--cache-dir", type=str, default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    args.steps = args.steps or (200 if args.quick else 800)
    args.steps_big = args.steps_big or args.steps
    args.reps = args.reps or (2 if args.quick else 3)
    sizes = args.sizes or ",".join(map(str, QUICK_SIZES if args.quick else SIZES))
    args.sizes = [int(s) for s in sizes.split(",")]
    args.threads_list = [int(t) for t in (args.threads or "1,2").split(",")]
    if args.friction is None:
        args.friction = default_friction()
    if args.worker:
        args.threads = args.threads_list[0]
        print(json.dumps(WORKERS[args.worker](args)))
        return 0

    only = args.only.split(",")
    results: dict = {"argv": sys.argv, "throughput": []}
    if "throughput" in only:
        for threads in args.threads_list:
            out = _run_worker("throughput", args, threads=threads)
            results["throughput"] += out.get("rows", [])
            if "error" in out:
                print(f"throughput, {threads} threads: {out['error']}", file=sys.stderr)
    if "check" in only and "mujoco" in args.engines:
        results["check"] = _run_worker("check", args)
    if "startup" in only and "ours" in args.engines:
        with tempfile.TemporaryDirectory(prefix="bench-ti-cache-") as cache:
            results["cold"] = _startup(args, cache)
            results["warm"] = _startup(args, cache)
    n = str(max(args.sizes))
    if "rss" in only and "ours" in args.engines:
        results["rss_ours"] = _run_worker("rss", args, threads=2, engines="ours", sizes=n)
    if "rss-mujoco" in only:  # a whole N = 10,000 rollout again: not in the default set
        results["rss_mujoco"] = _run_worker("rss", args, threads=2, engines="mujoco", sizes=n)
    if "contact" in only:
        results["contact"] = _run_worker("contact", args)
    print(report(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    return 0


def default_friction() -> float:
    """Our solver's default friction coefficient (the paper's "maximum friction")."""
    from physics.api import FRICTION_MAX

    return FRICTION_MAX


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore::DeprecationWarning")
    sys.exit(main())
