"""Python API: Taichi containers for model, parameters and state, kernels, BipedSim.

Containers (``@ti.data_oriented``, struct of arrays, indexed ``[i_e, ...]``):

- ModelFields: static model data (from a BipedModel) plus its topology as Python
  constants, which the step unrolls with ti.static.
- SimParams (physics/params.py): scalars of a simulation (dt, gravity, plane, friction,
  solver settings) as 0-d fields, so changing them never recompiles.
- StateFields: per-biped state, inputs, outputs and per-step scratch.

Kernels here are thin loops over bipeds around the funcs of kinematics, dynamics,
contacts and solver; ``physics.solver.func_step`` is what a larger episode kernel calls.
"""

import numpy as np
import taichi as ti

from physics.bodies import bodies_of, load_bodies
from physics.contacts import candidate_index, contact_candidates
from physics.dynamics import func_bias_forces, func_mass_matrix
from physics.ground import MAX_PLANES, Ground, Stairs
from physics.kinematics import F, func_body_twists, func_forward_kinematics
from physics.model import BipedModel, quat_to_mat
from physics.params import SimParams
from physics.settings import (
    DEFAULT_BETA,
    DEFAULT_CFM,
    DEFAULT_CONTACT_MARGIN,
    DEFAULT_FRICTION_CFM,
    DEFAULT_FRICTION_MODEL,
    DEFAULT_ITERATIONS,
    DEFAULT_MAX_CONTACTS,
    DEFAULT_SLOP,
    DEFAULT_SPECULATIVE_CONTACTS,
    DEFAULT_SPECULATIVE_LIMITS,
    FRICTION_MAX,
    GRAVITY,
)
from physics.solver import MODE_HOLD, func_step

ERROR_NAMES = {
    0: "ok",
    1: "NaN in the state",
    2: "velocity blow-up (|qvel| > physics.solver.VEL_BOUND)",
    3: "position blow-up (|base| > physics.solver.POS_BOUND)",
    4: "contact overflow (raise max_contacts)",
}


@ti.data_oriented
class ModelFields:
    """A BipedModel on the Taichi side.

    Attributes (Python, compile-time): n_bodies, n_joints, n_dofs, n_base_dofs, n_cand,
    body_parent (tuple), dof_body (tuple, body moved by each DoF), dof_ancestors (tuple
    of tuples: the DoFs j <= i on body(i)'s path to the root, for the CRBA).
    Attributes (fields, float64 unless said):
        body_mass (n_bodies,) kg; body_com (n_bodies,) vec3 m; body_inertia (n_bodies,)
        mat3 kg m^2; body_pos (n_bodies,) vec3 m (with cand_pos and cand_radius: the
        body every biped gets at ``kernel_clear``; the kernels read each biped's own,
        ``StateFields``' body fields); body_rot (n_bodies,) mat3;
        joint_axis (n_joints,) vec3; joint_limit_lo / hi (n_joints,) rad;
        dof_mask (n_bodies, n_dofs) 1.0 where DoF k moves body b;
        cand_body (n_cand,) i32; cand_pos (n_cand,) vec3 m (body frame); cand_radius m.
    """

    def __init__(self, model: BipedModel):
        self.model = model
        self.n_bodies = model.n_bodies
        self.n_joints = model.n_joints
        self.n_dofs = model.n_dofs
        self.n_base_dofs = model.n_base_dofs
        self.body_parent = tuple(int(p) for p in model.body_parent)
        self.body_parent_f = _field_from(ti.field(ti.i32, model.n_bodies), model.body_parent)
        nbd = model.n_base_dofs
        dof_body = [0] * nbd + [int(b) for b in model.joint_body]
        self.dof_body = tuple(dof_body)
        # Chain of DoFs from the root to each body.
        chain = {0: list(range(nbd))}
        for i_b in range(1, model.n_bodies):
            chain[i_b] = chain[self.body_parent[i_b]] + [nbd + i_b - 1]
        anc = []
        for i in range(model.n_dofs):
            anc.append(tuple(j for j in chain[dof_body[i]] if j <= i))
        self.dof_ancestors = tuple(anc)
        self.dof_body_f = _field_from(ti.field(ti.i32, max(model.n_dofs, 1)), _pad(dof_body, 1))
        mask = np.zeros((model.n_bodies, max(model.n_dofs, 1)))
        for i_b in range(model.n_bodies):
            mask[i_b, chain[i_b]] = 1.0
        self.cand_index = candidate_index(model)  # which sample points are candidates
        cb, cp, cr = contact_candidates(model, self.cand_index)
        self.n_cand = len(cb)
        nb, nj = model.n_bodies, max(model.n_joints, 1)
        self.body_mass = _field_from(ti.field(F, nb), model.body_mass)
        self.body_com = _field_from(ti.Vector.field(3, F, nb), model.body_com)
        self.body_inertia = _field_from(ti.Matrix.field(3, 3, F, nb), model.body_inertia)
        self.body_pos = _field_from(ti.Vector.field(3, F, nb), model.body_pos)
        rot = np.array([quat_to_mat(q) for q in model.body_quat])
        self.body_rot = _field_from(ti.Matrix.field(3, 3, F, nb), rot)
        self.joint_axis = _field_from(ti.Vector.field(3, F, nj), _pad(model.joint_axis, nj))
        self.joint_armature = _field_from(ti.field(F, nj), _pad(model.joint_armature, nj))
        self.joint_limit_lo = _field_from(ti.field(F, nj), _pad(model.joint_limit_lo, nj))
        self.joint_limit_hi = _field_from(ti.field(F, nj), _pad(model.joint_limit_hi, nj))
        self.dof_mask = _field_from(ti.field(F, mask.shape), mask)
        self.cand_body = _field_from(ti.field(ti.i32, self.n_cand), cb)
        self.cand_pos = _field_from(ti.Vector.field(3, F, self.n_cand), cp)
        self.cand_radius = _field_from(ti.field(F, self.n_cand), cr)

    def structure(self, model: BipedModel) -> tuple:
        """What the compiled kernels take from a model as constants (counts, topology,
        contact candidates): two models of one structure share the compiled kernels."""
        cb, _, _ = contact_candidates(model)
        return (
            model.n_bodies,
            model.n_joints,
            model.n_dofs,
            model.n_base_dofs,
            tuple(int(p) for p in model.body_parent),
            tuple(int(b) for b in model.joint_body),
            tuple(int(b) for b in cb),
        )

    def assign(self, model: BipedModel) -> None:
        """Take ``model``'s values (masses, frames, limits, armature, contact points) into
        these fields, without a recompile; ValueError if its structure differs."""
        if self.structure(model) != self.structure(self.model):
            raise ValueError("the model's structure differs (another body kind)")
        self.model = model
        self.cand_index = candidate_index(model)
        nj = max(model.n_joints, 1)
        _, cp, cr = contact_candidates(model, self.cand_index)
        _field_from(self.body_mass, model.body_mass)
        _field_from(self.body_com, model.body_com)
        _field_from(self.body_inertia, model.body_inertia)
        _field_from(self.body_pos, model.body_pos)
        _field_from(self.body_rot, np.array([quat_to_mat(q) for q in model.body_quat]))
        _field_from(self.joint_axis, _pad(model.joint_axis, nj))
        _field_from(self.joint_armature, _pad(model.joint_armature, nj))
        _field_from(self.joint_limit_lo, _pad(model.joint_limit_lo, nj))
        _field_from(self.joint_limit_hi, _pad(model.joint_limit_hi, nj))
        _field_from(self.cand_pos, cp)
        _field_from(self.cand_radius, cr)


@ti.data_oriented
class StateFields:
    """Per-biped dynamic state, inputs, outputs and scratch (all indexed [i_e, ...]).

    State: base_pos vec3 m; base_quat vec4 (w, x, y, z); joint_q (n_joints) rad;
        qvel Vector(n_dofs) (see physics/kinematics.py); errno i32 (0 ok, ERROR_NAMES).
    Inputs: joint_target_vel rad/s and joint_max_torque N m, [i_e, i_j]; joint_applied
        [i_e, i_j] N m, a torque applied at the hinge besides the motor (a spring actuator;
        zero unless a caller sets it).
    Body (per biped, the model's after ``kernel_clear``; ``physics.bodies`` and
        ``BipedSim.set_bodies`` give each biped its own: another morphology of the same
        structure, a mass jitter): body_mass [i_e, i_b] kg, body_com vec3 m, body_inertia
        mat3 kg m^2 (about the com, body frame), body_pos vec3 m (the joint anchor in the
        parent's frame); cand_pos [i_e, i_k] vec3 m (body frame), cand_radius m.
    Outputs: joint_torque [i_e, i_j] N m (motor torque of the last step); n_contacts,
        contact_cand, contact_pos (m), contact_dist (m, < 0 penetrating), contact_slot
        (the point's surface slot it touches: the plane, or a stairs slot),
        contact_normal unit vec3 (the surface's, into the air) [i_e, i_c].
    Warm start: motor_mode [i_e, i_j] (active set), motor_lambda, limit_lambda [i_e, i_j, 2],
        cand_lambda [i_e, slot * n_cand + i_cand, 3] (N s, per candidate and surface slot).
    Dynamics (per step): mass_matrix [i_e, i_dof, i_dof] (the joint-space mass matrix M,
        kg, kg m, kg m^2); qfrc_bias [i_e, 0, i_dof] (the bias forces C(q, qvel) less the
        applied joint torques, N or N m: MuJoCo's qfrc_bias).
    Scratch (per step), per body [i_e, i_b]: xpos, xrot, xcom, xinert (world frames, coms
        and inertias about the com), twist_w/v, acc_w/v (Newton-Euler's twists and
        accelerations); subtree_mass (kg), subtree_first_moment (kg m: mass times com)
        and subtree_inertia (kg m^2, the rotational inertia about the world origin): the
        body's spatial inertia, summed over its subtree by func_mass_matrix (the CRBA's
        composite inertia); subtree_bias_torque (N m, about the world origin) and
        subtree_bias_force (N): the spatial force that moves the body at qacc = 0 under
        gravity, summed over its subtree by func_bias_forces. Per DoF [i_e, i_dof]:
        dof_a, dof_u (the motion subspace S). The constraint solve: row_* [i_e, i_row];
        free_rhs [i_e, 0, a] (a < n_free, over the free DoFs free_idx), a right side
        solved in place (func_solve_free, the direct solve); direct_matrix [i_e, a, b],
        the direct solve's matrix M_FF + sum_r J_rF^T J_rF / eps_r (lower triangle;
        physics/direct.py).
    """

    def __init__(self, mf: ModelFields, n_envs: int, max_contacts: int):
        n, nb, nd = n_envs, mf.n_bodies, max(mf.n_dofs, 1)
        nj = max(mf.n_joints, 1)
        self.n_envs, self.max_contacts = n_envs, max_contacts
        self.max_rows = 3 * max_contacts + 3 * mf.n_joints
        v3 = lambda *s: ti.Vector.field(3, F, s)  # noqa: E731
        m3 = lambda *s: ti.Matrix.field(3, 3, F, s)  # noqa: E731
        self.base_pos = v3(n)
        self.base_quat = ti.Vector.field(4, F, n)
        self.joint_q = ti.field(F, (n, nj))
        self.qvel = ti.field(F, (n, nd))
        self.errno = ti.field(ti.i32, n)
        self.joint_target_vel = ti.field(F, (n, nj))
        self.joint_max_torque = ti.field(F, (n, nj))
        self.joint_torque = ti.field(F, (n, nj))
        self.joint_applied = ti.field(F, (n, nj))
        nk = mf.n_cand
        self.body_mass, self.body_com = ti.field(F, (n, nb)), v3(n, nb)
        self.body_inertia, self.body_pos = m3(n, nb), v3(n, nb)
        self.cand_pos, self.cand_radius = v3(n, nk), ti.field(F, (n, nk))
        self.limit_lambda = ti.field(F, (n, nj, 2))
        self.motor_lambda = ti.field(F, (n, nj))
        self.cand_lambda = ti.field(F, (n, max(mf.n_cand, 1) * MAX_PLANES, 3))
        self.xpos, self.xrot, self.xcom, self.xinert = v3(n, nb), m3(n, nb), v3(n, nb), m3(n, nb)
        self.twist_w, self.twist_v, self.acc_w, self.acc_v = (v3(n, nb) for _ in range(4))
        self.subtree_bias_torque, self.subtree_bias_force = v3(n, nb), v3(n, nb)
        self.subtree_mass = ti.field(F, (n, nb))
        self.subtree_first_moment, self.subtree_inertia = v3(n, nb), m3(n, nb)
        self.dof_a, self.dof_u = v3(n, nd), v3(n, nd)
        mc, mr = max_contacts, self.max_rows
        self.n_contacts = ti.field(ti.i32, n)
        self.contact_cand = ti.field(ti.i32, (n, mc))
        self.contact_pos = v3(n, mc)
        self.contact_dist = ti.field(F, (n, mc))
        self.contact_key = ti.field(F, (n, mc))
        self.contact_slot = ti.field(ti.i32, (n, mc))
        self.contact_normal = v3(n, mc)
        self.row_jac = ti.field(F, (n, mr, nd))
        self.row_w = ti.field(F, (n, mr, nd))
        self.mass_matrix = ti.field(F, (n, nd, nd))
        self.chol = ti.field(F, (n, nd, nd))
        self.qfrc_bias = ti.field(F, (n, 1, nd))
        self.free_rhs = ti.field(F, (n, 1, nd))
        self.free_idx = ti.field(ti.i32, (n, nd))
        self.n_free = ti.field(ti.i32, n)
        self.vstart = ti.field(F, (n, 1, nd))
        self.mass_free = ti.field(F, (n, nd, nd))
        self.dof_free, self.dof_dv = ti.field(F, (n, nd)), ti.field(F, (n, nd))
        self.dof_imp = ti.field(F, (n, nd))
        self.motor_mode = ti.field(ti.i32, (n, nj))
        self.mot_target, self.mot_lo = ti.field(F, (n, nj)), ti.field(F, (n, nj))
        self.mot_hi = ti.field(F, (n, nj))
        self.row_invd, self.row_b = ti.field(F, (n, mr)), ti.field(F, (n, mr))
        self.row_lo, self.row_hi = ti.field(F, (n, mr)), ti.field(F, (n, mr))
        self.row_lam = ti.field(F, (n, mr))
        self.row_lam_new = ti.field(F, (n, mr))
        self.row_act = ti.field(ti.i32, (n, mr))
        self.direct_matrix = ti.field(F, (n, nd, nd))
        self.row_kind, self.row_slot = ti.field(ti.i32, (n, mr)), ti.field(ti.i32, (n, mr))


def _pad(a: np.ndarray, n: int) -> np.ndarray:
    """Arrays for fields that must have at least one entry (a model without joints)."""
    a = np.asarray(a, float)
    if len(a) >= n:
        return a
    return np.zeros((n,) + a.shape[1:])


def _field_from(fld, arr):
    fld.from_numpy(np.ascontiguousarray(arr, dtype=fld.to_numpy().dtype))
    return fld


# ----------------------------------------------------------------------------- kernels


@ti.kernel
def kernel_step(model: ti.template(), state: ti.template(), params: ti.template(), n_steps: ti.i32):
    """Advance every biped by n_steps steps (one thread per biped; one biped per task, as
    the costs of bipeds differ: a flailing one's step is the PGS path)."""
    ti.loop_config(block_dim=1)
    for i_e in range(state.n_envs):
        for _ in range(n_steps):
            func_step(model, state, params, i_e)


@ti.kernel
def kernel_forward(model: ti.template(), state: ti.template()):
    """Body frames and twists of the current state (for read-outs)."""
    for i_e in range(state.n_envs):
        func_forward_kinematics(model, state, i_e)
        func_body_twists(model, state, i_e)


@ti.kernel
def kernel_energy(
    model: ti.template(), state: ti.template(), params: ti.template(), out: ti.types.ndarray()
):
    """out[i_e, 0] = kinetic energy 1/2 v^T M v, out[i_e, 1] = potential energy (J)."""
    for i_e in range(state.n_envs):
        func_forward_kinematics(model, state, i_e)
        func_mass_matrix(model, state, i_e)
        ke = ti.cast(0.0, F)
        for i in range(model.n_dofs):
            for j in range(model.n_dofs):
                ke += 0.5 * state.qvel[i_e, i] * state.mass_matrix[i_e, i, j] * state.qvel[i_e, j]
        out[i_e, 0] = ke
        pe = ti.cast(0.0, F)
        for i_b in ti.static(range(model.n_bodies)):
            pe -= state.body_mass[i_e, i_b] * params.gravity[None].dot(state.xcom[i_e, i_b])
        out[i_e, 1] = pe


@ti.kernel
def kernel_dynamics(model: ti.template(), state: ti.template(), params: ti.template()):
    """state.mass_matrix and state.qfrc_bias of the current state, by the funcs a step calls."""
    for i_e in range(state.n_envs):
        func_forward_kinematics(model, state, i_e)
        func_body_twists(model, state, i_e)
        func_mass_matrix(model, state, i_e)
        func_bias_forces(model, state, i_e, params.gravity[None])


@ti.kernel
def kernel_clear(model: ti.template(), state: ti.template()):
    """Zero velocities, warm starts, inputs and error codes; every biped the model's body."""
    for i_e in range(state.n_envs):
        for k in range(state.qvel.shape[1]):
            state.qvel[i_e, k] = 0.0
        for i_b in range(model.n_bodies):
            state.body_mass[i_e, i_b] = model.body_mass[i_b]
            state.body_com[i_e, i_b] = model.body_com[i_b]
            state.body_inertia[i_e, i_b] = model.body_inertia[i_b]
            state.body_pos[i_e, i_b] = model.body_pos[i_b]
        for i_k in range(model.n_cand):
            state.cand_pos[i_e, i_k] = model.cand_pos[i_k]
            state.cand_radius[i_e, i_k] = model.cand_radius[i_k]
        state.errno[i_e] = 0
        state.n_contacts[i_e] = 0
        for i_j in range(state.joint_q.shape[1]):
            state.joint_target_vel[i_e, i_j] = 0.0
            state.joint_torque[i_e, i_j] = 0.0
            state.joint_applied[i_e, i_j] = 0.0
            state.motor_mode[i_e, i_j] = MODE_HOLD
            state.motor_lambda[i_e, i_j] = 0.0
            state.limit_lambda[i_e, i_j, 0] = 0.0
            state.limit_lambda[i_e, i_j, 1] = 0.0
        for i_k in range(state.cand_lambda.shape[1]):
            for k in ti.static(range(3)):
                state.cand_lambda[i_e, i_k, k] = 0.0


# ----------------------------------------------------------------------------- host API


class BipedSim:
    """N independent copies of one model on a ground, stepped in one launch.

    Args:
        model: a BipedModel (physics.model.build_model).
        n_envs: number of bipeds N.
        dt: s, time step (the paper: 0.01).
        slope_deg: ground slope in degrees, rising along +x (the paper: 0 and 8.6).
        ground: a ``physics.ground.Ground`` (a profile along x) or ``Stairs`` instead of
            the one plane of ``slope_deg`` (the bipeds start on the surface under x = 0).
        friction: Coulomb coefficient mu; the default FRICTION_MAX means "no slipping".
        gravity: m/s^2 along world z (the paper: -9.81).
        n_iter: PGS sweeps of a step the direct solve does not settle. beta, slop,
            cfm: see physics/solver.py. contact_margin, speculative_contacts: which points
            are contact rows, see physics/contacts.py (ODE's reading: 0.0 and False);
            speculative_limits: limit rows before a stop is reached (ODE: False).
            friction_model: "cone" (|f_t| <= mu f_n) or "box" (|f_t| <= mu, ODE's default).
            friction_cfm: ODE's CFM of the friction rows (impulse compliance cfm / dt; 0: rigid).
        max_contacts: active contacts per biped; more sets errno 4 for that biped.

    All getters return NumPy arrays with the biped index first.
    """

    def __init__(
        self,
        model: BipedModel,
        n_envs: int,
        *,
        dt: float = 0.01,
        slope_deg: float = 0.0,
        ground: Ground | Stairs | None = None,
        friction: float = FRICTION_MAX,
        gravity: float = GRAVITY,
        n_iter: int = DEFAULT_ITERATIONS,
        beta: float = DEFAULT_BETA,
        slop: float = DEFAULT_SLOP,
        cfm: float = DEFAULT_CFM,
        contact_margin: float = DEFAULT_CONTACT_MARGIN,
        speculative_contacts: bool = DEFAULT_SPECULATIVE_CONTACTS,
        speculative_limits: bool = DEFAULT_SPECULATIVE_LIMITS,
        friction_model: str = DEFAULT_FRICTION_MODEL,
        friction_cfm: float = DEFAULT_FRICTION_CFM,
        max_contacts: int = DEFAULT_MAX_CONTACTS,
    ):
        self.model_np = model
        self.n_envs = n_envs
        self.model = ModelFields(model)
        self.params = SimParams(
            dt, gravity, ground or Ground.plane(slope_deg), friction, n_iter, beta, slop, cfm,
            contact_margin=contact_margin, speculative_contacts=speculative_contacts,
            speculative_limits=speculative_limits, friction_model=friction_model,
            friction_cfm=friction_cfm,
        )  # fmt: skip
        self.state = StateFields(self.model, n_envs, max_contacts)
        self.reset()

    # -- set ------------------------------------------------------------------------

    def configure(self, *, slope_deg=None, **changes):
        """Change scalars without recompiling (they are fields); then call reset().
        Keywords: ``SimParams.set``'s (dt, gravity, ground, friction, n_iter, beta, slop,
        cfm, contact_margin, speculative_contacts, speculative_limits, friction_model,
        friction_cfm); ``slope_deg`` sets one plane, ``ground`` a ``physics.ground.Ground``
        or ``Stairs``; None keeps a value."""
        if slope_deg is not None:
            changes["ground"] = Ground.plane(slope_deg)
        changes = {k: v for k, v in changes.items() if v is not None}
        unknown = set(changes) - set(self.params.values)
        if unknown:
            raise TypeError(f"configure() got unknown settings {sorted(unknown)}")
        self.params.set(**{**self.params.values, **changes})

    @property
    def ground(self) -> Ground | Stairs:
        """The ground last set (``physics.ground.Ground`` or ``Stairs``)."""
        return self.params.values["ground"]

    def reset(self, base_pos=None, base_quat=None, joint_q=None, qvel=None):
        """Set the pose of every biped (default: the standing pose on this slope).

        Args (each broadcast to N): base_pos (N, 3) m; base_quat (N, 4) (w, x, y, z);
        joint_q (N, n_joints) rad; qvel (N, n_dofs). Clears errors, warm starts,
        motor targets; torque bounds go back to the model's joint_max_torque.
        """
        m, n = self.model_np, self.n_envs
        p0, q0, j0 = m.standing_pose(self.ground.slope_at(0.0))
        kernel_clear(self.model, self.state)
        self.state.base_pos.from_numpy(_rows(p0 if base_pos is None else base_pos, n, 3))
        quat = _rows(q0 if base_quat is None else base_quat, n, 4)
        self.state.base_quat.from_numpy(quat / np.linalg.norm(quat, axis=1, keepdims=True))
        nj = max(m.n_joints, 1)
        jq = j0 if joint_q is None else joint_q
        self.state.joint_q.from_numpy(_rows(jq if m.n_joints else np.zeros(1), n, nj))
        if qvel is not None:
            self.state.qvel.from_numpy(_rows(qvel, n, max(m.n_dofs, 1)))
        self.state.joint_max_torque.from_numpy(_rows(_pad(m.joint_max_torque, nj), n, nj))

    def set_bodies(self, models=None, mass_scale=None):
        """Give each biped its own body until the next reset(): ``models``, N BipedModels of
        this model's structure (None: this model for every biped), and ``mass_scale`` (N,
        n_bodies), a factor on each body's mass and inertia (None: 1). ValueError for a
        model of another structure."""
        n = self.n_envs
        models = [self.model_np] * n if models is None else list(models)
        scale = np.ones((n, self.model_np.n_bodies)) if mass_scale is None else mass_scale
        if len(models) != n or len(scale) != n:
            raise ValueError(f"set_bodies needs one model and one scale row per biped ({n})")
        load_bodies(self.state, bodies_of(self.model, models, scale))

    def set_motors(self, target_vel, max_torque=None):
        """Motor commands: target rates (N, n_joints) rad/s, optional bounds (N, n_joints) N m."""
        nj = max(self.model_np.n_joints, 1)
        self.state.joint_target_vel.from_numpy(_rows(target_vel, self.n_envs, nj))
        if max_torque is not None:
            self.state.joint_max_torque.from_numpy(_rows(max_torque, self.n_envs, nj))

    def set_applied(self, torque):
        """Torques applied at the hinges besides the motors, (N, n_joints) N m (kept until
        changed; reset() clears them)."""
        nj = max(self.model_np.n_joints, 1)
        self.state.joint_applied.from_numpy(_rows(torque, self.n_envs, nj))

    def step(self, n_steps: int = 1):
        """Advance every biped by n_steps steps of dt in one kernel launch."""
        kernel_step(self.model, self.state, self.params, n_steps)

    # -- get ------------------------------------------------------------------------

    def _forward(self):
        kernel_forward(self.model, self.state)

    def body_pos(self) -> np.ndarray:
        """(N, n_bodies, 3) m, body frame origins in the world."""
        self._forward()
        return self.state.xpos.to_numpy()

    def body_rot(self) -> np.ndarray:
        """(N, n_bodies, 3, 3) body orientations (world from body)."""
        self._forward()
        return self.state.xrot.to_numpy()

    def base_pose(self):
        """(base_pos (N, 3) m, base_quat (N, 4) (w, x, y, z))."""
        return self.state.base_pos.to_numpy(), self.state.base_quat.to_numpy()

    def joint_q(self) -> np.ndarray:
        """(N, n_joints) rad."""
        return self.state.joint_q.to_numpy()[:, : self.model_np.n_joints]

    def joint_vel(self) -> np.ndarray:
        """(N, n_joints) rad/s."""
        return self.qvel()[:, self.model_np.n_base_dofs :]

    def qvel(self) -> np.ndarray:
        """(N, n_dofs) generalised velocity (see physics/kinematics.py)."""
        return self.state.qvel.to_numpy()[:, : self.model_np.n_dofs]

    def joint_torque(self) -> np.ndarray:
        """(N, n_joints) N m, the motor torques of the last step."""
        return self.state.joint_torque.to_numpy()[:, : self.model_np.n_joints]

    def com(self) -> np.ndarray:
        """(N, 3) m, the whole-body centre of mass."""
        self._forward()
        xcom, mass = self.state.xcom.to_numpy(), self.state.body_mass.to_numpy()
        return (xcom * mass[:, :, None]).sum(1) / mass.sum(1, keepdims=True)

    def contacts(self):
        """Active contacts of the last step.

        Returns:
            (count (N,) int, pos (N, max_contacts, 3) m, depth (N, max_contacts) m);
            entries i_c >= count[i_e] are unused; depth > 0 means penetration (entries
            with depth < 0 are speculative contacts within the margin).
        """
        count = self.state.n_contacts.to_numpy()
        return count, self.state.contact_pos.to_numpy(), -self.state.contact_dist.to_numpy()

    def penetration(self) -> np.ndarray:
        """(N,) m, the deepest penetration of any candidate point at the current state."""
        pos = self.body_pos()
        rot = self.body_rot()
        cb, cp = self.model.cand_body.to_numpy(), self.state.cand_pos.to_numpy()
        cr = self.state.cand_radius.to_numpy()
        world = pos[:, cb] + np.einsum("nkij,nkj->nki", rot[:, cb], cp)
        separation, _ = self.ground.separation(world)
        return np.maximum(-(separation - cr).min(1), 0.0)

    def energy(self):
        """(kinetic (N,), potential (N,)) J, potential relative to z = 0."""
        out = np.zeros((self.n_envs, 2))
        kernel_energy(self.model, self.state, self.params, out)
        return out[:, 0], out[:, 1]

    def dynamics(self):
        """(M (N, n_dofs, n_dofs), C (N, n_dofs)) at the current state, as a step computes
        them (physics/dynamics.py): the joint-space mass matrix with the hinges' armature,
        and the bias forces (gravity, Coriolis, centrifugal) less the applied hinge
        torques; in the velocity coordinates of physics/kinematics.py."""
        kernel_dynamics(self.model, self.state, self.params)
        nd = self.model_np.n_dofs
        mass = self.state.mass_matrix.to_numpy()[:, :nd, :nd]
        return mass, self.state.qfrc_bias.to_numpy()[:, 0, :nd]

    def errno(self) -> np.ndarray:
        """(N,) int32 error codes, 0 ok (see ERROR_NAMES)."""
        return self.state.errno.to_numpy()


def _rows(x, n: int, width: int) -> np.ndarray:
    """x broadcast to a C-contiguous float64 (n, width) array."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1:
        a = np.broadcast_to(a, (n, a.shape[0]))
    if a.shape[1] < width:
        a = np.concatenate([a, np.zeros((n, width - a.shape[1]))], 1)
    return np.ascontiguousarray(a, dtype=np.float64)
