"""Gait analysis: tell a walker from a lunge (issue: walkers; Santos & Campo 2012, Sect. 7).

Reads one replayed episode (``runner.measure.trajectory.BipedTrajectory``: per physics step the
body frames, the COM, the contact points and the node outputs) and measures the gait:

- episode length and forward distance (the COM along the ground's walking direction);
- per foot, the frames in contact (a contact point whose lateral position is nearer that
  foot's ankle than the other's), the *touchdowns* (contact after at least
  ``MIN_SWING_STEPS`` frames off the ground) and the *steps*: touchdowns that land ahead
  of the other foot by more than ``OVERTAKE_M`` (a trailing foot's touch or a long sole
  rocking back onto its heel is no step);
- whether the steps alternate between the feet and the feet overtake each other
  (the sign of their forward separation changes by more than ``OVERTAKE_M``);
- stride length (forward travel of a foot between its own touchdowns), cadence
  (touchdowns per minute) and duty factor (fraction of the episode a foot is in contact);
- the network's hip period: the dominant period of the left hip node, in physics steps.

and classifies it as exactly one of (``classify``):

- **walker**: all of the episode inside the height band, at least ``walker_steps``
  alternating steps (consecutive steps by different feet, plus one), and at least
  ``walker_distance`` forward;
- **shuffler**: all of the episode in the band, short of a walker;
- **lunger**: the episode ended early (the band), after at least ``lunge_distance``;
- **faller**: the episode ended early, short of that.
"""

from __future__ import annotations

import numpy as np

from runner.measure import analysis

MIN_SWING_STEPS = 3  # a foot off the ground this many steps before a contact: a touchdown
OVERTAKE_M = 0.01  # m: forward separation of the feet that counts as one foot ahead
GAIT_CLASSES = ("walker", "shuffler", "lunger", "faller")


def foot_contacts(traj, model) -> np.ndarray | None:
    """[T+1, 2] bool: left and right foot in contact at each frame, or None for a body
    without two feet. A contact point belongs to the foot whose ankle is nearer along
    the body's lateral axis (world y; the walk is along x)."""
    names = list(model.body_name)
    if "left_foot" not in names or "right_foot" not in names:
        return None
    i_l, i_r = names.index("left_foot"), names.index("right_foot")
    y_l = traj.body_pos[:, i_l, 1][:, None]
    y_r = traj.body_pos[:, i_r, 1][:, None]
    n = traj.contact_pos.shape[1]
    valid = np.arange(n)[None, :] < traj.contact_count[:, None]
    cy = traj.contact_pos[:, :, 1]
    left = np.abs(cy - y_l) < np.abs(cy - y_r)
    return np.stack([(valid & left).any(1), (valid & ~left).any(1)], axis=1)


def touchdowns(contact: np.ndarray) -> list[int]:
    """Frames where a foot lands after ``MIN_SWING_STEPS`` frames or more in the air."""
    out, air = [], 0
    for t, c in enumerate(contact):
        if c:
            if air >= MIN_SWING_STEPS and t > 0:
                out.append(t)
            air = 0
        else:
            air += 1
    return out


def _alternations(steps: list[tuple[int, int]]) -> int:
    """Consecutive steps (time-ordered (frame, foot)) taken by different feet."""
    return sum(1 for (_, a), (_, b) in zip(steps, steps[1:], strict=False) if a != b)


def _overtakes(ahead: np.ndarray) -> int:
    """Sign changes of the left-minus-right forward separation beyond OVERTAKE_M."""
    sign, n = 0, 0
    for d in ahead:
        s = 1 if d > OVERTAKE_M else (-1 if d < -OVERTAKE_M else 0)
        if s and sign and s != sign:
            n += 1
        if s:
            sign = s
    return n


def forward_axis(slope_deg: float) -> np.ndarray:
    """The ground's walking direction (world, unit): +x tilted up the slope."""
    a = np.deg2rad(slope_deg)
    return np.array([np.cos(a), 0.0, np.sin(a)])


def foot_forward(traj, model, forward: np.ndarray) -> np.ndarray:
    """[T+1, 2] m: the left and right foot bodies' positions along ``forward``."""
    names = list(model.body_name)
    feet = [names.index("left_foot"), names.index("right_foot")]
    return traj.body_pos[:, feet, :] @ forward


def step_events(contact: np.ndarray, foot_fwd: np.ndarray) -> list[tuple[int, int]]:
    """The steps, time-ordered (frame, foot 0 = left / 1 = right), from ``foot_contacts``
    and ``foot_forward``: touchdowns that land after a swing *ahead of the other foot* (a
    trailing foot's touch, or a sole rocking back onto its heel, lands behind and is no
    step)."""
    steps = []
    for k in range(2):
        steps += [(t, k) for t in touchdowns(contact[:, k])
                  if foot_fwd[t, k] - foot_fwd[t, 1 - k] > OVERTAKE_M]  # fmt: skip
    return sorted(steps)


def measure(traj, model, *, dt: float, slope_deg: float, in_band_whole: bool) -> dict:
    """The gait numbers of one episode (see the module docstring); JSON-ready."""
    forward = forward_axis(slope_deg)
    n_frames = len(traj.com)
    duration = (n_frames - 1) * dt
    com_fwd = traj.com @ forward
    out = {
        "duration_s": float(duration),
        "distance_m": float(com_fwd[-1] - com_fwd[0]) if n_frames else 0.0,
        "in_band_whole_episode": bool(in_band_whole),
        "steps_left": 0,
        "steps_right": 0,
        "alternating_steps": 0,
        "alternating": False,
        "overtakes": 0,
        "stride_m": None,
        "cadence_per_min": 0.0,
        "duty_factor": None,
        "hip_period_steps": None,
    }
    hip = left_hip(model)
    if hip is not None and n_frames > 8:
        period, _ = analysis.dominant_period(traj.activation[1:, hip], 1.0)
        out["hip_period_steps"] = None if np.isnan(period) else float(period)
    contact = foot_contacts(traj, model)
    if contact is None or n_frames < 2:
        return out
    foot_fwd = foot_forward(traj, model, forward)
    steps = step_events(contact, foot_fwd)
    strides = []
    for k in range(2):
        td = [t for t, foot in steps if foot == k]
        strides += list(np.diff(foot_fwd[td, k])) if len(td) > 1 else []
    alternations = _alternations(steps)
    out["steps_left"] = sum(1 for _, k in steps if k == 0)
    out["steps_right"] = sum(1 for _, k in steps if k == 1)
    out["alternating_steps"] = alternations + 1 if steps else 0
    out["alternating"] = bool(
        min(out["steps_left"], out["steps_right"]) >= 2 and alternations >= 0.8 * (len(steps) - 1)
    )
    out["overtakes"] = _overtakes(foot_fwd[:, 0] - foot_fwd[:, 1])
    out["stride_m"] = float(np.mean(strides)) if strides else None
    out["cadence_per_min"] = float(len(steps) / duration * 60.0) if duration > 0 else 0.0
    out["duty_factor"] = float(contact[1:].mean())
    return out


def classify(
    gait: dict, *, walker_distance: float, walker_steps: int, lunge_distance: float
) -> str:
    """One of GAIT_CLASSES for the numbers of ``measure``."""
    if gait["in_band_whole_episode"]:
        if gait["alternating_steps"] >= walker_steps and gait["distance_m"] >= walker_distance:
            return "walker"
        return "shuffler"
    return "lunger" if gait["distance_m"] >= lunge_distance else "faller"


def left_hip(model) -> int | None:
    names = list(model.joint_name)
    for i, name in enumerate(names):
        if "hip" in name and "left" in name:
            return i
    return None


def counts(classes: list[str]) -> dict[str, int]:
    """How many of each gait class (every class listed, zeros included)."""
    return {c: sum(1 for x in classes if x == c) for c in GAIT_CLASSES}
