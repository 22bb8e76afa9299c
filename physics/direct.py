"""A direct solve of the constraint rows on a guessed active set (Taichi funcs).

Projected Gauss-Seidel converges slowly on the stiffest mode of a standing biped: the
whole body rocking on a 3 cm sole, where a tangential impulse at the feet acts with a
lever 60 times longer than the normal impulses that resist it. A few tenths of a mm
of creep per 5 s remained after 20 sweeps. So before the sweeps we try the exact
answer: rows whose impulse was positive last step (and the friction rows of such
contacts) are taken as equalities J v = b, softened by a tiny compliance eps_r, which
turns the problem into one SPD system on the free DoFs only. physics/solver.py calls
this only while every motor holds, so those are the base's 6 DoFs and no motor row
exists (the motor rows' box handling below is never reached from there):

    (M_FF + sum_r J_rF^T J_rF / eps_r) v_F = M_FF v0_F + sum_r J_rF^T (b_r - J_rP v_P) / eps_r
    lambda_r = (b_r - J_r v) / eps_r

If every impulse is within its bounds and no other row is violated, that is the
solution of the complementarity problem and PGS is skipped; otherwise the impulses
(clipped to their bounds) warm-start PGS. eps_r = DIRECT_EPS / (J_r M^-1 J_r^T)
leaves a relative constraint error of about DIRECT_EPS. A friction row has the compliance
``physics.friction_cfm`` / dt besides (``SimParams.friction_comp``, 0 by default): its
eps_r is that plus the above, the soft row of ODE's CFM solved exactly.
"""

import taichi as ti

from physics.dynamics import func_cholesky, func_cholesky_solve
from physics.kinematics import F

ROW_MOTOR, ROW_LIMIT_LO, ROW_LIMIT_HI, ROW_NORMAL, ROW_FRICTION = 0, 1, 2, 3, 4
DIRECT_EPS = 1e-8  # relative compliance of the rows taken as equalities
DIRECT_TOL_IMPULSE = 1e-10  # N s: a row impulse below -this fails the check
DIRECT_TOL_VEL = 1e-7  # m/s: an inactive row violated by more fails the check
DIRECT_ROUNDS = 8  # active-set rounds before falling back to PGS
ACT_EQUAL, ACT_AT_LO, ACT_AT_HI = 1, 2, 3  # row_act states (0: inactive)


@ti.func
def func_guess_active(state: ti.template(), i_e, n_rows, box):
    """Initial guess from the warm-start impulses: unilateral rows with lambda > 0;
    motor rows (and box friction rows) always (as equalities, checked against their
    bounds)."""
    for r in range(n_rows):
        lam = state.row_lam[i_e, r]
        act = ti.cast(lam > 0.0, ti.i32)
        if state.row_kind[i_e, r] >= ROW_FRICTION and box:
            act = ACT_EQUAL
        if state.row_kind[i_e, r] == ROW_MOTOR:
            act = ACT_EQUAL
            if lam >= state.row_hi[i_e, r]:
                act = ACT_AT_HI
            elif lam <= state.row_lo[i_e, r]:
                act = ACT_AT_LO
        state.row_act[i_e, r] = act


@ti.func
def func_row_active(state: ti.template(), i_e, r, box):
    """A friction row is active with its contact's normal row (cone friction) or as
    long as its contact exists (box friction)."""
    active = state.row_act[i_e, r]
    if state.row_kind[i_e, r] >= ROW_FRICTION and not box:
        active = state.row_act[i_e, ti.cast(state.row_lo[i_e, r], ti.i32)]
    return active


@ti.func
def func_over_eps(state: ti.template(), i_e, r, num, friction_comp):
    """num / eps_r, row r taken as an equality of compliance eps_r: num row_invd /
    DIRECT_EPS, the arithmetic it always had, unless it is a friction row with a
    compliance (then DIRECT_EPS / row_invd + friction_comp)."""
    invd = state.row_invd[i_e, r]
    out = num * invd / DIRECT_EPS
    if friction_comp != 0.0 and state.row_kind[i_e, r] >= ROW_FRICTION:
        out = num * invd / (DIRECT_EPS + friction_comp * invd)
    return out


@ti.func
def func_equality_solve(
    model: ti.template(), state: ti.template(), i_e, n_rows, box, friction_comp
):
    """Solve with the active rows as (softened) equalities; returns (v local, n_active)."""
    nd = ti.static(model.n_dofs)
    nf = state.n_free[i_e]
    for a in range(nf):
        i = state.free_idx[i_e, a]
        rhs = ti.cast(0.0, F)
        for b in range(nf):
            j = state.free_idx[i_e, b]
            m_ij = state.mass_matrix[i_e, i, j]
            rhs += m_ij * state.vstart[i_e, 0, j]
            if b <= a:
                state.direct_matrix[i_e, a, b] = m_ij
        state.free_rhs[i_e, 0, a] = rhs
    n_active = 0
    for r in range(n_rows):
        act = state.row_act[i_e, r]
        if act == ACT_AT_LO or act == ACT_AT_HI:
            # A saturated motor row is a known impulse: it only loads the right side.
            lam_fixed = state.row_lo[i_e, r]
            if act == ACT_AT_HI:
                lam_fixed = state.row_hi[i_e, r]
            for a in range(nf):
                state.free_rhs[i_e, 0, a] += (
                    lam_fixed * state.row_jac[i_e, r, state.free_idx[i_e, a]]
                )
            n_active += 1
        elif func_row_active(state, i_e, r, box) == 1:
            n_active += 1
            w = func_over_eps(state, i_e, r, 1.0, friction_comp)
            jb = state.row_b[i_e, r]
            for k in range(nd):
                jb -= (
                    (1.0 - state.dof_free[i_e, k])
                    * state.row_jac[i_e, r, k]
                    * state.vstart[i_e, 0, k]
                )
            for a in range(nf):
                ja = w * state.row_jac[i_e, r, state.free_idx[i_e, a]]
                state.free_rhs[i_e, 0, a] += ja * jb
                for b in range(a + 1):
                    state.direct_matrix[i_e, a, b] += (
                        ja * state.row_jac[i_e, r, state.free_idx[i_e, b]]
                    )
    v = ti.Vector.zero(F, nd)
    for k in ti.static(range(nd)):
        v[k] = state.vstart[i_e, 0, k]
    if n_active > 0:
        func_cholesky(state, state.direct_matrix, i_e, nf)
        func_cholesky_solve(state, i_e, state.free_rhs, 0, nf)
        for a in range(nf):
            i = state.free_idx[i_e, a]
            for k in ti.static(range(nd)):
                if k == i:
                    v[k] = state.free_rhs[i_e, 0, a]
    return v, n_active


@ti.func
def func_direct_solve(
    model: ti.template(), state: ti.template(), params: ti.template(), i_e, n_rows
):
    """Active-set rounds of func_equality_solve; returns (ok, v local).

    Each round drops the unilateral rows that pulled (lambda < 0) and adds those
    violated; ok once a round changes nothing and every impulse is within bounds.
    Writes row_lam (the solution if ok, else the clipped last guess, for PGS).
    """
    nd = ti.static(model.n_dofs)
    mu = params.mu[None]
    box = params.friction_box[None]
    friction_comp = params.friction_comp[None]
    func_guess_active(state, i_e, n_rows, box)
    ok = False
    v = ti.Vector.zero(F, nd)
    for _ in range(DIRECT_ROUNDS):
        v_try, n_active = func_equality_solve(model, state, i_e, n_rows, box, friction_comp)
        v = v_try
        changed = 0
        for r in range(n_rows):
            jv = ti.cast(0.0, F)
            for k in ti.static(range(nd)):
                jv += state.row_jac[i_e, r, k] * v[k]
            gap = state.row_b[i_e, r] - jv  # > 0: the row is violated
            lam = ti.cast(0.0, F)
            act = state.row_act[i_e, r]
            lo, hi = state.row_lo[i_e, r], state.row_hi[i_e, r]
            if act == ACT_AT_LO:
                lam = lo
            elif act == ACT_AT_HI:
                lam = hi
            elif func_row_active(state, i_e, r, box) == 1:
                lam = func_over_eps(state, i_e, r, gap, friction_comp)
            state.row_lam_new[i_e, r] = lam
            new_act = act
            if state.row_kind[i_e, r] == ROW_MOTOR:
                # Box row: equality inside its bounds, a fixed impulse at a bound until
                # the joint would pass its target rate.
                if act == ACT_EQUAL and lam > hi:
                    new_act = ACT_AT_HI
                elif act == ACT_EQUAL and lam < lo:
                    new_act = ACT_AT_LO
                elif act == ACT_AT_HI and gap < -DIRECT_TOL_VEL:
                    new_act = ACT_EQUAL
                elif act == ACT_AT_LO and gap > DIRECT_TOL_VEL:
                    new_act = ACT_EQUAL
            elif state.row_kind[i_e, r] < ROW_FRICTION:
                if act == 1 and lam < -DIRECT_TOL_IMPULSE:
                    new_act = 0
                elif act == 0 and gap > DIRECT_TOL_VEL:
                    new_act = 1
            if new_act != act:
                state.row_act[i_e, r] = new_act
                changed = 1
        cone_ok = True
        for r in range(n_rows):
            lam = state.row_lam_new[i_e, r]
            lo, hi = state.row_lo[i_e, r], state.row_hi[i_e, r]
            if state.row_kind[i_e, r] >= ROW_FRICTION:
                if not box:
                    hi = mu * ti.max(state.row_lam_new[i_e, ti.cast(lo, ti.i32)], 0.0)
                    lo = -hi
                if lam > hi + DIRECT_TOL_IMPULSE or lam < lo - DIRECT_TOL_IMPULSE:
                    cone_ok = False
            state.row_lam[i_e, r] = ti.min(ti.max(lam, lo), hi)
        if changed == 0:
            ok = cone_ok
            break
    return ok, v
