"""Joint-space dynamics (Taichi funcs): mass matrix, its Cholesky factor, bias forces.

Equation of motion in reduced coordinates: M(q) qacc + C(q, qvel) = tau + J^T lambda.

- M by the composite-rigid-body algorithm (Featherstone, RBDA ch. 6) with world-frame
  spatial inertias, so a composite inertia is a plain sum: (mass m, first moment h = m c,
  rotational inertia about O).
- C (gravity, Coriolis and centrifugal terms) by recursive Newton-Euler with qacc = 0
  and the root given the fictitious acceleration -g.
- M = L L^T by Cholesky; L is reused for every M^-1 J^T column the solver needs.

Matrices live in per-biped scratch fields ([i_e, i, j]) and the loops are dynamic:
Taichi's compile time grows faster than linearly with unrolled field accesses, and
these O(n^2) / O(n^3) passes run once per step, so they are not the hot loop (the
PGS sweep is; see physics/solver.py). Conventions: physics/kinematics.py.
"""

import taichi as ti

from physics.kinematics import F, func_mat3_vec, vec3


@ti.func
def func_spatial_inertia_apply(m, h, rot_o, a, u):
    """Force (n, f) = I_O (a, u) for a spatial inertia given by (m, h = m c, rot_o)."""
    n = func_mat3_vec(rot_o, a) + h.cross(u)
    f = m * u - h.cross(a)
    return n, f


@ti.func
def func_rot_inertia_origin(m, c, inert_c):
    """Rotational inertia about the world origin: I_c + m (c.c 1 - c c^T)."""
    return inert_c + m * (c.dot(c) * ti.Matrix.identity(F, 3) - c.outer_product(c))


@ti.func
def func_mass_matrix(model: ti.template(), state: ti.template(), i_e):
    """Joint-space mass matrix into state.mass_matrix[i_e, i, j] (kg, kg m, kg m^2).

    Uses state.subtree_mass / subtree_first_moment / subtree_inertia [i_e, i_b] for
    the composite inertias.
    """
    for i_b in range(model.n_bodies):
        m = state.body_mass[i_e, i_b]
        c = state.xcom[i_e, i_b]
        state.subtree_mass[i_e, i_b] = m
        state.subtree_first_moment[i_e, i_b] = m * c
        state.subtree_inertia[i_e, i_b] = func_rot_inertia_origin(m, c, state.xinert[i_e, i_b])
    for k in range(model.n_bodies - 1):
        i_b = model.n_bodies - 1 - k
        par = model.body_parent_f[i_b]
        state.subtree_mass[i_e, par] += state.subtree_mass[i_e, i_b]
        state.subtree_first_moment[i_e, par] += state.subtree_first_moment[i_e, i_b]
        state.subtree_inertia[i_e, par] += state.subtree_inertia[i_e, i_b]
    for i in range(model.n_dofs):
        i_b = model.dof_body_f[i]
        n, f = func_spatial_inertia_apply(
            state.subtree_mass[i_e, i_b],
            state.subtree_first_moment[i_e, i_b],
            state.subtree_inertia[i_e, i_b],
            state.dof_a[i_e, i],
            state.dof_u[i_e, i],
        )
        for j in range(i + 1):
            # M[i, j] = S_j . (I_c(body i) S_i) where DoF j moves body(i), else 0.
            val = ti.cast(0.0, F)
            if model.dof_mask[i_b, j] > 0.0:
                val = state.dof_a[i_e, j].dot(n) + state.dof_u[i_e, j].dot(f)
            state.mass_matrix[i_e, i, j] = val
            state.mass_matrix[i_e, j, i] = val
        if i >= ti.static(model.n_base_dofs):
            # Rotor inertia (MuJoCo's armature) of the hinge's motor: keeps the 30 g feet
            # from making the free-joint system stiff when a motor saturates.
            state.mass_matrix[i_e, i, i] += model.joint_armature[i - ti.static(model.n_base_dofs)]


@ti.func
def func_cholesky(state: ti.template(), src: ti.template(), i_e, n):
    """Lower Cholesky factor of src[i_e] (n x n, SPD) into state.chol[i_e] (n^3/6 flops)."""
    for j in range(n):
        s = src[i_e, j, j]
        for k in range(j):
            s -= state.chol[i_e, j, k] * state.chol[i_e, j, k]
        d = ti.sqrt(ti.max(s, 1e-300))
        state.chol[i_e, j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            t = src[i_e, i, j]
            for k in range(j):
                t -= state.chol[i_e, i, k] * state.chol[i_e, j, k]
            state.chol[i_e, i, j] = t * inv


@ti.func
def func_cholesky_solve(state: ti.template(), i_e, x: ti.template(), r, n):
    """In place x[i_e, r, :] <- (L L^T)^-1 x[i_e, r, :] with L = state.chol[i_e]."""
    for i in range(n):
        s = x[i_e, r, i]
        for k in range(i):
            s -= state.chol[i_e, i, k] * x[i_e, r, k]
        x[i_e, r, i] = s / state.chol[i_e, i, i]
    for t in range(n):
        i = n - 1 - t
        s = x[i_e, r, i]
        for k in range(i + 1, n):
            s -= state.chol[i_e, k, i] * x[i_e, r, k]
        x[i_e, r, i] = s / state.chol[i_e, i, i]


@ti.func
def func_motion_cross(w, v, w2, v2):
    """(w, v) x_m (w2, v2): the spatial motion cross product."""
    return w.cross(w2), w.cross(v2) + v.cross(w2)


@ti.func
def func_force_cross(w, v, n, f):
    """(w, v) x_f (n, f): the spatial force cross product."""
    return w.cross(n) + v.cross(f), w.cross(f)


@ti.func
def func_bias_forces(model: ti.template(), state: ti.template(), i_e, gravity):
    """Bias forces C(q, qvel) (N, N m) into state.qfrc_bias[i_e, 0, :] by Newton-Euler, less
    the applied hinge torques ``state.joint_applied``.

    Args:
        gravity: vec3, m/s^2 (world).
    Reads the body twists (func_body_twists); uses state.acc_w/acc_v and
    state.subtree_bias_torque/subtree_bias_force [i_e, i_b] as scratch.
    """
    nbd = ti.static(model.n_base_dofs)
    for i_b in range(model.n_bodies):
        w = state.twist_w[i_e, i_b]
        v = state.twist_v[i_e, i_b]
        aw = vec3(0.0)
        av = -gravity  # fictitious upward acceleration of the root carries gravity
        if i_b == 0:
            if ti.static(nbd == 6):
                lin = vec3(state.qvel[i_e, 0], state.qvel[i_e, 1], state.qvel[i_e, 2])
                ang = vec3(state.qvel[i_e, 3], state.qvel[i_e, 4], state.qvel[i_e, 5])
                # Base S columns move with the base origin: d/dt S qvel = (0, v_b x w).
                av += lin.cross(ang)
        else:
            par = model.body_parent_f[i_b]
            d = nbd + i_b - 1
            qd = state.qvel[i_e, d]
            cw, cv = func_motion_cross(w, v, state.dof_a[i_e, d] * qd, state.dof_u[i_e, d] * qd)
            aw = state.acc_w[i_e, par] + cw
            av = state.acc_v[i_e, par] + cv
        state.acc_w[i_e, i_b] = aw
        state.acc_v[i_e, i_b] = av
        m = state.body_mass[i_e, i_b]
        c = state.xcom[i_e, i_b]
        h = m * c
        rot_o = func_rot_inertia_origin(m, c, state.xinert[i_e, i_b])
        n_a, f_a = func_spatial_inertia_apply(m, h, rot_o, aw, av)
        n_v, f_v = func_spatial_inertia_apply(m, h, rot_o, w, v)
        n_x, f_x = func_force_cross(w, v, n_v, f_v)
        state.subtree_bias_torque[i_e, i_b] = n_a + n_x
        state.subtree_bias_force[i_e, i_b] = f_a + f_x
    for k in range(model.n_bodies - 1):
        i_b = model.n_bodies - 1 - k
        par = model.body_parent_f[i_b]
        state.subtree_bias_torque[i_e, par] += state.subtree_bias_torque[i_e, i_b]
        state.subtree_bias_force[i_e, par] += state.subtree_bias_force[i_e, i_b]
    for i in range(model.n_dofs):
        i_b = model.dof_body_f[i]
        state.qfrc_bias[i_e, 0, i] = state.dof_a[i_e, i].dot(
            state.subtree_bias_torque[i_e, i_b]
        ) + state.dof_u[i_e, i].dot(state.subtree_bias_force[i_e, i_b])
    # Applied hinge torques (state.joint_applied, N m) enter as negative bias: M qacc = -bias.
    for i_j in range(model.n_joints):
        state.qfrc_bias[i_e, 0, ti.static(model.n_base_dofs) + i_j] -= state.joint_applied[i_e, i_j]
