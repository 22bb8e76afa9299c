"""Geom-versus-ground contacts: candidate points (NumPy) and detection (Taichi).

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

Stairs (``physics.ground.Stairs``) give each candidate two surface slots instead of one
per plane: the tread under it and the riser or edge of the step ahead, each with its own
normal (an edge's runs from the edge to the point), found by ``func_surface``. A contact
stores its normal, so the solver's rows follow whichever surface it touches, and its
warm start is kept per (candidate, slot).
"""

import numpy as np
import taichi as ti

from physics.ground import KIND_PLANES
from physics.kinematics import F, func_mat3_vec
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
def func_contact_id(model: ti.template(), i_k, slot):
    """The warm-start row of candidate i_k against its surface slot ``slot``."""
    return slot * model.n_cand + i_k


@ti.func
def func_surface(params: ti.template(), p, slot):
    """(active i32, unit normal into the air, n . p - d m) of world point ``p``'s surface
    ``slot`` < params.n_surfaces: plane ``slot`` of a profile, or for stairs slot 0 the
    tread of p's column and slot 1 the step ahead's riser or edge (``physics.ground``);
    inactive where p has no step ahead."""
    active = 1
    normal = ti.Vector([0.0, 0.0, 1.0], F)
    dist = ti.cast(0.0, F)
    if params.ground_kind[None] == KIND_PLANES:
        normal = params.plane_normal[slot]
        dist = normal.dot(p) - params.plane_offset[slot]
    else:
        first, rise, run, count = params.stairs[None]
        x, z = p[0], p[2]
        j = ti.min(ti.max(ti.floor((x - first) / run), -1.0), count - 1.0)
        if j >= 0.0 and z < (j + 1.0) * rise and x - (first + j * run) < (j + 1.0) * rise - z:
            j -= 1.0  # sunk behind a riser, nearer it than the tread: pushed back out
        if slot == 0:
            dist = z - (j + 1.0) * rise
        elif j + 1.0 < count:
            ax, hz = first + (j + 1.0) * run, (j + 2.0) * rise
            if z >= hz:  # above the next tread: its edge, a ridge touched as a line
                dx, dz = x - ax, z - hz
                dist = ti.sqrt(dx * dx + dz * dz)
                normal = ti.Vector([-ti.sqrt(0.5), 0.0, ti.sqrt(0.5)], F)
                if dist > 1e-12:
                    normal = ti.Vector([dx / dist, 0.0, dz / dist], F)
            else:
                dist = ax - x
                normal = ti.Vector([-1.0, 0.0, 0.0], F)
        else:
            active = 0
    return active, normal, dist


@ti.func
def func_ground_separation(params: ti.template(), p):
    """(separation m, unit normal) of world point ``p`` from the ground: the smallest
    distance of its active surfaces (the first on a tie) and that surface's normal."""
    _, normal, sep = func_surface(params, p, 0)
    for k in range(1, params.n_surfaces[None]):
        active, n_k, d = func_surface(params, p, k)
        if active != 0 and d < sep:
            sep = d
            normal = n_k
    return sep, normal


@ti.func
def func_contacts(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Detect the active contacts of biped i_e.

    Needs body frames and twists (func_forward_kinematics, func_body_twists). Writes
    state.n_contacts[i_e], and for i_c < n_contacts: contact_cand (candidate index),
    contact_pos (world point on the body surface, m), contact_dist (separation, m,
    negative when penetrating), contact_slot (the surface slot touched) and
    contact_normal. Zeroes the warm-start impulses of inactive (candidate, slot) pairs.
    When more than max_contacts are active the ones with the largest min(dist, dist_next)
    are dropped; losing a penetrating one sets state.errno[i_e] = ERR_CONTACT_OVERFLOW.
    """
    dt = params.dt[None]
    gravity = params.gravity[None]
    margin = params.contact_margin[None]
    speculative = params.speculative_contacts[None]
    n_c = 0
    for i_k in range(model.n_cand):
        i_b = model.cand_body[i_k]
        rot = state.xrot[i_e, i_b]
        p = state.xpos[i_e, i_b] + func_mat3_vec(rot, state.cand_pos[i_e, i_k])
        radius = state.cand_radius[i_e, i_k]
        for slot in range(params.n_surfaces[None]):
            active, normal, to_surface = func_surface(params, p, slot)
            dist = to_surface - radius
            p_surf = p - radius * normal
            vel = state.twist_v[i_e, i_b] + state.twist_w[i_e, i_b].cross(p_surf)
            dist_next = dist + dt * normal.dot(vel) + dt * dt * normal.dot(gravity)
            key = dist
            if speculative:
                key = ti.min(dist, dist_next)
            i_w = func_contact_id(model, i_k, slot)
            if active != 0 and key < margin:
                at = -1
                if n_c < state.max_contacts:
                    at = n_c
                    n_c += 1
                else:
                    # Full: evict the contact least likely to touch, if this one is likelier.
                    worst = ti.cast(-1e30, F)
                    w_at = 0
                    for i_c in range(state.max_contacts):
                        if state.contact_key[i_e, i_c] > worst:
                            worst = state.contact_key[i_e, i_c]
                            w_at = i_c
                    if worst > key:
                        at = w_at
                        if state.contact_dist[i_e, at] < 0.0:
                            state.errno[i_e] = ERR_CONTACT_OVERFLOW  # a penetrating one is lost
                        evicted = func_contact_id(
                            model, state.contact_cand[i_e, at], state.contact_slot[i_e, at]
                        )
                        for k in ti.static(range(3)):
                            state.cand_lambda[i_e, evicted, k] = 0.0
                    elif dist < 0.0:
                        state.errno[i_e] = ERR_CONTACT_OVERFLOW
                if at >= 0:
                    state.contact_cand[i_e, at] = i_k
                    state.contact_pos[i_e, at] = p_surf
                    state.contact_dist[i_e, at] = dist
                    state.contact_key[i_e, at] = key
                    state.contact_slot[i_e, at] = slot
                    state.contact_normal[i_e, at] = normal
            else:
                for k in ti.static(range(3)):
                    state.cand_lambda[i_e, i_w, k] = 0.0
    state.n_contacts[i_e] = n_c
