"""Constraint solver, integrator and the per-biped step (Taichi funcs).

One step of biped i_e (semi-implicit Euler, velocity-level constraints):

    func_forward_kinematics -> func_contacts -> func_mass_matrix (+ bias forces)
    -> func_solve_constraints -> func_integrate

The constraints are solved in joint space, on reduced coordinates, so no joint ever
drifts apart and the 130:1 thigh/foot mass ratio only enters through the joint-space
mass matrix. func_solve_constraints runs up to MOTOR_ROUNDS active-set rounds over the
motors (ODE's velocity motor: a target rate, |torque| <= max_torque):

1. A motor that holds (MODE_HOLD) is solved exactly: its DoF takes its target rate and
   leaves the system (func_masked_system). The free DoFs F (the base and the joints
   whose motor is saturated, MODE_SAT, or off, MODE_OFF) remain, with the block M_FF.
2. Rows on the free DoFs (func_build_rows), in this order: the saturated motors (J = e_j,
   b = target rate, |lambda| <= max_torque dt); the limits of the joints not held
   (unilateral, speculative within LIMIT_MARGIN); the contacts: a normal row
   (lambda >= 0) along the normal of the ground surface it touches, then two friction
   rows along that surface's tangents (n x y: up a slope, and +y), |lambda_t| <= mu
   lambda_n (a friction pyramid).
3. The rows are solved directly (physics/direct.py, func_direct_solve) when every motor
   holds, so that the free DoFs are the base's alone: the rows active last step are
   taken as softened equalities, one SPD system with active-set rounds; its answer
   stands when the active set settles with every impulse within its bounds. Otherwise
   projected Gauss-Seidel solves them (func_pgs: params.n_iter sweeps, config
   physics.iterations): in every round where a motor is saturated or off (every step of
   a biped whose motors are off, e.g. coupling.mapping = "spring"), and where the
   direct solve did not settle (PGS then starts from its impulses, clipped to their
   bounds). PGS is sequential impulses, as ODE's quickstep: with W_r = M_FF^-1 J_r^T
   (from the Cholesky factor, 0 on the held DoFs) and target velocity b_r, one update
   of row r is

    lambda_r <- clamp(lambda_r + (b_r - J_r v - c_r lambda_r) / (J_r W_r + cfm + c_r), lo_r, hi_r)
    v        <- v + W_r * delta lambda_r

   in the rows' order above (the last ones win where rows fight). c_r is a row's
   compliance: ``friction_cfm`` / dt for the friction rows (ODE's CFM of those rows,
   0 by default), 0 for the others; PGS converges to the soft rows' exact solution.
4. A held motor whose impulse leaves its bounds becomes a bounded row (MODE_SAT) and
   the next round solves the step again (func_update_motor_modes); the modes persist
   across steps, so one round is usual.

Penetration (and limit overshoot) is corrected softly: the normal row asks for a
separating velocity beta * (depth - slop) / dt (Baumgarte). Impulses are warm-started
from the previous step (contacts by candidate point, motors and limits by joint).
"""

import taichi as ti

from physics.contacts import func_contact_id, func_contacts
from physics.direct import (
    ROW_FRICTION,
    ROW_LIMIT_HI,
    ROW_LIMIT_LO,
    ROW_MOTOR,
    ROW_NORMAL,
    func_direct_solve,
)
from physics.dynamics import func_bias_forces, func_cholesky, func_cholesky_solve, func_mass_matrix
from physics.kinematics import (
    F,
    func_body_twists,
    func_forward_kinematics,
    func_quat_integrate,
    vec3,
)

LIMIT_MARGIN = 0.05  # rad: limit rows exist within this distance (speculative; else at 0)
VEL_BOUND = 1e3  # m/s or rad/s: any |qvel| above this is a blow-up
POS_BOUND = 1e4  # m: a base further than this from the origin is a blow-up
ERR_NAN = 1
ERR_VEL_BOUND = 2
ERR_POS_BOUND = 3

MODE_HOLD, MODE_SAT, MODE_OFF = 0, 1, 3  # motor active set
MOTOR_ROUNDS = 4  # active-set rounds per step (modes persist, so usually one)
MOTOR_RELEASE = 1e-3  # a saturated motor holds again once |lambda| < (1 - this) bound


@ti.func
def func_soft_target(dist, dt, beta, slop):
    """Target separating velocity of a unilateral row with separation ``dist``.

    dist >= 0 (speculative): allow closing at most dist / dt. dist < 0: push out at
    beta * (depth - slop) / dt (Baumgarte), with ``slop`` of penetration left alone so
    a resting contact does not jitter.
    """
    out = -dist / dt
    if dist < 0.0:
        out = beta * ti.max(-dist - slop, 0.0) / dt
    return out


@ti.func
def func_unit_row(model: ti.template(), state: ti.template(), i_e, r, dof, sign):
    """row_jac[i_e, r] = sign * e_dof."""
    for k in range(model.n_dofs):
        state.row_jac[i_e, r, k] = sign if k == dof else 0.0


@ti.func
def func_point_row(model: ti.template(), state: ti.template(), i_e, r, i_b, p, d):
    """row_jac[i_e, r] with J v = d . (velocity of the world point p fixed to body i_b)."""
    pd = p.cross(d)
    for k in range(model.n_dofs):
        val = ti.cast(0.0, F)
        if model.dof_mask[i_b, k] > 0.0:
            val = d.dot(state.dof_u[i_e, k]) + pd.dot(state.dof_a[i_e, k])
        state.row_jac[i_e, r, k] = val


@ti.func
def func_motor_setup(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Per joint: the motor's effective target rate and impulse bounds for this step.

    A target that would drive the joint through a limit is clamped to the limit's
    (speculative / Baumgarte) velocity, and the impulse may then grow without bound on
    the limit's side: the limit takes what the motor cannot. Writes state.mot_target,
    mot_lo, mot_hi; a motor with a zero torque bound is switched off (MODE_OFF).
    """
    dt = params.dt[None]
    beta, slop = params.beta[None], params.slop[None]
    speculative = params.speculative_limits[None]
    for i_j in range(model.n_joints):
        bound = state.joint_max_torque[i_e, i_j] * dt
        target = state.joint_target_vel[i_e, i_j]
        q = state.joint_q[i_e, i_j]
        d_lo = q - model.joint_limit_lo[i_j]
        d_hi = model.joint_limit_hi[i_j] - q
        v_lo = ti.cast(-1e30, F)
        v_hi = ti.cast(1e30, F)
        margin = ti.cast(0.0, F)
        if speculative:
            margin = LIMIT_MARGIN + dt * ti.abs(target)
        if d_lo < margin:
            v_lo = func_soft_target(d_lo, dt, beta, slop)
        if d_hi < margin:
            v_hi = -func_soft_target(d_hi, dt, beta, slop)
        lo, hi = -bound, bound
        t_eff = target
        if target > v_hi:
            t_eff = v_hi
            lo = -1e30
        if t_eff < v_lo:
            t_eff = v_lo
            hi = 1e30
            lo = -bound
        state.mot_target[i_e, i_j] = t_eff
        state.mot_lo[i_e, i_j] = lo
        state.mot_hi[i_e, i_j] = hi
        if bound <= 0.0:
            state.motor_mode[i_e, i_j] = MODE_OFF
        elif state.motor_mode[i_e, i_j] == MODE_OFF:
            state.motor_mode[i_e, i_j] = MODE_HOLD


@ti.func
def func_solve_free(
    state: ti.template(),
    i_e,
    src: ti.template(),
    src_r,
    dst: ti.template(),
    dst_r,
    nd: ti.template(),
):
    """dst[i_e, dst_r, :] = M_FF^-1 src[i_e, src_r, F] on the free DoFs F, 0 elsewhere.

    Uses the factor of the compact free-DoF matrix (func_masked_system); with every
    motor holding only the 6 base DoFs are free, so a solve costs 2 x 36 flops, not
    2 n^2.
    """
    nf = state.n_free[i_e]
    for a in range(nf):
        state.free_rhs[i_e, 0, a] = src[i_e, src_r, state.free_idx[i_e, a]]
    func_cholesky_solve(state, i_e, state.free_rhs, 0, nf)
    for k in range(nd):
        dst[i_e, dst_r, k] = 0.0
    for a in range(nf):
        dst[i_e, dst_r, state.free_idx[i_e, a]] = state.free_rhs[i_e, 0, a]


@ti.func
def func_masked_system(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Hold the unsaturated motors exactly and find the velocity that leaves the rest free.

    Held DoFs P (MODE_HOLD) take their target rate; the free DoFs F (the base and the
    saturated or switched-off joints; a saturated motor is a bounded row) follow from
        M_FF dv_F = -dt C_F - M_FP dv_P.
    Writes state.dof_free, free_idx / n_free, the factor of M_FF (state.chol) and
    state.vstart = qvel + dv (where the direct solve and PGS start).
    """
    nd = ti.static(model.n_dofs)
    nbd = ti.static(model.n_base_dofs)
    dt = params.dt[None]
    nf = 0
    for k in range(nd):
        free = 1
        dv = ti.cast(0.0, F)
        imp = ti.cast(0.0, F)
        if k >= nbd:
            i_j = k - nbd
            if state.motor_mode[i_e, i_j] == MODE_HOLD:
                free = 0
                dv = state.mot_target[i_e, i_j] - state.qvel[i_e, k]
        state.dof_free[i_e, k] = ti.cast(free, F)
        state.dof_dv[i_e, k] = dv
        state.dof_imp[i_e, k] = imp
        if free == 1:
            state.free_idx[i_e, nf] = k
            nf += 1
    state.n_free[i_e] = nf
    for a in range(nf):
        i = state.free_idx[i_e, a]
        for b in range(a + 1):
            state.mass_free[i_e, a, b] = state.mass_matrix[i_e, i, state.free_idx[i_e, b]]
    for i in range(nd):
        rhs = state.dof_imp[i_e, i] - dt * state.qfrc_bias[i_e, 0, i]
        for j in range(nd):
            rhs -= state.mass_matrix[i_e, i, j] * state.dof_dv[i_e, j]
        state.vstart[i_e, 0, i] = rhs
    func_cholesky(state, state.mass_free, i_e, nf)
    func_solve_free(state, i_e, state.vstart, 0, state.vstart, 0, nd)
    for k in range(nd):
        state.vstart[i_e, 0, k] += state.qvel[i_e, k] + state.dof_dv[i_e, k]


@ti.func
def func_finish_free_row(
    model: ti.template(), state: ti.template(), i_e, r, cfm, comp, kind, slot, lam0
):
    """Complete row r (Jacobian in state.row_jac): W = M_FF^-1 J_F^T (0 on held DoFs),
    1 / (J W + cfm + comp) (comp: the row's compliance), kind, slot and warm-start
    impulse. Returns r + 1."""
    nd = ti.static(model.n_dofs)
    func_solve_free(state, i_e, state.row_jac, r, state.row_w, r, nd)
    d = ti.cast(cfm, F)
    for k in range(nd):
        d += state.row_jac[i_e, r, k] * state.row_w[i_e, r, k]
    state.row_invd[i_e, r] = 1.0 / d
    if comp != 0.0:  # a branch, so that rigid rows keep their arithmetic under fast math
        state.row_invd[i_e, r] = 1.0 / (d + comp)
    state.row_kind[i_e, r] = kind
    state.row_slot[i_e, r] = slot
    state.row_lam[i_e, r] = lam0
    return r + 1


@ti.func
def func_build_rows(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Rows for saturated motors (|lambda| <= max_torque dt, target rate), the limits of
    joints not held by their motor, and the contacts.

    Needs func_masked_system. Returns the row count.
    """
    nbd = ti.static(model.n_base_dofs)
    dt = params.dt[None]
    beta, slop = params.beta[None], params.slop[None]
    cfm = params.cfm[None]
    speculative = params.speculative_limits[None]
    box = params.friction_box[None]
    friction_comp = params.friction_comp[None]
    r = 0
    for i_j in range(model.n_joints):
        if state.motor_mode[i_e, i_j] == MODE_SAT:
            func_unit_row(model, state, i_e, r, nbd + i_j, 1.0)
            state.row_b[i_e, r] = state.mot_target[i_e, i_j]
            state.row_lo[i_e, r] = state.mot_lo[i_e, i_j]
            state.row_hi[i_e, r] = state.mot_hi[i_e, i_j]
            lam0 = state.motor_lambda[i_e, i_j]
            r = func_finish_free_row(model, state, i_e, r, cfm, 0.0, ROW_MOTOR, i_j, lam0)
    for i_j in range(model.n_joints):
        if state.motor_mode[i_e, i_j] != MODE_HOLD:
            q = state.joint_q[i_e, i_j]
            qd = state.vstart[i_e, 0, nbd + i_j]
            for side in range(2):
                sign = 1.0 - 2.0 * side
                dist = q - model.joint_limit_lo[i_j]
                if side == 1:
                    dist = model.joint_limit_hi[i_j] - q
                key = dist
                margin = ti.cast(0.0, F)
                if speculative:
                    key = ti.min(dist, dist + dt * sign * qd)
                    margin = LIMIT_MARGIN
                if key < margin:
                    func_unit_row(model, state, i_e, r, nbd + i_j, sign)
                    state.row_b[i_e, r] = func_soft_target(dist, dt, beta, slop)
                    state.row_lo[i_e, r] = 0.0
                    state.row_hi[i_e, r] = 1e30
                    lam0 = state.limit_lambda[i_e, i_j, side]
                    r = func_finish_free_row(
                        model, state, i_e, r, cfm, 0.0, ROW_LIMIT_LO + side, i_j, lam0
                    )
    tangent2 = params.plane_tangent2[None]
    for i_c in range(state.n_contacts[i_e]):
        i_k = state.contact_cand[i_e, i_c]
        i_b = model.cand_body[i_k]
        p = state.contact_pos[i_e, i_c]
        normal = state.contact_normal[i_e, i_c]
        tangent1 = ti.Vector([normal[2], 0.0, -normal[0]], F)  # along the surface, +x-ward
        i_w = func_contact_id(model, i_k, state.contact_slot[i_e, i_c])
        r_normal = r
        func_point_row(model, state, i_e, r, i_b, p, normal)
        state.row_b[i_e, r] = func_soft_target(state.contact_dist[i_e, i_c], dt, beta, slop)
        state.row_lo[i_e, r] = 0.0
        state.row_hi[i_e, r] = 1e30
        lam0 = state.cand_lambda[i_e, i_w, 0]
        r = func_finish_free_row(model, state, i_e, r, cfm, 0.0, ROW_NORMAL, i_w, lam0)
        for t in range(2):
            d = tangent1
            if t == 1:
                d = tangent2
            func_point_row(model, state, i_e, r, i_b, p, d)
            state.row_b[i_e, r] = 0.0
            state.row_lo[i_e, r] = r_normal  # a friction row keeps its normal row here
            state.row_hi[i_e, r] = 0.0
            if box:
                # ODE's box friction: a fixed force bound, whatever the normal load.
                state.row_lo[i_e, r] = -params.mu[None] * dt
                state.row_hi[i_e, r] = params.mu[None] * dt
            lam0 = state.cand_lambda[i_e, i_w, 1 + t]
            r = func_finish_free_row(
                model, state, i_e, r, cfm, friction_comp, ROW_FRICTION + t, i_w, lam0
            )
    return r


@ti.func
def func_pgs(model: ti.template(), state: ti.template(), params: ti.template(), i_e, n_rows):
    """Projected Gauss-Seidel sweeps from state.vstart; returns the velocity (local).

    The hot loop: DoF loops unrolled over a local vector (registers), the loops over
    rows and sweeps dynamic (compile time).
    """
    nd = ti.static(model.n_dofs)
    mu = params.mu[None]
    box = params.friction_box[None]
    friction_comp = params.friction_comp[None]
    v = ti.Vector.zero(F, nd)
    for k in ti.static(range(nd)):
        v[k] = state.vstart[i_e, 0, k]
    for r in range(n_rows):
        lam = state.row_lam[i_e, r]
        for k in ti.static(range(nd)):
            v[k] += state.row_w[i_e, r, k] * lam
    for _ in range(params.n_iter[None]):
        for r in range(n_rows):
            lo = state.row_lo[i_e, r]
            hi = state.row_hi[i_e, r]
            comp = ti.cast(0.0, F)
            if state.row_kind[i_e, r] >= ROW_FRICTION:
                comp = friction_comp
                if not box:
                    hi = mu * state.row_lam[i_e, ti.cast(lo, ti.i32)]
                    lo = -hi
            lam0 = state.row_lam[i_e, r]
            jv = ti.cast(0.0, F)
            for k in ti.static(range(nd)):
                jv += state.row_jac[i_e, r, k] * v[k]
            step = (state.row_b[i_e, r] - jv) * state.row_invd[i_e, r]
            if comp != 0.0:
                step = (state.row_b[i_e, r] - jv - comp * lam0) * state.row_invd[i_e, r]
            lam = ti.min(ti.max(lam0 + step, lo), hi)
            dlam = lam - lam0
            for k in ti.static(range(nd)):
                v[k] += state.row_w[i_e, r, k] * dlam
            state.row_lam[i_e, r] = lam
    return v


@ti.func
def func_update_motor_modes(
    model: ti.template(), state: ti.template(), params: ti.template(), i_e, n_rows, v
):
    """Active-set update of the held motors after a solve; returns 1 if any changed.

    A held motor whose impulse (row d of M (v - qvel) + dt C - J^T lambda) leaves its
    bounds becomes a bounded row (MODE_SAT) and the step is solved again. (A saturated
    motor returns to MODE_HOLD after the step when its row ends inside its bounds.)
    Writes state.joint_torque (N m) for the held motors.
    """
    nd = ti.static(model.n_dofs)
    nbd = ti.static(model.n_base_dofs)
    dt = params.dt[None]
    changed = 0
    for i_j in range(model.n_joints):
        if state.motor_mode[i_e, i_j] == MODE_HOLD:
            d = nbd + i_j
            imp = dt * state.qfrc_bias[i_e, 0, d]
            for k in ti.static(range(nd)):
                imp += state.mass_matrix[i_e, d, k] * (v[k] - state.qvel[i_e, k])
            for r in range(n_rows):
                imp -= state.row_jac[i_e, r, d] * state.row_lam[i_e, r]
            lo, hi = state.mot_lo[i_e, i_j], state.mot_hi[i_e, i_j]
            if imp > hi or imp < lo:
                state.motor_mode[i_e, i_j] = MODE_SAT
                state.motor_lambda[i_e, i_j] = ti.min(ti.max(imp, lo), hi)
                changed = 1
            bound = state.joint_max_torque[i_e, i_j] * dt
            state.joint_torque[i_e, i_j] = ti.min(ti.max(imp, -bound), bound) / dt
        elif state.motor_mode[i_e, i_j] == MODE_OFF:
            state.joint_torque[i_e, i_j] = 0.0
    return changed


@ti.func
def func_solve_constraints(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Motors by an active set, limits and contacts by the direct solve or PGS; returns
    the new qvel (local).

    Needs state.mass_matrix and state.qfrc_bias (C). Up to MOTOR_ROUNDS
    rounds: hold the unsaturated motors exactly (func_masked_system), solve the
    remaining rows in the free DoFs (directly while every motor holds and the direct
    solve settles, else by PGS), then update which motors saturate. The modes persist
    across steps, so a round usually suffices. Stores impulses for warm starting.
    """
    nd = ti.static(model.n_dofs)
    func_motor_setup(model, state, params, i_e)
    v = ti.Vector.zero(F, nd)
    n_rows = 0
    for i_round in range(MOTOR_ROUNDS):
        func_masked_system(model, state, params, i_e)
        n_rows = func_build_rows(model, state, params, i_e)
        ok = False
        if state.n_free[i_e] <= ti.static(model.n_base_dofs):
            # Only while every motor holds: the free system is then the base alone and
            # stays well conditioned under the stiff equality weights (physics/direct.py).
            ok, v_direct = func_direct_solve(model, state, params, i_e, n_rows)
            v = v_direct
        if not ok:
            v = func_pgs(model, state, params, i_e, n_rows)
        changed = func_update_motor_modes(model, state, params, i_e, n_rows, v)
        if changed == 0 or i_round == MOTOR_ROUNDS - 1:
            break
    for r in range(n_rows):
        kind = state.row_kind[i_e, r]
        slot = state.row_slot[i_e, r]
        lam = state.row_lam[i_e, r]
        if kind == ROW_MOTOR:
            state.motor_lambda[i_e, slot] = lam
            bound = state.joint_max_torque[i_e, slot] * params.dt[None]
            state.joint_torque[i_e, slot] = ti.min(ti.max(lam, -bound), bound) / params.dt[None]
            tol = MOTOR_RELEASE * bound
            if state.row_lo[i_e, r] + tol < lam and lam < state.row_hi[i_e, r] - tol:
                state.motor_mode[i_e, slot] = MODE_HOLD
        elif kind == ROW_LIMIT_LO or kind == ROW_LIMIT_HI:
            state.limit_lambda[i_e, slot, kind - ROW_LIMIT_LO] = lam
        else:
            state.cand_lambda[i_e, slot, kind - ROW_NORMAL] = lam
    return v


@ti.func
def func_integrate(model: ti.template(), state: ti.template(), params: ti.template(), i_e, v):
    """Semi-implicit Euler: positions advance with the new velocity v; checks bounds.

    A biped whose new state holds a NaN or leaves VEL_BOUND / POS_BOUND is not updated:
    it keeps its last good state and gets its error code.
    """
    nbd = ti.static(model.n_base_dofs)
    dt = params.dt[None]
    err = 0
    vmax = ti.cast(0.0, F)
    for k in ti.static(range(model.n_dofs)):
        if v[k] != v[k]:
            err = ERR_NAN
        vmax = ti.max(vmax, ti.abs(v[k]))
    if err == 0 and vmax > VEL_BOUND:
        err = ERR_VEL_BOUND
    pos = state.base_pos[i_e]
    quat = state.base_quat[i_e]
    if ti.static(nbd == 6):
        pos = pos + dt * vec3(v[0], v[1], v[2])
        quat = func_quat_integrate(quat, vec3(v[3], v[4], v[5]), dt)
        if err == 0 and not (pos.norm() <= POS_BOUND):
            err = ERR_POS_BOUND
    if err == 0:
        for k in ti.static(range(model.n_dofs)):
            state.qvel[i_e, k] = v[k]
        state.base_pos[i_e] = pos
        state.base_quat[i_e] = quat
        for i_j in range(model.n_joints):
            state.joint_q[i_e, i_j] += dt * state.qvel[i_e, nbd + i_j]
    else:
        state.errno[i_e] = err


@ti.func
def func_step(model: ti.template(), state: ti.template(), params: ti.template(), i_e):
    """Advance biped i_e by one step of params.dt; frozen bipeds (errno != 0) stay put.

    Inputs per biped: state.joint_target_vel[i_e, :] (rad/s) and joint_max_torque
    (N m). Call this from any kernel whose outermost loop runs over i_e.
    """
    if state.errno[i_e] == 0:
        func_forward_kinematics(model, state, i_e)
    func_step_from_kinematics(model, state, params, i_e)


@ti.func
def func_step_from_kinematics(
    model: ti.template(), state: ti.template(), params: ti.template(), i_e
):
    """func_step for a biped whose body frames (func_forward_kinematics) are already those
    of its current state, as after a step whose caller computed them for its own needs
    (the runner's episode kernel: the COM): the step without computing them again, the
    same arithmetic, the same bits."""
    if state.errno[i_e] == 0:
        func_body_twists(model, state, i_e)
        func_contacts(model, state, params, i_e)
        if state.errno[i_e] == 0:
            func_mass_matrix(model, state, i_e)
            func_bias_forces(model, state, i_e, params.gravity[None])
            v_new = func_solve_constraints(model, state, params, i_e)
            func_integrate(model, state, params, i_e, v_new)
