"""One biped's episode as plain arrays, and its ``.npz`` form.

``BipedTrajectory`` is what the replay logger (``runner.see.recording``) and the
gait figures (``runner.see.figures_evolution``) take; ``cpg replay`` saves it with
``save`` next to its ``.rrd`` so figures are drawn from saved data; ``load``
reads it back together with the model it was simulated with.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from physics.model import build_model


@dataclass(frozen=True)
class BipedTrajectory:
    """One biped's episode as plain arrays (T steps of ``dt`` seconds).

    Attributes:
        body_pos: (T, n_bodies, 3) m, body frame origins in the world.
        body_quat: (T, n_bodies, 4) body orientations (w, x, y, z), world from body.
        com: (T, 3) m, whole-body centre of mass.
        activation: (T, n_neurons) neuron outputs in (0, 1), neuron i drives joint i.
        joint_q: (T, n_joints) rad.
        contact_pos: (T, max_contacts, 3) m, or None; rows past ``contact_count``
            (or NaN rows) are unused.
        contact_count: (T,) int, or None (then every non-NaN row counts).
        dt: s per step.
        start_step: step index of the first row.
    """

    body_pos: np.ndarray
    body_quat: np.ndarray
    com: np.ndarray
    activation: np.ndarray
    joint_q: np.ndarray
    contact_pos: np.ndarray | None = None
    contact_count: np.ndarray | None = None
    dt: float = 0.01
    start_step: int = 0

    @property
    def n_steps(self) -> int:
        return len(self.body_pos)

    def check(self, model) -> None:
        """Raise ValueError naming the first array whose shape does not fit ``model``."""
        t, nb, nj = self.n_steps, model.n_bodies, model.n_joints
        want = {
            "body_pos": (t, nb, 3),
            "body_quat": (t, nb, 4),
            "com": (t, 3),
            "joint_q": (t, nj),
        }
        for key, shape in want.items():
            got = np.shape(getattr(self, key))
            if got != shape:
                raise ValueError(f"BipedTrajectory.{key}: shape {got}, expected {shape}")
        if np.ndim(self.activation) != 2 or len(self.activation) != t:
            raise ValueError(f"BipedTrajectory.activation: shape {np.shape(self.activation)}")
        if self.contact_pos is not None and np.shape(self.contact_pos)[::2] != (t, 3):
            raise ValueError(f"BipedTrajectory.contact_pos: shape {np.shape(self.contact_pos)}")

    def contact_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(points (K, 3) float32, per-step counts (T,)): the used contact rows."""
        if self.contact_pos is None:
            return np.zeros((0, 3), np.float32), np.zeros(self.n_steps, np.int64)
        pos = np.asarray(self.contact_pos, dtype=np.float32)
        used = np.isfinite(pos).all(-1)
        if self.contact_count is not None:
            used &= np.arange(pos.shape[1])[None, :] < np.asarray(self.contact_count)[:, None]
        return pos[used], used.sum(1)


def mat_to_quat(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (w, x, y, z), w >= 0.

    Shepperd's method: each matrix is read from its largest quaternion component,
    so 180-degree turns come out right too.
    """
    r = np.asarray(rot, dtype=np.float64)
    tr = r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2]
    diag = np.stack([tr, r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]], axis=-1)
    pick = np.argmax(diag, axis=-1)
    s21, s02, s10 = (
        r[..., 2, 1] - r[..., 1, 2],
        r[..., 0, 2] - r[..., 2, 0],
        r[..., 1, 0] - r[..., 0, 1],
    )
    a01, a02, a12 = (
        r[..., 0, 1] + r[..., 1, 0],
        r[..., 0, 2] + r[..., 2, 0],
        r[..., 1, 2] + r[..., 2, 1],
    )
    cands = [
        np.stack([1 + tr, s21, s02, s10], -1),
        np.stack([s21, 1 + 2 * r[..., 0, 0] - tr, a01, a02], -1),
        np.stack([s02, a01, 1 + 2 * r[..., 1, 1] - tr, a12], -1),
        np.stack([s10, a02, a12, 1 + 2 * r[..., 2, 2] - tr], -1),
    ]
    q = np.choose(pick[..., None], cands)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def kinematic_trajectory(
    model, base_pos, base_quat, joint_q, activation, dt: float, contact_pos=None, contact_count=None
) -> BipedTrajectory:
    """A BipedTrajectory from base poses (T, 3), (T, 4) wxyz and joint angles
    (T, n_joints), by the model's forward kinematics (float64)."""
    t = len(joint_q)
    pos = np.zeros((t, model.n_bodies, 3))
    rot = np.zeros((t, model.n_bodies, 3, 3))
    for k in range(t):
        pos[k], rot[k] = model.body_world_poses(base_pos[k], base_quat[k], joint_q[k])
    com_b = pos + np.einsum("tbij,bj->tbi", rot, model.body_com)
    com = (com_b * model.body_mass[None, :, None]).sum(1) / model.body_mass.sum()
    return BipedTrajectory(
        body_pos=pos,
        body_quat=mat_to_quat(rot),
        com=com,
        activation=np.asarray(activation),
        joint_q=np.asarray(joint_q),
        contact_pos=contact_pos,
        contact_count=contact_count,
        dt=dt,
    )


def save(rundir, name: str, model, traj: BipedTrajectory, **meta) -> Path:
    """Write ``traj`` (and ``model.params``, to rebuild the model, and JSON-able
    ``meta`` such as fitness, slope) to ``name`` in ``rundir`` (``.npz``)."""
    arrays = {
        f.name: np.asarray(getattr(traj, f.name))
        for f in fields(traj)
        if getattr(traj, f.name) is not None
    }
    params = dict(model.params)
    if model.kind == "chain":  # build_model's params omit the link count
        params["chain_links"] = model.n_joints
    arrays["model_params"] = np.array(json.dumps(params, sort_keys=True))
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    return rundir.write_npz(name, **arrays)


def load(path: str | Path):
    """(model, trajectory, meta) from a file written by ``save``."""
    with np.load(path, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    model = build_model(**json.loads(str(data.pop("model_params"))))
    meta = json.loads(str(data.pop("meta")))
    kw = {}
    for fld in fields(BipedTrajectory):
        if fld.name in data:
            v = data[fld.name]
            kw[fld.name] = v.item() if v.ndim == 0 else v
    kw["start_step"] = int(kw.get("start_step", 0))
    kw["dt"] = float(kw.get("dt", 0.01))
    return model, BipedTrajectory(**kw), meta
