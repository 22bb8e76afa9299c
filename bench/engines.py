"""What bench/parity.py (fixture mode) and bench/transfer.py (transfer mode) share.

Not run by itself. It holds: ``Trace`` (one engine's episode); the servo mapping
(``servo_rate``) and the band, follow and rate-error helpers (``steps_in_band``,
``follow``, ``rate_error``); ODE's trajectory.csv (``read_ode``) and the pose and feet
helpers; the champion-file writer (``fixture_champion``: a template's config with the
fixture's network); our solver (``cpg_replay``, ``ours_trace``); MuJoCo (``mujoco_model``,
``mujoco_run``); and the results file, whose sections each mode writes (``write_section``,
``command_line``). The quantities, the mapping and the engines are described in
bench/parity.py's docstring.
"""

from __future__ import annotations

import datetime
import json
import re
import subprocess
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import tomllib

from bench.mjcf import mjcf_string, servo_gains, standing_qpos
from physics.model import quat_to_mat
from runner.taichi_env import fast_math

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results_parity.md"
# The ODE fixtures (copies of ../shared/fixtures, bench/fixtures/README.md)
FIXTURE = ROOT / "bench" / "fixtures" / "ode-robust-walker"
FIXTURE_KEY = "ode_robust_walker"
# The champion file whose config the fixtures' networks are replayed in (the walkable reading)
TEMPLATE = ROOT / "experiments" / "champions" / "fig6_flat_walker.toml"
# ODE's readings of our solver as [physics] keys (docs/physics.md, "ODE's reading"): its
# contact detection, and the whole reading, the [physics] table of the robust_ode profile
ODE_CONTACTS = {
    "contact_margin": 0.0,
    "speculative_contacts": False,
    "slop": 0.0,
    "contact_points": "all",
    "friction_model": "box",
}
ODE_PROFILE = ROOT / "experiments" / "profiles" / "robust_ode.toml"

DT = 0.01
N_STEPS = 800
BAND = (0.9, 1.1)  # fixture mode: COM height band, fractions of the initial height
GAIN, VMAX = 10.0, 6.0  # the fixture's servo: 1/s, rad/s
FOLLOW_TOL = 0.1  # rad/s: a joint follows the command when its rate is this close
# A contact point belongs to a foot when it lies in this box of the foot's frame (m):
# the sole's six boxes span |x| <= 0.30, |y| <= 0.05, z in [-0.047, 0].
FOOT_REGION = ((-0.32, 0.32), (-0.07, 0.07), (-0.08, 0.02))
SECTION = "<!-- parity:{} -->"
SECTIONS = ("fixture", "transfer", "transplant", "ode_factors")  # in the file's order


@dataclass
class Trace:
    """One engine's episode, frame 0 the initial state, frame k after step k.

    com: (T+1, 3) m (ODE: y unknown, NaN). q: (T+1, n_joints) rad. foot_z: (T+1, 2) m,
    the foot bodies' COM heights. contacts: (T+1, 2) points touching each foot in step k
    (frame 0: 0). o: (T, n_joints) the outputs that drove step k + 1. n_band: steps
    whose pose is inside the band (T if it never leaves). ended: "time", "low", "high"
    (or "error": our replay stopped inside the band).
    """

    name: str
    com: np.ndarray
    q: np.ndarray
    foot_z: np.ndarray
    contacts: np.ndarray
    o: np.ndarray
    n_band: int = 0
    ended: str = "time"
    other_contacts: int = 0  # contact points on neither foot, summed over the steps run
    notes: dict = field(default_factory=dict)

    @property
    def n_run(self) -> int:
        """Steps run: through the step whose pose leaves the band (our episode's length)."""
        return self.n_band + (self.ended in ("low", "high"))

    def distance(self, forward=(1.0, 0.0, 0.0)) -> float:
        """m: the COM's displacement along ``forward`` over the steps run (gait.json's
        distance_m)."""
        com = np.nan_to_num(self.com[[0, self.n_run]])
        return float((com[1] - com[0]) @ np.asarray(forward))


# ---------------------------------------------------------------------------
# The mapping and the band.


def servo_rate(o, q, lo, hi, mapping="servo", gain=GAIN, vmax=VMAX):
    """Commanded joint rates (rad/s) from outputs o and angles q (``func_joint_command``)."""
    o, q = np.asarray(o, float), np.asarray(q, float)
    if mapping == "velocity":
        return vmax * (2.0 * o - 1.0)
    if mapping == "servo":
        target = lo + o * (hi - lo)
    elif mapping == "servo_stand":
        target = np.where(o < 0.5, lo * (1.0 - 2.0 * o), hi * (2.0 * o - 1.0))
    else:
        raise ValueError(f"mapping {mapping!r} has no rate")
    return np.clip(gain * (target - q), -vmax, vmax)


def steps_in_band(height: np.ndarray, band=BAND) -> tuple[int, str]:
    """(steps before the first frame outside [band] x height[0], how it ended)."""
    h0 = height[0]
    low, high = height < band[0] * h0, height > band[1] * h0
    out = np.nonzero(low | high)[0]
    if len(out) == 0:
        return len(height) - 1, "time"
    k = int(out[0])
    return k - 1, "low" if low[k] else "high"


def follow(trace: Trace, lo, hi, o_shift: int = 0, **mapping) -> np.ndarray:
    """(n_joints,) fraction of in-band steps at which each joint's rate is within
    FOLLOW_TOL of the commanded one (``o_shift`` = 1: o of row k instead of k - 1)."""
    n = trace.n_band - o_shift
    q = trace.q[: n + 1]
    cmd = servo_rate(trace.o[o_shift : o_shift + n], q[:-1], lo, hi, **mapping)
    rate = np.diff(q, axis=0) / DT
    return (np.abs(rate - cmd) <= FOLLOW_TOL).mean(0)


def rate_error(trace: Trace, lo, hi, **mapping) -> np.ndarray:
    """(n_band, n_joints) rad/s: actual minus commanded rate per in-band step."""
    q = trace.q[: trace.n_band + 1]
    return np.diff(q, axis=0) / DT - servo_rate(trace.o[: trace.n_band], q[:-1], lo, hi, **mapping)


# ---------------------------------------------------------------------------
# ODE: the fixture's CSV.


def read_ode(fixture: Path, model) -> Trace:
    """ODE's trajectory.csv as a Trace, frame 0 our standing pose (module docstring)."""
    a = np.genfromtxt(fixture / "trajectory.csv", delimiter=",", names=True)
    base_pos, base_quat, q0 = model.standing_pose()
    com0, feet0 = _pose_com(model, base_pos, base_quat, q0)
    n = len(a)
    com = np.full((n + 1, 3), np.nan)
    com[0] = com0
    com[1:, 0], com[1:, 2] = a["com_x"], a["com_z"]
    q = np.vstack([q0, np.stack([a[f"q{j}"] for j in range(6)], 1)])
    foot_z = np.vstack([feet0[:, 2], np.stack([a["footL_z"], a["footR_z"]], 1)])
    contacts = np.vstack([[0, 0], np.stack([a["nL"], a["nR"]], 1)]).astype(int)
    o = np.stack([a[f"o{j}"] for j in range(6)], 1)
    tr = Trace("ODE", com, q, foot_z, contacts, o, other_contacts=int(a["nother"].sum()))
    tr.n_band, tr.ended = steps_in_band(com[:, 2])
    tr.notes["max_depth_mm"] = float(a["depth"].max() * 1e3)
    return tr


def _pose_com(model, base_pos, base_quat, q):
    """(whole-body COM (3,), foot bodies' COMs (2, 3)) of a pose, from the model."""
    pos, rot = model.body_world_poses(base_pos, base_quat, q)
    coms = np.array([pos[b] + rot[b] @ model.body_com[b] for b in range(model.n_bodies)])
    com = (coms * model.body_mass[:, None]).sum(0) / model.body_mass.sum()
    return com, coms[list(_feet(model))]


def _feet(model) -> tuple[int, int]:
    names = list(model.body_name)
    return names.index("left_foot"), names.index("right_foot")


# ---------------------------------------------------------------------------
# Ours: cpg replay of a champion file.


def fixture_champion(fixture: Path, template: Path, path: Path) -> Path:
    """Write ``template``'s champion file with the fixture's network and no node noise to
    ``path`` (``runner.evolution.champions``: read and written as ``cpg champion`` does)."""
    from runner.evolution import champions

    net = tomllib.loads((fixture / "network.toml").read_text())
    cfg, champ, _ = champions.load_champion_file(template)
    cfg = replace(cfg, ctrnn=replace(cfg.ctrnn, noise_variance=0.0))
    champ = replace(
        champ,
        key=FIXTURE_KEY,
        fitness=0.0,
        **{k: np.array(net[k], float) for k in ("weight", "tau", "bias0")},
    )
    header = (
        f"The ODE fixture {fixture} (network.toml) in {template.name}'s config, node noise 0;\n"
        "written by bench/parity.py."
    )
    path.write_text(champions.champion_toml(cfg, champ, header=header))
    return path


def cpg_replay(toml: Path, out: Path, sets=()) -> tuple[dict, dict]:
    """``cpg replay TOML -o OUT -q --set ...``: (the .npz's arrays, gait.json)."""
    cpg = Path(sys.executable).parent / "cpg"
    cmd = [str(cpg), "replay", str(toml), "-o", str(out), "-q"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, cwd=ROOT)
    (npz,) = sorted(out.glob("*.npz"))
    with np.load(npz) as d:
        arrays = {k: d[k] for k in d.files}
    return arrays, json.loads((out / "gait.json").read_text())


def ours_trace(name: str, arrays: dict, model) -> Trace:
    """A replay's .npz as a Trace (feet: the foot bodies' COMs; module docstring)."""
    feet = _feet(model)
    body_pos, body_quat = arrays["body_pos"], arrays["body_quat"]
    n = len(body_pos)
    foot_z = np.empty((n, 2))
    contacts = np.zeros((n, 2), int)
    other = 0
    box = np.array(FOOT_REGION)
    for t in range(n):
        pts = arrays["contact_pos"][t, : int(arrays["contact_count"][t])]
        on_foot = np.zeros(len(pts), bool)
        for s, b in enumerate(feet):
            rot = quat_to_mat(body_quat[t, b])
            foot_z[t, s] = (body_pos[t, b] + rot @ model.body_com[b])[2]
            local = (pts - body_pos[t, b]) @ rot  # rows: rot.T @ (p - pos)
            inside = np.all((local >= box[:, 0]) & (local <= box[:, 1]), axis=1)
            contacts[t, s] = int(inside.sum())
            on_foot |= inside
        other += int((~on_foot).sum())
    tr = Trace(
        name,
        arrays["com"],
        arrays["joint_q"],
        foot_z,
        contacts,
        arrays["activation"][1:],
        other_contacts=other,
    )
    tr.n_band, tr.ended = steps_in_band(tr.com[:, 2])
    if tr.ended == "time" and n - 1 < N_STEPS:
        tr.ended = "error"
    return tr


# ---------------------------------------------------------------------------
# MuJoCo.


def mujoco_model(model, *, slope_deg=0.0, transition_x=None, friction=1e6, kv_rule="implicit"):
    """(MjModel, kv): ``bench/mjcf.py``'s MJCF, implicitfast; ``transition_x``: flat
    ground, plus a second plane of ``slope_deg`` rising from x = transition_x (the ground
    is the higher of the two, as ``physics.ground.Ground.transition``). ``kv_rule``:
    "implicit", ``bench.mjcf.servo_gains`` for implicitfast, fmax / V_SAT;
    "servo_gains", its gains for the explicit Euler integrator (capped for stability),
    run under implicitfast all the same."""
    import mujoco

    integrator = "implicitfast" if kv_rule == "implicit" else "Euler"
    kv = servo_gains(model, dt=DT, integrator=integrator)
    plane_slope = 0.0 if transition_x is not None else slope_deg
    xml = mjcf_string(
        model, kv=kv, dt=DT, slope_deg=plane_slope, friction=friction, integrator="implicitfast"
    )
    if transition_x is not None:
        s = np.deg2rad(slope_deg)
        quat = f"{float(np.cos(-s / 2))!r} 0.0 {float(np.sin(-s / 2))!r} 0"
        ramp = (
            f'    <geom name="ramp" type="plane" size="0 0 1" pos="{float(transition_x)!r} 0 0" '
            f'quat="{quat}" contype="1" conaffinity="2"/>\n'
        )
        i = xml.index('    <geom name="ground"')
        j = xml.index("\n", i) + 1
        xml = xml[:j] + ramp + xml[j:]
    return mujoco.MjModel.from_xml_string(xml), kv


def mujoco_run(
    model,
    o,
    *,
    name="MuJoCo",
    n_steps=None,
    slope_deg=0.0,
    transition_x=None,
    friction=1e6,
    band=BAND,
    height=None,
    height_of="com",
    kv_rule="implicit",
    **mapping,
) -> Trace:
    """MuJoCo driven by the outputs o (T, n_joints) through the mapping, from the standing
    pose on the ground of slope ``slope_deg`` at x = 0 (``standing_qpos``), for o's steps
    (at most ``n_steps``) or until the pose leaves the band, as our episodes end.
    ``height``: points (..., 3) -> heights above the ground (default: z); ``height_of``:
    "com" or "base" (the base body's own COM)."""
    import mujoco

    height = z_height if height is None else height
    mjm, kv = mujoco_model(
        model, slope_deg=slope_deg, transition_x=transition_x, friction=friction, kv_rule=kv_rule
    )
    d = mujoco.MjData(mjm)
    start_slope = 0.0 if transition_x is not None else slope_deg
    d.qpos[:] = standing_qpos(model, start_slope)
    mujoco.mj_forward(mjm, d)
    qadr = np.array([mjm.joint(n).qposadr[0] for n in model.joint_name])
    act = np.array([mjm.actuator(f"m_{n}").id for n in model.joint_name])
    lo, hi = model.joint_limit_lo, model.joint_limit_hi
    feet = [mjm.body(model.body_name[b]).id for b in _feet(model)]
    base = mjm.body(model.body_name[0]).id
    n = len(o) if n_steps is None else min(n_steps, len(o))
    com, q, foot_z = [], [], []
    contacts = [np.zeros(2, int)]
    other, ended, h0 = 0, "time", None
    for k in range(n + 1):
        if k:
            d.ctrl[act] = servo_rate(o[k - 1], d.qpos[qadr], lo, hi, **mapping)
            mujoco.mj_step(mjm, d)
            count = np.zeros(2, int)
            for c in d.contact[: d.ncon]:  # found at the state before the step
                b = {int(mjm.geom_bodyid[c.geom1]), int(mjm.geom_bodyid[c.geom2])}
                hit = [s for s in range(2) if feet[s] in b]
                count[hit] += 1
                other += not hit
            contacts.append(count)
            mujoco.mj_kinematics(mjm, d)  # the pose after the step (mj_step leaves the one before)
            mujoco.mj_comPos(mjm, d)
        com.append(d.subtree_com[0].copy())
        q.append(d.qpos[qadr].copy())
        foot_z.append(d.xipos[feet, 2].copy())
        h = float(height(d.xipos[base] if height_of == "base" else d.subtree_com[0]))
        h0 = h if h0 is None else h0
        if h < band[0] * h0 or h > band[1] * h0:
            ended = "low" if h < band[0] * h0 else "high"
            break
    tr = engine_trace(name, com, q, foot_z, contacts, o[:n], ended, other)
    tr.notes["kv"] = kv
    return tr


def ode_reading() -> dict:
    """ODE's whole reading: the [physics] table of ``ODE_PROFILE``."""
    return tomllib.loads(ODE_PROFILE.read_text())["physics"]


def physics_sets(keys: dict) -> list[str]:
    """[physics] keys as ``--set`` overrides."""
    return [f"physics.{k}={json.dumps(v)}" for k, v in keys.items()]


def z_height(points) -> np.ndarray:
    """The default height of a point above flat ground: its z."""
    return np.asarray(points)[..., 2]


def in_band(traces, n_steps: int, dt: float) -> tuple[int, float]:
    """(episodes of ``traces`` in the band throughout, their median time in band, s)."""
    return (
        sum(t.n_band >= n_steps for t in traces),
        float(np.median([t.n_run * dt for t in traces])),
    )


def engine_trace(name, com, q, foot_z, contacts, o, ended: str, other: int) -> Trace:
    """A Trace of an engine's episode from its per-frame lists (``mujoco_run``,
    ``bench.ode_engine.ode_run``): frames through the one that left the band (if any)."""
    return Trace(
        name,
        np.array(com),
        np.array(q),
        np.array(foot_z),
        np.array(contacts),
        np.asarray(o),
        n_band=len(com) - 1 - (ended != "time"),
        ended=ended,
        other_contacts=other,
    )


# ---------------------------------------------------------------------------
# Output.


def command_line(script: str) -> str:
    """The command that is running, as a results file records it: ``script`` (e.g.
    "bench/parity.py") and this process's arguments."""
    args = [a if re.fullmatch(r"[\w./=,:+-]+", a) else repr(a) for a in sys.argv[1:]]
    return " ".join([f".venv/bin/python {script}", *args])


def _revision() -> str:
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout

    rev = git("rev-parse", "--short", "HEAD").strip()
    dirty = git("diff", "--name-only", "HEAD", "--", "physics", "runner", "ctrnn").split()
    return rev + (f" with uncommitted changes in {', '.join(dirty)}" if dirty else "")


def write_section(out, mode: str, text: str) -> None:
    """Write ``text`` as the ``mode`` section of ``out`` (relative: to the project root),
    keeping the other sections."""
    out = Path(out)
    out = out if out.is_absolute() else ROOT / out
    sections = {}
    if out.exists():
        parts = re.split(r"<!-- parity:(\w+) -->\n", out.read_text())
        sections = {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    arithmetic = "fast math" if fast_math() else "IEEE arithmetic"
    sections[mode] = (
        f"{text}\n\nMeasured {stamp} at {_revision()}, our solver under {arithmetic}; "
        "machine: 2-core CPU, shared.\n\n"
    )
    body = "".join(SECTION.format(k) + "\n" + sections[k] for k in SECTIONS if k in sections)
    title = (
        "# Engine parity: ODE, our solver, MuJoCo (bench/parity.py, transfer.py, "
        "transplant.py, ode_factors.py)"
    )
    out.write_text(title + "\n\n" + body)
