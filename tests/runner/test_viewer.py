"""Recordings rendered for real, in rerun's own viewer, headless.

The viewer needs a Vulkan driver (on a machine without a GPU, Mesa's software
one: ``apt-get install -y --no-install-recommends mesa-vulkan-drivers``, which
``.ci/run`` does). Where the viewer cannot start, these tests skip and say why.
Every wait is bounded (``runner.see.screenshot``), and a watchdog kills the viewer
if a test ever outlives ``_WATCHDOG_S``, so a stuck viewer cannot hang CI.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from PIL import Image

from physics.model import build_model
from runner import cli
from runner.see import recording
from runner.see.screenshot import HeadlessViewer, ViewerUnavailable
from tests.runner.biped_synth import synthetic_walk

_WATCHDOG_S = 120.0
_MIN_PIXELS = 300  # a 0.5 m leg at this camera distance covers ~1000+ pixels at 800x500
_HALF_PERIOD = 60  # steps: the synthetic gait's period is 1.2 s at dt = 0.01


def biped_masks(png) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of the left (blue) and right (orange) limbs, shading included."""
    a = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    orange = (r > 150) & (g > 50) & (g < 170) & (b < 70)
    blue = (b > 110) & (r < 90) & (g > 50)
    return blue, orange


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    model = build_model("simple")
    path = tmp_path_factory.mktemp("viewer") / "replay.rrd"
    recording.write_replay(path, model, synthetic_walk(model, n_steps=150))
    return path


@pytest.fixture(scope="module")
def viewer(replay):
    v = HeadlessViewer([replay], size=(800, 500), start_timeout=30, load_timeout=30)
    try:
        v.__enter__()
    except ViewerUnavailable as e:
        pytest.skip(f"rerun's headless viewer cannot start here: {e}")
    watchdog = threading.Timer(_WATCHDOG_S, v.close)
    watchdog.daemon = True
    watchdog.start()
    yield v
    watchdog.cancel()
    v.close()


def test_the_biped_is_drawn_and_moves_with_the_time_cursor(viewer, tmp_path):
    a = viewer.screenshot(tmp_path / "a.png", step=10, view="biped")
    b = viewer.screenshot(tmp_path / "b.png", step=10 + _HALF_PERIOD, view="biped")
    blue_a, orange_a = biped_masks(a)
    blue_b, orange_b = biped_masks(b)
    for mask in (blue_a, orange_a, blue_b, orange_b):
        assert mask.sum() > _MIN_PIXELS
    # Half a period later the legs have swapped: the limb pixels are elsewhere.
    legs_a, legs_b = blue_a | orange_a, blue_b | orange_b
    moved = (legs_a ^ legs_b).sum() / max(legs_a.sum(), 1)
    assert moved > 0.3


def test_the_default_layout_shows_the_3d_view_and_the_plots(viewer):
    state = viewer.wait_loaded()
    views = {v.name: v.view_class for v in state.views}
    assert views == {
        "biped": "3D",
        "activations: hip (solid), knee (dotted)": "TimeSeries",
        "joint angles (deg)": "TimeSeries",
    }
    assert all(not v.reports for v in state.views), [v.reports for v in state.views]


def test_cpg_view_screenshot(replay, tmp_path, capsys):
    out = tmp_path / "shot.png"
    code = cli.main(
        ["view", str(replay), "--screenshot", str(out), "--step", "40", "--size", "640x400"]
    )
    err = capsys.readouterr().err
    if code == 1 and "cannot start here" in err:
        pytest.skip(err.strip())
    assert code == 0, err
    assert Image.open(out).size == (640, 400)
    blue, orange = biped_masks(out)
    assert blue.sum() > 100 and orange.sum() > 100


def test_cpg_view_without_display_serves_on_localhost(replay, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", str(replay), "--dry-run", "--port", "9999"]) == 0
    out = capsys.readouterr()
    cmd = out.out.split()
    assert cmd[1:6] == ["--bind", "127.0.0.1", "--port", "9999", "--serve-web"]
    assert cmd[-1] == str(replay)
    assert "rerun --connect rerun+http://127.0.0.1:9999/proxy" in out.err
    assert "ssh -L 9090:127.0.0.1:9090 -L 9999:127.0.0.1:9999" in out.err
