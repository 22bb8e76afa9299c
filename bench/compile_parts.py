"""Where the step kernel's compile and run time go: one kernel per stage of
``physics.solver.func_step``, for the simple biped.

Compile: a row is a stage and its cold compile (the first launch less the second). The
stages sum to about the whole step's compile (its own row), since the step inlines each
once. One process, 1 thread, the offline cache off, the options ``cpg`` compiles with
(``runner.taichi_env.compile_options``).

Run time (issue 22's profile per stage): ``--n`` bipeds, after ``--warm`` fused steps of
the throughput workload (``bench/harness.py``), are stepped ``--steps`` times stage by
stage, each stage its own kernel launch between two ``ti.sync``; then the same steps by
the fused step kernel. Twice: flailing (the workload) and standing (motors holding zero
rate). The empty launch is the overhead in each stage's figure.

    python bench/compile_parts.py [--n 1000] [--no-compile]

Results: bench/RESULTS.md ("Compile", "Where the step's run time goes").
"""

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if sys.path and Path(sys.path[0]).resolve() == ROOT / "bench":
    sys.path[0] = str(ROOT)  # bench/physics.py must not shadow the physics package


def _kernels(ti):
    from physics import contacts, dynamics, kinematics, solver

    def make(body):
        @ti.kernel
        def k(model: ti.template(), state: ti.template(), params: ti.template()):
            for i_e in range(state.n_envs):
                body(model, state, params, i_e)

        return k

    @ti.func
    def forward_kinematics(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        kinematics.func_forward_kinematics(model, state, i_e)

    @ti.func
    def body_twists(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        kinematics.func_body_twists(model, state, i_e)

    @ti.func
    def mass_matrix(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        dynamics.func_mass_matrix(model, state, i_e)

    @ti.func
    def bias_forces(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        dynamics.func_bias_forces(model, state, i_e, params.gravity[None])

    @ti.func
    def integrate(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        v = ti.Vector.zero(kinematics.F, model.n_dofs)
        for k in ti.static(range(model.n_dofs)):
            v[k] = state.qvel[i_e, k]
        solver.func_integrate(model, state, params, i_e, v)

    @ti.func
    def solve_constraints(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
        v = solver.func_solve_constraints(model, state, params, i_e)
        for k in ti.static(range(model.n_dofs)):  # for the integrate stage, as func_step
            state.qvel[i_e, k] = v[k]

    stages = {
        "forward_kinematics": forward_kinematics,
        "body_twists": body_twists,
        "contacts": contacts.func_contacts,
        "mass_matrix": mass_matrix,
        "bias_forces": bias_forces,
        "solve_constraints": solve_constraints,
        "integrate": integrate,
        "whole step": solver.func_step,
    }
    return {name: make(f) for name, f in stages.items()}


def _profile(ti, kernels, model, n: int, warm: int, steps: int, standing: bool, sweeps) -> dict:
    """Seconds per launch of each stage kernel (ti.sync around each), stepping ``steps``
    times stage by stage after ``warm`` fused steps of the throughput workload (or, with
    ``standing``, motors holding zero rate from the standing pose); then the same steps
    by the fused step kernel from the same start, also with the profiled steps at each
    PGS sweep count of ``sweeps``. And the launch of an empty kernel."""
    from bench.harness import Ours, Workload
    from physics.api import FRICTION_MAX
    from physics.settings import DEFAULT_ITERATIONS
    from physics.solver import MODE_HOLD

    ours = Ours(model, n, friction=FRICTION_MAX)
    work = Workload(model, n, seed=0, amp_scale=0.0 if standing else 1.0)
    stages = [k for k in kernels if k != "whole step"]
    sim = ours.sim

    @ti.kernel
    def empty(model: ti.template(), state: ti.template(), params: ti.template()):
        for i_e in range(state.n_envs):
            state.joint_torque[i_e, 0] += 0.0

    launched = {**kernels, "empty launch": empty}

    def start():
        ours.reset(*model.standing_pose())
        ours.run_episode(work, warm)  # the fused step, whose compile is not measured here

    census = {"contacts": 0.0, "saturated": 0.0}

    def timed(kernel_names) -> dict:
        spent = dict.fromkeys(kernel_names, 0.0)
        census.update(contacts=0.0, saturated=0.0)
        for t in range(steps):
            sim.set_motors(work.targets(1, t0=warm + t)[:, 0, :])
            for name in kernel_names:
                ti.sync()
                t0 = time.perf_counter()
                launched[name](sim.model, sim.state, sim.params)
                ti.sync()
                spent[name] += time.perf_counter() - t0
            # after the step: its contacts, and whether a motor is saturated or off (the
            # step was then solved by PGS, not the direct solve)
            census["contacts"] += sim.state.n_contacts.to_numpy().mean() / steps
            modes = sim.state.motor_mode.to_numpy()
            census["saturated"] += (modes != MODE_HOLD).any(axis=1).mean() / steps
        return {k: v / steps for k, v in spent.items()}

    start()
    timed(["empty launch", *kernels])  # compile every kernel outside the timing
    start()
    per_stage = timed(["empty launch", *stages])
    start()
    per_stage.update(timed(["whole step"]))
    per_stage.update({f"census: {k}": v for k, v in census.items()})
    for n_iter in sweeps:  # the same start, then the whole step at another sweep count
        start()
        sim.params.n_iter[None] = n_iter
        per_stage[f"whole step, {n_iter} PGS sweeps"] = timed(["whole step"])["whole step"]
        sim.params.n_iter[None] = DEFAULT_ITERATIONS
    return per_stage


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="bipeds in the run-time profile")
    ap.add_argument("--warm", type=int, default=100, help="fused workload steps before it")
    ap.add_argument("--steps", type=int, default=50, help="steps profiled")
    ap.add_argument("--sweeps", default="5,10,40,100", help="PGS sweeps for the whole step")
    ap.add_argument("--no-compile", action="store_true", help="the run-time tables only")
    a = ap.parse_args(argv)
    import taichi as ti

    from runner.taichi_env import compile_options

    ti.init(arch=ti.cpu, offline_cache=False, cpu_max_num_threads=1, default_fp=ti.f32,
            log_level=ti.WARN, **compile_options())  # fmt: skip
    from physics.api import BipedSim
    from physics.model import build_model

    model = build_model("simple")
    kernels = _kernels(ti)
    if not a.no_compile:
        sim = BipedSim(model, 8)
        print("| stage | cold compile (s) |")
        print("|---|---:|")
        for name, kernel in kernels.items():
            sim.reset()
            t0 = time.perf_counter()
            kernel(sim.model, sim.state, sim.params)
            first = time.perf_counter() - t0
            t1 = time.perf_counter()
            kernel(sim.model, sim.state, sim.params)
            second = time.perf_counter() - t1
            print(f"| {name} | {first - second:.1f} |", flush=True)
    for standing in (False, True):
        what = (
            "standing, motors holding 0 rad/s" if standing else "flailing (the throughput workload)"
        )
        sweeps = [int(x) for x in a.sweeps.split(",") if x]
        prof = _profile(ti, kernels, model, a.n, a.warm, a.steps, standing, sweeps)
        whole = prof["whole step"]
        parts = sum(v for k, v in prof.items() if k in kernels and k != "whole step")
        print(f"\n{what}: N = {a.n}, steps {a.warm}..{a.warm + a.steps - 1}, 1 thread")
        print("\n| stage | us per biped-step | share of the stages |")
        print("|---|---:|---:|")
        census = {k: prof.pop(k) for k in list(prof) if k.startswith("census: ")}
        for name, sec in prof.items():
            share = f"{sec / parts:.0%}" if name in kernels and name != "whole step" else ""
            print(f"| {name} | {sec / a.n * 1e6:.2f} | {share} |")
        print(f"| sum of the stages | {parts / a.n * 1e6:.2f} | 100% |")
        print(
            f"\nafter a fused step: {census['census: contacts']:.1f} contacts per biped; "
            f"{census['census: saturated']:.0%} of the bipeds with a motor saturated or off"
        )
        rates = f"whole step {a.n / whole:,.0f}, stages launched apart {a.n / parts:,.0f}"
        print(f"\nbiped-steps/s: {rates}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
