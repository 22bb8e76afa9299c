"""Rerun recordings (``.rrd`` files) written from plain arrays, columnar.

Everything here logs with ``send_columns``: one call per entity for a whole
trajectory, never one ``log`` call per body per step (measured here: 100
bipeds x 800 steps with shapes, centre of mass and contacts log in 1.1 s into
25 MB; row by row, a colleague measured 106 s and 361 MB).
Recordings are files (``RecordingStream.save``), written through a temp name
and renamed into place, so a crash never leaves half a recording under the
real name. Nothing here simulates: callers pass saved or freshly computed
arrays.

Timelines: ``step`` (sequence, the control step or network step) and
``sim_time`` (duration, seconds of simulated time for bipeds, network time
units for CTRNN studies).

Entity layout of a biped named ``NAME`` (``log_biped``):

- ``world/NAME/<body>``: the body's world pose over time (``Transform3D``);
  ``world/NAME/<body>/<geom type>``: its shapes in the body frame (static),
  from ``physics.model.BipedModel`` geoms in their real size;
- ``world/NAME/com``: the centre of mass of each step, which the blueprint
  shows from the start up to the time cursor (a trail ending at the current
  one); ``world/NAME/contacts``: the contact points of each step;
- ``signals/NAME/activation/{hip,knee,other}``: neuron outputs of the nodes
  that drive the hips (solid lines), knees (dotted: rerun draws no dashes)
  and the other joints (thin lines), as in Figs. 6-8;
- ``signals/NAME/joint_angle``: joint angles in degrees.
"""

from __future__ import annotations

import contextlib
import hashlib
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from physics.ground import Ground, Stairs
from physics.model import quat_to_mat
from runner.measure.trajectory import BipedTrajectory
from runner.rundir import RunDir

APPLICATION_ID = "cpg_biped"
STEP = "step"
SIM_TIME = "sim_time"

# Colours (RGB): left limbs blue, right limbs orange, as the figures' C0/C1.
_LEFT = (31, 119, 180)
_RIGHT = (255, 127, 14)
_CENTRE = (140, 140, 150)
_HEAD = (225, 190, 160)
_GROUND = (120, 150, 110)
_COM = (214, 39, 40)
_CONTACT = (230, 30, 200)
_OTHER_NODES = ((44, 160, 44), (148, 103, 189), (140, 86, 75), (127, 127, 127), (23, 190, 207))


@contextlib.contextmanager
def open_rrd(
    path: str | Path,
    blueprint: rrb.BlueprintLike | None = None,
    recording_id: str | None = None,
) -> Iterator[rr.RecordingStream]:
    """A recording stream saving to ``path`` (atomically, on success only).

    ``blueprint`` becomes the file's default layout. The recording id defaults
    to a hash of the absolute path: regenerating a file keeps its identity in an
    open viewer, and two runs' ``recording.rrd`` opened together stay apart.
    """
    path = Path(path)
    rid = recording_id or hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:32]
    with RunDir(path.parent).atomic_path(path.name) as tmp:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=rid)
        rec.save(tmp, default_blueprint=blueprint)
        try:
            yield rec
        finally:
            rec.flush()
            rec.disconnect()


def time_columns(n: int, dt: float, start: int = 0) -> list[rr.TimeColumn]:
    """The ``step`` and ``sim_time`` index columns of ``n`` rows of spacing ``dt``."""
    steps = np.arange(start, start + n, dtype=np.int64)
    return [rr.TimeColumn(STEP, sequence=steps), rr.TimeColumn(SIM_TIME, duration=steps * dt)]


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """(..., 4) (w, x, y, z) -> (..., 4) (x, y, z, w), float32 (rerun's order)."""
    q = np.asarray(quat_wxyz, dtype=np.float32)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


# ---------------------------------------------------------------------------
# Static scene: body shapes and the ground.


def body_color(name: str) -> tuple[int, int, int]:
    if name.startswith("left"):
        return _LEFT
    if name.startswith("right"):
        return _RIGHT
    return _HEAD if name == "head" else _CENTRE


def body_shapes(model, i_b: int) -> dict[str, rr.AsComponents]:
    """The shapes of body ``i_b`` in its own frame, one archetype per geom type.

    Sizes follow ``BipedModel.geom_size``: box half-extents; cylinder and capsule
    radius and half-length along the geom's z (rerun's axis too); sphere radius.
    """
    color = body_color(model.body_name[i_b])
    geoms = [g for g in range(model.n_geoms) if model.geom_body[g] == i_b]
    out: dict[str, rr.AsComponents] = {}
    for gtype in ("box", "cylinder", "capsule", "sphere"):
        sel = [g for g in geoms if model.geom_type[g] == gtype]
        if not sel:
            continue
        pos = model.geom_pos[sel].astype(np.float32)
        quat = _xyzw(model.geom_quat[sel])
        size = model.geom_size[sel].astype(np.float32)
        common = dict(quaternions=quat, colors=[color] * len(sel), fill_mode="solid")
        if gtype == "box":
            out[gtype] = rr.Boxes3D(half_sizes=size, centers=pos, **common)
        elif gtype == "cylinder":
            out[gtype] = rr.Cylinders3D(
                lengths=2 * size[:, 1], radii=size[:, 0], centers=pos, **common
            )
        elif gtype == "capsule":
            # rerun's capsule runs from its translation along +z by its length.
            ends = np.array(
                [
                    model.geom_pos[g]
                    - quat_to_mat(model.geom_quat[g]) @ [0, 0, model.geom_size[g, 1]]
                    for g in sel
                ],
                dtype=np.float32,
            )
            out[gtype] = rr.Capsules3D(
                lengths=2 * size[:, 1], radii=size[:, 0], translations=ends, **common
            )
        else:
            out[gtype] = rr.Ellipsoids3D(
                half_sizes=np.repeat(size[:, :1], 3, axis=1), centers=pos, **common
            )
    return out


_SHAPES_CACHE: dict[int, tuple] = {}


def _model_shapes(model) -> tuple:
    """``body_shapes`` of every body, built once per model object (logging many
    bipeds of one model re-sends the same archetypes)."""
    key = id(model)
    hit = _SHAPES_CACHE.get(key)
    if hit is None or hit[0] is not model:
        hit = (model, tuple(body_shapes(model, i_b) for i_b in range(model.n_bodies)))
        _SHAPES_CACHE.clear()
        _SHAPES_CACHE[key] = hit
    return hit[1]


def log_ground(
    rec: rr.RecordingStream,
    ground: float | Ground = 0.0,
    x_range: tuple[float, float] = (-1.0, 5.0),
    half_width: float = 1.0,
    path: str = "world/ground",
) -> None:
    """The ground (``physics.ground.Ground``, or the slope in degrees of one plane through
    the origin rising along +x) as thin static slabs, one per plane over the x where it is
    the surface, with grid lines every 0.5 m of x; ``Stairs`` as their floor and one solid
    block per step."""
    if isinstance(ground, Stairs):
        _log_stairs(rec, ground, x_range, half_width, path)
        return
    if not isinstance(ground, Ground):
        ground = Ground.plane(ground)
    lo, hi = x_range
    xs = np.linspace(lo, hi, 2001)
    top = np.argmax(
        [[ground.height_of_plane(k, x) for k in range(ground.n_planes)] for x in xs], axis=1
    )
    cuts = [0, *(np.flatnonzero(np.diff(top)) + 1).tolist(), len(xs) - 1]
    thick = 0.01
    centers, halves, quats, strips = [], [], [], []
    side = np.array([0.0, half_width, 0.0])
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        k = int(top[a])
        s = np.deg2rad(ground.slopes_deg[k])
        normal = np.array([-np.sin(s), 0.0, np.cos(s)])
        p0 = np.array([xs[a], 0.0, ground.height_of_plane(k, xs[a])])
        p1 = np.array([xs[b], 0.0, ground.height_of_plane(k, xs[b])])
        centers.append(0.5 * (p0 + p1) - 0.5 * thick * normal)
        halves.append([0.5 * np.linalg.norm(p1 - p0), half_width, 0.5 * thick])
        # Rotation about +y by -s turns +x into `along`.
        quats.append(_xyzw(np.array([np.cos(-s / 2), 0.0, np.sin(-s / 2), 0.0])))
        lift = 0.002 * normal
        for m in np.arange(np.ceil(xs[a] * 2) / 2, xs[b] + 1e-9, 0.5):
            pm = np.array([m, 0.0, ground.height_of_plane(k, m)])
            strips.append([pm - side + lift, pm + side + lift])
    rec.log(
        path,
        rr.Boxes3D(
            half_sizes=halves,
            centers=centers,
            quaternions=quats,
            colors=[_GROUND],
            fill_mode="solid",
        ),  # fmt: skip
        static=True,
    )
    rec.log(
        f"{path}/grid",
        rr.LineStrips3D(strips, colors=[(90, 110, 80)], radii=0.003),
        static=True,
    )


def _log_stairs(rec, stairs: Stairs, x_range, half_width: float, path: str) -> None:
    """The floor up to the first riser and each step as a block from the floor to its
    tread (the whole flight, up to 200 steps, whatever ``x_range``), the top one a tread
    deeper or out to the end of ``x_range``."""
    lo, hi = x_range
    hi = max(hi, float(stairs.riser_x(min(stairs.count, 200))))
    thick = 0.01
    centers = [[0.5 * (lo + stairs.first), 0.0, -0.5 * thick]]
    halves = [[0.5 * (stairs.first - lo), half_width, 0.5 * thick]]
    for i in range(stairs.count):
        a = float(stairs.riser_x(i))
        if a >= hi:
            break
        b = hi if i == stairs.count - 1 else min(a + stairs.run, hi)
        z = float(stairs.tread_z(i))
        centers.append([0.5 * (a + b), 0.0, 0.5 * z])
        halves.append([0.5 * (b - a), half_width, 0.5 * z])
    rec.log(
        path,
        rr.Boxes3D(half_sizes=halves, centers=centers, colors=[_GROUND], fill_mode="solid"),
        static=True,
    )


# ---------------------------------------------------------------------------
# A biped trajectory.


def node_groups(model) -> dict[str, list[int]]:
    """Neurons by the joint they drive: ``hip``, ``knee`` and ``other``."""
    groups: dict[str, list[int]] = {"hip": [], "knee": [], "other": []}
    for i, name in enumerate(model.joint_name):
        key = "hip" if name.endswith("hip") else "knee" if name.endswith("knee") else "other"
        groups[key].append(i)
    return groups


def _side_color(name: str, k: int) -> tuple[int, int, int]:
    if name.startswith("left"):
        return _LEFT
    if name.startswith("right"):
        return _RIGHT
    return _OTHER_NODES[k % len(_OTHER_NODES)]


def log_biped(
    rec: rr.RecordingStream,
    model,
    traj: BipedTrajectory,
    name: str = "champion",
    signals: bool = True,
    space: str = "world",
) -> None:
    """Log one biped's episode: bodies in their real shapes, centre of mass and
    its trail, contacts (under ``space/name``), and (``signals``) activations
    and joint angles (under ``signals/name``)."""
    traj.check(model)
    idx = time_columns(traj.n_steps, traj.dt, traj.start_step)
    root = f"{space}/{name}"
    pos = np.asarray(traj.body_pos, dtype=np.float32)
    quat = _xyzw(traj.body_quat)
    for i_b, body in enumerate(model.body_name):
        for gtype, shapes in _model_shapes(model)[i_b].items():
            rec.log(f"{root}/{body}/{gtype}", shapes, static=True)
        rec.send_columns(
            f"{root}/{body}",
            indexes=idx,
            columns=rr.Transform3D.columns(translation=pos[:, i_b], quaternion=quat[:, i_b]),
        )
    # One point per step; the blueprint shows them from the start up to the
    # cursor, so the newest point is the current centre of mass.
    com = np.asarray(traj.com, dtype=np.float32)
    rec.log(f"{root}/com", rr.Points3D.from_fields(colors=[_COM], radii=0.012), static=True)
    rec.send_columns(f"{root}/com", indexes=idx, columns=rr.Points3D.columns(positions=com))
    points, counts = traj.contact_points()
    rec.log(
        f"{root}/contacts", rr.Points3D.from_fields(colors=[_CONTACT], radii=0.015), static=True
    )
    rec.send_columns(
        f"{root}/contacts",
        indexes=idx,
        columns=rr.Points3D.columns(positions=points).partition(counts),
    )
    if signals:
        log_activations(rec, model, traj.activation, idx, f"signals/{name}/activation")
        log_series(
            rec,
            f"signals/{name}/joint_angle",
            np.rad2deg(np.asarray(traj.joint_q, dtype=np.float64)),
            idx,
            names=list(model.joint_name),
            colors=[_side_color(n, k) for k, n in enumerate(model.joint_name)],
        )


def log_activations(rec, model, activation: np.ndarray, idx, path: str) -> None:
    """Neuron outputs grouped as Figs. 6-8 draw them: hip nodes as solid lines,
    knee nodes dotted, the remaining nodes as thin lines."""
    act = np.asarray(activation, dtype=np.float64)
    names = list(model.joint_name) + [f"node {i}" for i in range(model.n_joints, act.shape[1])]
    groups = node_groups(model)
    groups["other"] += list(range(model.n_joints, act.shape[1]))
    for group, nodes in groups.items():
        if not nodes:
            continue
        colors = [_side_color(names[i], k) for k, i in enumerate(nodes)]
        labels = [f"{names[i]} node" for i in nodes]
        log_series(
            rec,
            f"{path}/{group}",
            act[:, nodes],
            idx,
            names=labels,
            colors=colors,
            width=1.0 if group == "other" else 2.0,
            points=group == "knee",
        )


def log_series(
    rec,
    path: str,
    values: np.ndarray,
    idx: Sequence[rr.TimeColumn],
    names: Sequence[str],
    colors: Sequence[tuple[int, int, int]] | None = None,
    width: float | Sequence[float] = 1.5,
    points: bool = False,
) -> None:
    """``values`` (T, k) as k time series on one entity, styled once (static);
    ``width`` per series or for all."""
    values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
    k = values.shape[1]
    colors = list(colors) if colors is not None else None
    widths = [float(width)] * k if np.ndim(width) == 0 else [float(w) for w in width]
    if points:
        style = rr.SeriesPoints(colors=colors, names=list(names), marker_sizes=widths)
    else:
        style = rr.SeriesLines(colors=colors, names=list(names), widths=widths)
    rec.log(path, style, static=True)
    rec.send_columns(path, indexes=idx, columns=rr.Scalars.columns(scalars=values))


# ---------------------------------------------------------------------------
# The replay layout.


def biped_views(
    name: str, base_body: str, com0: np.ndarray, info: bool = False, space: str = "world"
) -> rrb.Container:
    """The 3D view of ``space`` (camera from the side, following the base) next to
    the activation and joint-angle plots of biped ``name`` (and its ``info`` text)."""
    trail = rrb.VisibleTimeRanges(
        timeline=STEP,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(seq=0),
    )
    c = np.asarray(com0, dtype=float)
    view3d = rrb.Spatial3DView(
        origin=space,
        name=name if space != "world" else "biped",
        overrides={f"{space}/{name}/com": trail},
        eye_controls=rrb.EyeControls3D(
            position=c + np.array([0.6, -3.2, 0.4]),
            look_target=c - np.array([0.0, 0.0, 0.3]),
            eye_up=(0.0, 0.0, 1.0),
            tracking_entity=f"{space}/{name}/{base_body}",
        ),
    )
    plots = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=f"signals/{name}/activation",
            name="activations: hip (solid), knee (dotted)",
        ),
        rrb.TimeSeriesView(origin=f"signals/{name}/joint_angle", name="joint angles (deg)"),
        *([rrb.TextDocumentView(origin=f"info/{name}", name="about")] if info else []),
        row_shares=[2, 2, 1] if info else [1, 1],
    )
    return rrb.Horizontal(view3d, plots, column_shares=[3, 2])


def replay_blueprint(
    name: str, base_body: str, com0: np.ndarray, info: bool = False
) -> rrb.Blueprint:
    return rrb.Blueprint(
        biped_views(name, base_body, com0, info),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=True,
    )


def write_replay(
    path: str | Path,
    model,
    traj: BipedTrajectory,
    ground: float | Ground = 0.0,
    name: str = "champion",
    info: str | None = None,
) -> Path:
    """One biped's episode as a standalone ``.rrd`` with its layout, over ``ground``
    (``log_ground``)."""
    com = np.asarray(traj.com)
    bp = replay_blueprint(name, model.body_name[0], com[0], info=bool(info))
    with open_rrd(path, bp) as rec:
        log_ground(rec, ground, ground_range(com))
        log_biped(rec, model, traj, name)
        if info:
            rec.log(f"info/{name}", rr.TextDocument(info, media_type="text/markdown"), static=True)
    return Path(path)


def ground_range(com: np.ndarray, margin: float = 1.0) -> tuple[float, float]:
    """Extent along x of a ground plane under a centre-of-mass path."""
    x = np.asarray(com)[..., 0]
    return float(np.floor(x.min() - margin)), float(np.ceil(x.max() + margin))
