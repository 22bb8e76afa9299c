"""Forward kinematics and small 3-D helpers (Taichi funcs), reduced coordinates.

Spatial vectors are kept in world coordinates about the world origin O, as pairs of
3-vectors: a motion (twist) is (w, v_O) with v_O the velocity of the body point that
coincides with O; a force (wrench) is (n_O, f). A hinge with unit world axis ``a``
through the world point ``p`` has the motion subspace S = (a, p x a). Working in one
frame removes every per-joint frame transform from the mass-matrix and bias-force
recursions (as in MuJoCo and Genesis); float64 keeps the large moment arms about O
harmless for a biped that walks a few metres.

Generalised velocity layout (``qvel``, length n_dofs): for a floating base, [0:3] the
linear velocity of the base origin (world), [3:6] the base angular velocity (world),
then one rate per hinge (rad/s). For a welded base (n_base_dofs = 0) only the hinges.
"""

import taichi as ti

F = ti.f64  # float64 on the CPU: measured about as fast as f32 here (docs/physics.md)
vec3 = ti.types.vector(3, F)
vec4 = ti.types.vector(4, F)
mat3 = ti.types.matrix(3, 3, F)


@ti.func
def func_quat_to_mat(q):
    """Rotation matrix of a unit quaternion q = (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return mat3(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@ti.func
def func_skew(a):
    """The cross-product matrix [a]x, so that [a]x b = a x b."""
    return mat3([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@ti.func
def func_mat3_mul(a, b):
    """a @ b of 3x3 matrices, each entry computed as Taichi's ``@`` does (the same
    operations in the same order, so the same IEEE bits), but written out: Taichi's own
    builds its result element by element and took a quarter of the kernel's AST
    transform (issue 22, the warm start)."""
    zero = a[0, 0] * b[0, 0] * 0.0
    return mat3(
        [
            [
                zero + a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
                for j in ti.static(range(3))
            ]
            for i in ti.static(range(3))
        ]
    )


@ti.func
def func_mat3_vec(a, v):
    """a @ v (3x3 by 3), as func_mat3_mul: Taichi's operations, written out."""
    zero = a[0, 0] * v[0] * 0.0
    return vec3(
        [zero + a[i, 0] * v[0] + a[i, 1] * v[1] + a[i, 2] * v[2] for i in ti.static(range(3))]
    )


@ti.func
def func_axis_angle_mat(a, angle):
    """Rotation by ``angle`` rad about the unit axis ``a`` (Rodrigues)."""
    c, s = ti.cos(angle), ti.sin(angle)
    k = func_skew(a)
    return ti.Matrix.identity(F, 3) + s * k + (1.0 - c) * func_mat3_mul(k, k)


@ti.func
def func_quat_mul(a, b):
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    return vec4(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )


@ti.func
def func_quat_integrate(q, w, dt):
    """q advanced by the world angular velocity w (rad/s) over dt: exp(w dt / 2) * q."""
    theta = w.norm() * dt
    dq = vec4(1.0, 0.0, 0.0, 0.0)
    if theta > 1e-12:
        axis = w / w.norm()
        s = ti.sin(0.5 * theta)
        dq = vec4(ti.cos(0.5 * theta), axis[0] * s, axis[1] * s, axis[2] * s)
    out = func_quat_mul(dq, q)
    return out / out.norm()


@ti.func
def func_forward_kinematics(model: ti.template(), state: ti.template(), i_e):
    """Body frames, centres of mass, world inertias and motion subspaces of biped i_e.

    Reads state.base_pos, base_quat, joint_q; writes state.xpos, xrot, xcom, xinert
    ([i_e, i_b]) and state.dof_a, dof_u ([i_e, i_dof], the world motion subspace
    S = (dof_a, dof_u) of every DoF). Body b >= 1 is moved by joint b - 1.

    The loop over bodies is dynamic on purpose: unrolled field accesses make Taichi's
    compile time grow faster than linearly (measured: 38 s for this func unrolled).
    """
    nbd = ti.static(model.n_base_dofs)
    rot0 = func_quat_to_mat(state.base_quat[i_e])
    state.xrot[i_e, 0] = rot0
    state.xpos[i_e, 0] = state.base_pos[i_e]
    for i_b in range(1, model.n_bodies):
        par = model.body_parent_f[i_b]
        i_j = i_b - 1
        r_par = state.xrot[i_e, par]
        rot = func_mat3_mul(
            func_mat3_mul(r_par, model.body_rot[i_b]),
            func_axis_angle_mat(model.joint_axis[i_j], state.joint_q[i_e, i_j]),
        )
        pos = state.xpos[i_e, par] + func_mat3_vec(r_par, state.body_pos[i_e, i_b])
        a = func_mat3_vec(rot, model.joint_axis[i_j])
        state.dof_a[i_e, nbd + i_j] = a
        state.dof_u[i_e, nbd + i_j] = pos.cross(a)
        state.xrot[i_e, i_b] = rot
        state.xpos[i_e, i_b] = pos
    for i_b in range(model.n_bodies):
        rot = state.xrot[i_e, i_b]
        state.xcom[i_e, i_b] = state.xpos[i_e, i_b] + func_mat3_vec(rot, state.body_com[i_e, i_b])
        state.xinert[i_e, i_b] = func_mat3_mul(
            func_mat3_mul(rot, state.body_inertia[i_e, i_b]), rot.transpose()
        )
    if ti.static(nbd == 6):
        p0 = state.xpos[i_e, 0]
        for k in range(3):
            e = vec3(ti.cast(k == 0, F), ti.cast(k == 1, F), ti.cast(k == 2, F))
            state.dof_a[i_e, k] = vec3(0.0)
            state.dof_u[i_e, k] = e
            state.dof_a[i_e, 3 + k] = e
            state.dof_u[i_e, 3 + k] = p0.cross(e)


@ti.func
def func_body_twists(model: ti.template(), state: ti.template(), i_e):
    """World twists (w, v_O) of every body for the generalised velocity state.qvel.

    Writes state.twist_w / twist_v [i_e, i_b] (rad/s, m/s). Needs the motion subspaces
    from func_forward_kinematics.
    """
    nbd = ti.static(model.n_base_dofs)
    w0 = vec3(0.0)
    v0 = vec3(0.0)
    for k in range(nbd):
        w0 += state.dof_a[i_e, k] * state.qvel[i_e, k]
        v0 += state.dof_u[i_e, k] * state.qvel[i_e, k]
    state.twist_w[i_e, 0] = w0
    state.twist_v[i_e, 0] = v0
    for i_b in range(1, model.n_bodies):
        par = model.body_parent_f[i_b]
        d = nbd + i_b - 1
        qd = state.qvel[i_e, d]
        state.twist_w[i_e, i_b] = state.twist_w[i_e, par] + state.dof_a[i_e, d] * qd
        state.twist_v[i_e, i_b] = state.twist_v[i_e, par] + state.dof_u[i_e, d] * qd
