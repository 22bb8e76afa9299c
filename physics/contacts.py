"""Geom-versus-ground-plane contacts: candidate points (NumPy) and detection (Taichi).

Every geom is reduced to candidate points with a radius (box corners, cylinder end-rim
points, capsule end-sphere centres, the sphere's centre), and only points on the convex
hull of a body's candidates are kept: a plane can only touch a rigid body's hull, so the
inner corners of the concave sole (and the shared corners of its segments) never make
contacts. That keeps a foot at 28 candidates instead of 48.

The ground is one plane or a profile of planes along x (``physics.ground``): plane k has
unit normal ``n_k`` (the 8.6 degree slope rises along +x: n = (-sin s, 0, cos s)) and
offset ``d_k``. The solid ground is the union of the half-spaces under the planes, so
the air is the intersection of the half-spaces above them: each plane is a constraint
of its own, and a candidate makes one contact per plane it is near, with separation
``dist = n_k . p - d_k - radius`` (with one plane through the origin, ``n . p - radius``).
Far from a corner only one plane is near; in a valley a point may touch both. A
(candidate, plane) pair is an active contact when its separation is below the contact
margin (``physics.contact_margin``, 2 mm) now or, with ``physics.speculative_contacts``
(the default), would be after one free step (speculative contact: a row with a positive
separation only forbids closing the gap faster than dist / dt, so a fast foot stops at
the surface instead of sinking one step deep into it). ODE's reading is margin 0 and no
look-ahead: a point is a contact only once it penetrates at the start of a step, so a
foot swung into the ground sinks for one step and is pushed out by the ERP (issue 23).
"""

import numpy as np
import taichi as ti

from physics.kinematics import F
from physics.model import BipedModel, geom_sample_points

N_RIM_POINTS = 8  # per cylinder end: an octagon, at most r (1 - cos 22.5 deg) = 3.8 mm off
ERR_CONTACT_OVERFLOW = 4


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5**0.5) * k
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def _raw_points(model: BipedModel):
    """Every geom's sample points, in geom order: (body (k,) int, points (k, 3) m in the
    body frame, radii (k,) m)."""
    bodies, points, radii = [], [], []
    for g in range(len(model.geom_body)):
        for p, r in geom_sample_points(
            model.geom_type[g],
            model.geom_pos[g],
            model.geom_quat[g],
            model.geom_size[g],
            n_rim=N_RIM_POINTS,
        ):
            bodies.append(int(model.geom_body[g]))
            points.append(p)
            radii.append(r)
    return np.array(bodies, int), np.array(points).reshape(-1, 3), np.array(radii)


def candidate_index(model: BipedModel, n_dirs: int = 6000) -> np.ndarray:
    """Which of ``_raw_points(model)`` are the candidates, body by body: each point once
    (the first of points that coincide), and only those on the body's convex hull (the
    support in one of ``n_dirs`` sampled directions), or all of them when the model was
    built with ``contact_points="all"``."""
    body, pts, rad = _raw_points(model)
    hull_only = model.params.get("contact_points", "hull") == "hull"
    dirs = _fibonacci_sphere(n_dirs)
    out = []
    for i_b in range(model.n_bodies):
        kept: list[int] = []
        for i in np.flatnonzero(body == i_b):
            q = pts[kept]  # a point seen before: np.allclose's test against each kept one
            near = np.abs(q - pts[i]) <= 1e-9 + 1e-5 * np.abs(q)
            if not (near.all(axis=1) & (np.abs(rad[kept] - rad[i]) < 1e-12)).any():
                kept.append(int(i))
        idx = np.array(kept, int)
        if hull_only and len(idx):
            support = pts[idx] @ dirs.T + rad[idx, None]
            idx = idx[(support >= support.max(0, keepdims=True) - 1e-10).any(1)]
        out.append(idx)
    return np.concatenate(out) if out else np.zeros(0, int)


def contact_candidates(model: BipedModel, index: np.ndarray | None = None):
    """Candidate contact points of a model: ``candidate_index``'s, or those of ``index``
    (a template's ``candidate_index``: a body of another morphology, whose sample points
    coincide where its template's do, keeps the same candidates in the same order;
    ValueError if its geoms give another number of sample points).

    Returns:
        (cand_body (k,) int32, cand_pos (k, 3) m in the body frame, cand_radius (k,) m).
    """
    body, pts, rad = _raw_points(model)
    if index is None:
        index = candidate_index(model)
    elif len(index) and index.max() >= len(body):
        raise ValueError(f"{len(body)} sample points, fewer than the template's")
    return body[index].astype(np.int32), pts[index], rad[index]


@ti.func
def func_contact_id(model: ti.template(), i_k, plane):
    """The warm-start row of candidate i_k against ground plane ``plane``."""
    return plane * model.n_cand + i_k


@ti.func
def func_ground_separation(params: ti.template(), p):
    """(separation m, plane index) of world point ``p`` from the ground: the smallest
    ``n_k . p - d_k`` and the k that attains it (the first on a tie)."""
    sep = params.plane_normal[0].dot(p) - params.plane_offset[0]
    plane = 0
    for k in range(1, params.n_planes[None]):
        d = params.plane_normal[k].dot(p) - params.plane_offset[k]
        if d < sep:
            sep = d
            plane = k
    return sep, plane


@ti.func
def func_contacts(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Detect the active contacts of biped i_e.

    Needs body frames and twists (func_forward_kinematics, func_body_twists). Writes
    state.n_contacts[i_e], and for i_c < n_contacts: contact_cand (candidate index),
    contact_pos (world point on the body surface, m), contact_dist (separation, m,
    negative when penetrating), contact_plane (the ground plane touched). Zeroes the
    warm-start impulses of inactive (candidate, plane) pairs. When more than max_contacts are active
    the ones with the largest min(dist, dist_next) are dropped; losing a penetrating one
    sets state.errno[i_e] = ERR_CONTACT_OVERFLOW.
    """
    dt = params.dt[None]
    gravity = params.gravity[None]
    margin = params.contact_margin[None]
    speculative = params.speculative_contacts[None]
    n_c = 0
    for i_k in range(model.n_cand):
        i_b = model.cand_body[i_k]
        rot = state.xrot[i_e, i_b]
        p = state.xpos[i_e, i_b] + rot @ state.cand_pos[i_e, i_k]
        radius = state.cand_radius[i_e, i_k]
        for plane in range(params.n_planes[None]):
            normal = params.plane_normal[plane]
            dist = normal.dot(p) - params.plane_offset[plane] - radius
            p_surf = p - radius * normal
            vel = state.twist_v[i_e, i_b] + state.twist_w[i_e, i_b].cross(p_surf)
            dist_next = dist + dt * normal.dot(vel) + dt * dt * normal.dot(gravity)
            key = dist
            if speculative:
                key = ti.min(dist, dist_next)
            i_w = func_contact_id(model, i_k, plane)
            if key < margin:
                slot = -1
                if n_c < state.max_contacts:
                    slot = n_c
                    n_c += 1
                else:
                    # Full: evict the contact least likely to touch, if this one is likelier.
                    worst = ti.cast(-1e30, F)
                    w_slot = 0
                    for i_c in range(state.max_contacts):
                        if state.contact_key[i_e, i_c] > worst:
                            worst = state.contact_key[i_e, i_c]
                            w_slot = i_c
                    if worst > key:
                        slot = w_slot
                        if state.contact_dist[i_e, slot] < 0.0:
                            state.errno[i_e] = ERR_CONTACT_OVERFLOW  # a penetrating one is lost
                        evicted = func_contact_id(
                            model, state.contact_cand[i_e, slot], state.contact_plane[i_e, slot]
                        )
                        for k in ti.static(range(3)):
                            state.cand_lambda[i_e, evicted, k] = 0.0
                    elif dist < 0.0:
                        state.errno[i_e] = ERR_CONTACT_OVERFLOW
                if slot >= 0:
                    state.contact_cand[i_e, slot] = i_k
                    state.contact_pos[i_e, slot] = p_surf
                    state.contact_dist[i_e, slot] = dist
                    state.contact_key[i_e, slot] = key
                    state.contact_plane[i_e, slot] = plane
            else:
                for k in ti.static(range(3)):
                    state.cand_lambda[i_e, i_w, k] = 0.0
    state.n_contacts[i_e] = n_c
