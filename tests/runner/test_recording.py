"""Rerun recordings: biped replays from plain arrays, read back from the .rrd."""

from __future__ import annotations

import json

import numpy as np
import pytest
from rerun.chunk import RrdReader

from physics.model import build_model, quat_to_mat
from runner import cli, saved
from runner.experiments import EXPERIMENTS
from runner.measure import trajectory
from runner.rundir import RunDir
from runner.see import recorders, recording
from tests.runner.biped_synth import synthetic_walk
from tests.runner.saved_runs import census_run, evolution_run, fig1_run, fig2_run

_TOL_F32 = 1e-6  # positions are logged as float32


def read_rrd(path) -> dict[str, list[dict]]:
    """Entity path -> rows (dicts of column name -> value), static rows first,
    then by step."""
    out: dict[str, list[dict]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).extend(chunk.to_record_batch().to_pylist())
    for rows in out.values():
        rows.sort(key=lambda r: -1 if r.get("step") is None else r["step"])
    return out


def column(rows: list[dict], name: str) -> list:
    return [r[name] for r in rows if r.get(name) is not None]


@pytest.fixture(scope="module")
def simple():
    return build_model("simple")


@pytest.fixture(scope="module")
def replay(simple, tmp_path_factory):
    traj = synthetic_walk(simple, n_steps=120)
    path = tmp_path_factory.mktemp("replay") / "replay.rrd"
    recording.write_replay(path, simple, traj, ground=8.6, info="# champion\nfitness 1.0")
    return traj, path, read_rrd(path)


def test_every_body_follows_its_world_pose(simple, replay):
    traj, _, ents = replay
    for i_b, body in enumerate(simple.body_name):
        rows = [r for r in ents[f"/world/champion/{body}"] if r.get("step") is not None]
        assert [r["step"] for r in rows] == list(range(traj.n_steps))
        pos = np.array([r["Transform3D:translation"][0] for r in rows])
        np.testing.assert_allclose(pos, traj.body_pos[:, i_b], atol=_TOL_F32)
        xyzw = np.array([r["Transform3D:quaternion"][0] for r in rows])
        rot = np.array([quat_to_mat(np.r_[q[3], q[:3]]) for q in xyzw])
        want = np.array([quat_to_mat(q) for q in traj.body_quat[:, i_b]])
        np.testing.assert_allclose(rot, want, atol=1e-6)


def test_timelines_count_steps_and_simulated_seconds(replay):
    traj, _, ents = replay
    rows = ents["/world/champion/hip"]
    secs = [r["sim_time"].total_seconds() for r in rows if r.get("sim_time") is not None]
    np.testing.assert_allclose(secs, np.arange(traj.n_steps) * traj.dt, atol=1e-9)


def test_bodies_have_their_real_shapes_and_sizes(replay):
    _, _, ents = replay
    thigh = ents["/world/champion/left_thigh/cylinder"][0]
    assert thigh["Cylinders3D:lengths"] == pytest.approx([0.5])
    assert thigh["Cylinders3D:radii"] == pytest.approx([0.05])
    assert thigh["Cylinders3D:centers"][0] == pytest.approx([0.0, 0.0, -0.25])
    hip = ents["/world/champion/hip/cylinder"][0]
    assert hip["Cylinders3D:lengths"] == pytest.approx([0.2])
    foot = ents["/world/champion/right_foot/box"][0]
    assert np.array(foot["Boxes3D:half_sizes"]) == pytest.approx(
        np.tile([0.0025, 0.05, 0.005], (6, 1))
    )
    assert len(foot["Boxes3D:quaternions"]) == 6


def test_complete_biped_has_trunk_box_arms_and_sphere_head(tmp_path):
    model = build_model("complete")
    traj = synthetic_walk(model, n_steps=10)
    ents = read_rrd(recording.write_replay(tmp_path / "c.rrd", model, traj))
    head = ents["/world/champion/head/sphere"][0]
    assert head["Ellipsoids3D:half_sizes"] == [pytest.approx([0.08, 0.08, 0.08])]
    assert head["Ellipsoids3D:centers"] == [pytest.approx([0.0, 0.0, 0.08])]
    trunk = ents["/world/champion/trunk/box"][0]
    assert trunk["Boxes3D:half_sizes"] == [pytest.approx([0.05, 0.1, 0.35])]
    assert "/world/champion/left_arm/cylinder" in ents
    # Shoulder nodes are neither hip nor knee nodes.
    other = column(ents["/signals/champion/activation/other"], "Scalars:scalars")
    assert np.shape(other) == (10, 5)  # 2 ankles, 2 shoulders, neck


def test_capsule_starts_half_a_length_below_its_centre():
    model = build_model("simple")
    geom_type = list(model.geom_type)
    geom_type[1] = "capsule"  # the left thigh, along its local z, centred at z = -0.25
    capsuled = type(model)(**{**model.__dict__, "geom_type": tuple(geom_type)})
    shapes = recording.body_shapes(capsuled, int(model.geom_body[1]))
    caps = shapes["capsule"]
    assert caps.translations.as_arrow_array().to_pylist()[0] == pytest.approx([0, 0, -0.5])
    assert caps.lengths.as_arrow_array().to_pylist() == pytest.approx([0.5])


def test_centre_of_mass_and_contacts_per_step(replay):
    traj, _, ents = replay
    com = [
        r["Points3D:positions"][0] for r in ents["/world/champion/com"] if r.get("step") is not None
    ]
    np.testing.assert_allclose(com, traj.com, atol=_TOL_F32)
    counts = [
        len(r["Points3D:positions"])
        for r in ents["/world/champion/contacts"]
        if r.get("step") is not None
    ]
    assert counts == [2 if k % 2 == 0 else 1 for k in range(traj.n_steps)]


def test_hip_nodes_solid_knee_nodes_dotted_and_joint_angles(simple, replay):
    traj, _, ents = replay
    groups = recording.node_groups(simple)
    assert groups == {"hip": [0, 3], "knee": [1, 4], "other": [2, 5]}
    for group, style in (("hip", "SeriesLines"), ("knee", "SeriesPoints")):
        rows = ents[f"/signals/champion/activation/{group}"]
        assert any(k.startswith(style + ":") for k in rows[0])
        values = column(rows, "Scalars:scalars")
        np.testing.assert_allclose(values, traj.activation[:, groups[group]], atol=1e-12)
    angles = column(ents["/signals/champion/joint_angle"], "Scalars:scalars")
    np.testing.assert_allclose(angles, np.rad2deg(traj.joint_q), atol=1e-9)


def test_replay_carries_its_layout_ground_and_info(replay):
    _, path, ents = replay
    assert RrdReader(path).blueprints(), "no default blueprint in the file"
    assert "/world/ground" in ents and "/world/ground/grid" in ents
    quat = ents["/world/ground"][0]["Boxes3D:quaternions"][0]
    # The slab is turned about +y so that +x rises by 8.6 degrees.
    assert quat == pytest.approx([0.0, -np.sin(np.deg2rad(4.3)), 0.0, np.cos(np.deg2rad(4.3))])
    assert "fitness 1.0" in ents["/info/champion"][0]["TextDocument:text"][0]


def test_bad_shapes_name_the_array(simple):
    traj = synthetic_walk(simple, n_steps=5)
    bad = trajectory.BipedTrajectory(**{**traj.__dict__, "com": traj.com[:, :2]})
    with pytest.raises(ValueError, match=r"BipedTrajectory.com: shape \(5, 2\), expected \(5, 3\)"):
        bad.check(simple)


def test_mat_to_quat_inverts_quat_to_mat_including_half_turns():
    rng = np.random.default_rng(0)
    quats = rng.normal(size=(200, 4))
    axes = [[1, -1, 0], [0, 1, -1], [1, 0, 0], [0, 0, 1], [1, 1, 1]]
    quats = np.concatenate([quats, np.c_[np.zeros(5), axes]])  # 180-degree turns
    rots = np.array([quat_to_mat(q) for q in quats])
    back = trajectory.mat_to_quat(rots)
    np.testing.assert_allclose([quat_to_mat(q) for q in back], rots, atol=1e-12)
    assert (back[:, 0] >= 0).all()


def test_kinematic_com_of_standing_biped_lies_above_the_feet(simple):
    p0, q0, j0 = simple.standing_pose()
    traj = trajectory.kinematic_trajectory(
        simple, p0[None], q0[None], j0[None], np.zeros((1, 6)), 0.01
    )
    assert traj.com[0, :2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert 0.5 < traj.com[0, 2] < p0[2]


def test_many_bipeds_stay_small(simple, tmp_path):
    """Size bound of the colleague's budget (100 bipeds x 800 steps ~ 25 MB),
    at 10 bipeds; bodies, com and contacts, no signals."""
    traj = synthetic_walk(simple, n_steps=800)
    path = tmp_path / "pop.rrd"
    with recording.open_rrd(path) as rec:
        for k in range(10):
            recording.log_biped(rec, simple, traj, name=f"b{k}", signals=False)
    assert path.stat().st_size < 10 * 0.3e6


def test_a_failed_recording_leaves_no_file(tmp_path):
    with pytest.raises(RuntimeError), recording.open_rrd(tmp_path / "x.rrd") as rec:
        rec.log("a", recording.rr.Points3D([[0, 0, 0]]))
        raise RuntimeError("boom")
    assert not (tmp_path / "x.rrd").exists()
    assert list(tmp_path.iterdir()) == []
    RunDir(tmp_path)  # the directory itself is still usable


# ---------------------------------------------------------------------------
# Recordings of the CTRNN studies, from their saved data.


def test_fig1_recording_lays_out_six_phase_plots_and_the_series(tmp_path):
    rd = fig1_run(tmp_path / "f")
    path = recorders.record_run(rd.path)
    assert path == rd.path / "recording.rrd"
    ents = read_rrd(path)
    for variant in ("center_crossing", "adaptive"):
        for start in (0, 1, 2):
            orbit = ents[f"/fig1/{variant}/start{start}/plot/orbit"][0]["LineStrips2D:strips"]
            assert len(orbit[0]) == 300
            state = ents[f"/fig1/{variant}/start{start}/plot/state"]
            assert len([r for r in state if r.get("step") is not None]) == 300
            series = column(ents[f"/fig1/{variant}/activation/start{start}"], "Scalars:scalars")
            assert np.shape(series) == (300, 2)
    assert RrdReader(path).blueprints()


def test_fig2_and_census_recordings(tmp_path):
    ents = read_rrd(recorders.record_run(fig2_run(tmp_path / "f2").path))
    assert {"/fig2/var0/run0/plot/orbit", "/fig2/var1/run1/plot/orbit"} <= set(ents)
    assert np.shape(column(ents["/fig2/var1/activation"], "Scalars:scalars")) == (200, 2)
    ents = read_rrd(recorders.record_run(census_run(tmp_path / "c").path))
    assert ents["/census/setting0"][0]["BarChart:values"] is not None
    assert (
        "| N = 5, tau in [0.5, 10.0] | 0.010 | 0.250 |"
        in (ents["/census/table"][0]["TextDocument:text"][0])
    )


def test_cpg_run_writes_the_recording_after_the_data(tmp_path, monkeypatch):
    """The CLI hook: a run of a kind with a recorder ends with recording.rrd,
    timed as the phase 'recording'; a broken recorder only warns."""

    fig1_run(tmp_path / "src")

    def fake_fig1(config, rundir, progress):
        for name in ("trajectories.npz", "starts.csv"):
            rundir.write_bytes(name, (tmp_path / "src" / name).read_bytes())
        return {}

    monkeypatch.setitem(EXPERIMENTS, "fig1_initial_conditions", fake_fig1)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "f.toml").write_text('[experiment]\nkind = "fig1_initial_conditions"\n')
    assert cli.main(["run", "f.toml", "--out", "out", "-q"]) == 0
    assert (tmp_path / "out" / "recording.rrd").is_file()
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert "recording" in manifest["timings"]["phases_s"]

    def broken(run_dir):
        raise RuntimeError("no luck")

    monkeypatch.setitem(recorders.RECORDERS, "fig1_initial_conditions", broken)
    assert cli.main(["run", "f.toml", "--out", "out2", "-q"]) == 0
    assert not (tmp_path / "out2" / "recording.rrd").exists()
    assert "RuntimeError: no luck" in (tmp_path / "out2" / "recording-error.log").read_text()
    assert json.loads((tmp_path / "out2" / "manifest.json").read_text())["status"] == "complete"


def test_evolution_recording_curves_and_champions(tmp_path):
    rd = evolution_run(tmp_path / "e", n_runs=3, n_gen=6)
    path = recorders.record_run(rd.path)
    ents = read_rrd(path)
    summary = column(ents["/fitness/adaptive/summary"], "Scalars:scalars")
    assert np.shape(summary) == (6, 6)
    best = 3 * np.linspace(0.1, 1.0, 6)[:, None] + 0.01 * np.arange(3)[None]
    np.testing.assert_allclose(np.array(summary)[:, 0], best.mean(1), atol=1e-12)
    np.testing.assert_allclose(np.array(summary)[:, 2], best.mean(1) + best.std(1), atol=1e-12)
    assert np.shape(column(ents["/fitness/random/runs"], "Scalars:scalars")) == (6, 3)
    table = ents["/champions"][0]["TextDocument:text"][0]
    assert "| adaptive_002 | 102 | 3.020 | 5 |" in table
    assert not any(e.startswith("/world") for e in ents)  # replays are their own files


def test_trajectory_round_trips_with_its_model(simple, tmp_path):

    traj = synthetic_walk(simple, n_steps=30)
    heavy = build_model("simple", mass_scale=5.0)
    trajectory.save(RunDir(tmp_path), "t.npz", heavy, traj, fitness=2.5, slope_deg=8.6)
    model, back, meta = trajectory.load(tmp_path / "t.npz")
    assert meta == {"fitness": 2.5, "slope_deg": 8.6}
    assert model.mass_scale == 5.0 and model.body_name == simple.body_name
    for f in ("body_pos", "body_quat", "com", "activation", "joint_q", "contact_pos"):
        np.testing.assert_array_equal(getattr(back, f), getattr(traj, f))
    assert back.contact_count is None and back.dt == traj.dt


def test_a_coef_sweep_is_recorded_per_coef(tmp_path):
    rd = evolution_run(tmp_path / "e", n_runs=2, n_gen=3, replay=False)
    rows = saved.rows(rd.path / "generations.csv")
    for r in rows:
        r["coef"] = {"random": 0.005, "center_crossing": 0.01, "adaptive": 0.1}[r["strategy"]]
    rd.write_csv("generations.csv", rows)
    ents = read_rrd(recorders.record_run(rd.path))
    assert {"/fitness/coef_0.005/summary", "/fitness/coef_0.1/summary"} <= set(ents)


def test_a_sweep_is_recorded_per_point(tmp_path):
    rd = evolution_run(tmp_path / "e", n_runs=2, n_gen=3, replay=False)
    rows = saved.rows(rd.path / "generations.csv")
    for r in rows:
        r["point"] = "mass_scale=2" if r["strategy"] == "adaptive" else "mass_scale=1"
    rd.write_csv("generations.csv", rows)
    ents = read_rrd(recorders.record_run(rd.path))
    assert {"/fitness/mass_scale_1/summary", "/fitness/mass_scale_2/summary"} <= set(ents)


def test_stairs_are_drawn_as_their_floor_and_one_block_per_step(simple, tmp_path):
    """Stairs (physics.ground.Stairs) in a replay: the floor up to the first riser, then a
    block per step from the floor to its tread, the top one to the end of the range."""
    from physics.ground import Stairs

    stairs = Stairs(first=1.0, rise=0.05, run=0.5, count=3)
    traj = synthetic_walk(simple, n_steps=20)
    path = tmp_path / "stairs.rrd"
    recording.write_replay(path, simple, traj, ground=stairs)
    row = read_rrd(path)["/world/ground"][0]
    centers, halves = row["Boxes3D:centers"], row["Boxes3D:half_sizes"]
    assert len(centers) == 1 + stairs.count
    for i in range(stairs.count):
        top = centers[1 + i][2] + halves[1 + i][2]
        low_x = centers[1 + i][0] - halves[1 + i][0]
        assert top == pytest.approx(stairs.tread_z(i)) and low_x == pytest.approx(stairs.riser_x(i))
    assert centers[0][2] + halves[0][2] == pytest.approx(0.0)
