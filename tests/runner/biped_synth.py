"""A synthetic kinematic gait for logging tests (no physics): the simple biped
moves forward at 0.5 m/s, legs swinging in anti-phase."""

from __future__ import annotations

import numpy as np

from runner.measure import trajectory


def synthetic_walk(model, n_steps: int = 200, dt: float = 0.01, speed: float = 0.5):
    """A BipedTrajectory with sinusoidal hips/knees/ankles, a base gliding along
    +x and two contact points under the base per step (NaN-padded to 8)."""
    t = np.arange(n_steps) * dt
    phase = 2 * np.pi * t / 1.2
    q = np.zeros((n_steps, model.n_joints))
    for j, name in enumerate(model.joint_name):
        shift = 0.0 if name.startswith("left") else np.pi
        if name.endswith("hip") or name.endswith("shoulder"):
            q[:, j] = 0.35 * np.sin(phase + shift)
        elif name.endswith("knee"):
            q[:, j] = -0.6 * (1 + np.sin(phase + shift - 1.0))
        elif name.endswith("ankle"):
            q[:, j] = -0.1 * (1 + np.sin(phase + shift))
    p0, q0, _ = model.standing_pose()
    base = np.tile(p0, (n_steps, 1))
    base[:, 0] += speed * t
    quat = np.tile(q0, (n_steps, 1))
    act = 0.5 + 0.4 * np.sin(phase[:, None] + np.arange(model.n_joints)[None] * 1.0)
    contacts = np.full((n_steps, 8, 3), np.nan)
    contacts[:, 0] = base * [1, 1, 0] + [0, 0.1, 0]
    contacts[::2, 1] = base[::2] * [1, 1, 0] - [0, 0.1, 0]
    return trajectory.kinematic_trajectory(model, base, quat, q, act, dt, contacts)
