"""The contact readings of issue 23 (docs/physics.md, "Two readings of a contact"): which
points are contact rows (speculative or only penetrating, as in ODE), the friction bound
(Coulomb cone or ODE's box), and which points are candidates (hull or every corner).
Each test pins what one reading does that the other does not."""

import numpy as np
import pytest

from physics.contacts import contact_candidates
from physics.model import N_FOOT_BOXES, build_model

HALF = 0.05  # m: half side of the "box" kind (0.1 m cube)
DT = 0.01
ODE_CONTACTS = dict(contact_margin=0.0, speculative_contacts=False, slop=0.0)


def _drop(box, v, gap, steps, **settings):
    """Release the box with its bottom face ``gap`` above the plane at speed ``v``
    downward, without gravity; the deepest penetration after each step."""
    box.configure(gravity=0.0, **settings)
    box.reset(base_pos=[0.0, 0.0, HALF + gap], qvel=[0.0, 0.0, -v, 0.0, 0.0, 0.0])
    depth = []
    for _ in range(steps):
        box.step(1)
        depth.append(HALF - box.base_pose()[0][0, 2])
    return np.array(depth)


def test_speculative_contacts_stop_a_falling_box_at_the_surface(box):
    depth = _drop(box, v=1.0, gap=1e-3, steps=6)
    assert np.all(depth < 1e-9)
    assert np.all(box.errno() == 0)


@pytest.mark.parametrize("beta", [0.2, 0.5])
def test_ode_contacts_sink_for_a_step_then_the_erp_ejects_the_box(box, beta):
    """ODE's reading: no row until a point penetrates, so the box moves the whole step
    (1 m/s x 10 ms from 1 mm above: d = 9 mm deep). The next step's row asks for a
    separating velocity of at least beta d / dt, and nothing takes that velocity away
    again (no gravity): the box leaves at that speed, depth_k = d (1 - beta (k - 1)), and
    flies on. A penetration is paid back as a kick out of the ground (issue 23)."""
    depth = _drop(box, v=1.0, gap=1e-3, steps=6, beta=beta, **ODE_CONTACTS)
    expect = 9e-3 * (1.0 - beta * np.arange(6))
    np.testing.assert_allclose(depth, expect, rtol=0, atol=1e-8)


def test_a_contact_margin_alone_makes_rows_of_points_not_yet_touching(box):
    """Without look-ahead but with a margin the 1 mm gap is already a row: the box
    closes it and stops, as under the speculative default."""
    depth = _drop(box, v=1.0, gap=1e-3, steps=3, contact_margin=2e-3, speculative_contacts=False)
    assert np.all(depth < 1e-9)


@pytest.mark.parametrize("model", ["cone", "box"])
def test_friction_bound_of_a_sliding_box(box, model):
    """A 1 kg box slides at 1 m/s on its four bottom corners with friction 0.5. Coulomb's
    cone bounds the friction by mu times the normal force: it decelerates at mu g. ODE's
    box bound is mu newtons per contact point and direction, whatever the load: 4 mu /
    m. (With maximum friction that makes a contact point hold sideways while it carries
    nothing, as a foot being pushed out of the ground does.)"""
    mu, steps = 0.5, 5
    box.configure(friction=mu, friction_model=model)
    box.reset(base_pos=[0.0, 0.0, HALF], qvel=[1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    box.step(steps)
    mass = box.model_np.body_mass[0]
    decel = mu * 9.81 if model == "cone" else 4 * mu / mass
    assert abs(mass - 1.0) < 1e-12
    assert abs(box.qvel()[0, 0] - (1.0 - steps * DT * decel)) < 1e-9
    assert np.abs(box.qvel()[0, 3:]).max() < 1e-4  # it slides, it does not tip (rad/s)


def _creep(box, cfm, slope_deg=30.0, steps=40):
    """(velocity along the slope, m/s, positive downhill; its change over the last 10
    steps) of the box resting flat on the slope, on its four bottom corners, under maximum
    friction."""
    s = np.deg2rad(slope_deg)
    box.configure(slope_deg=slope_deg, friction_cfm=cfm)
    box.reset(base_pos=HALF * np.array([-np.sin(s), 0.0, np.cos(s)]),
              base_quat=[np.cos(-s / 2), 0.0, np.sin(-s / 2), 0.0])  # fmt: skip
    box.step(steps - 10)
    down = np.array([-np.cos(s), 0.0, -np.sin(s)])  # the slope rises along +x
    v0 = box.qvel()[0, :3] @ down
    box.step(10)
    v = box.qvel()[0, :3] @ down
    return v, v - v0


@pytest.mark.parametrize("cfm", [1e-4, 1e-3])
def test_friction_compliance_lets_a_loaded_contact_creep(box, cfm):
    """ODE's CFM on the friction rows (physics.friction_cfm): a soft row J v = -(cfm / dt)
    lambda. A rigid 1 kg box on a 30 deg slope under maximum friction shares its downhill
    load m g sin(30 deg) equally among its four corners' rows, so it creeps downhill at
    the steady rate cfm m g sin(30 deg) / 4, as ODE's force-dependent slip makes it (the
    same box in ODE: tests/bench/test_ode_engine.py). Rigid rows (0, the default) hold it."""
    v, dv = _creep(box, cfm)
    mass = box.model_np.body_mass[0]
    expect = cfm * mass * 9.81 * np.sin(np.deg2rad(30.0)) / 4
    np.testing.assert_allclose(v, expect, rtol=1e-4)  # + the direct solve's 1e-8 (rel.)
    assert abs(dv) < 1e-9 * expect  # steady
    rigid, _ = _creep(box, 0.0)
    assert abs(rigid) < 1e-9


def test_unknown_settings_are_refused(box):
    with pytest.raises(ValueError, match="friction_model"):
        box.configure(friction_model="ice")
    with pytest.raises(TypeError, match="unknown settings"):
        box.configure(erp=0.2)


def test_contact_points_all_adds_the_arch_s_inner_corners():
    hull = build_model("simple", foot_segment_length=0.1)
    every = build_model("simple", foot_segment_length=0.1, contact_points="all")
    hb, hp, _ = contact_candidates(hull)
    ab, ap, _ = contact_candidates(every)
    foot = hull.body_name.index("left_foot")
    assert (hb == foot).sum() == 28
    assert (ab == foot).sum() == 8 * N_FOOT_BOXES  # every corner of the six sole boxes
    for p in hp[hb == foot]:  # the hull's points are among them
        assert np.min(np.linalg.norm(ap[ab == foot] - p, axis=1)) < 1e-12
    with pytest.raises(ValueError, match="contact_points"):
        build_model("simple", contact_points="some")
