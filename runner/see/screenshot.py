"""Screenshots of recordings in rerun's own viewer, headless.

``HeadlessViewer`` starts ``rerun --headless`` on 127.0.0.1 (a free port) on
some ``.rrd`` files, drives it through ``rerun.experimental.ViewerClient``
(time cursor, screenshots of the whole window or of one view) and stops it.
It needs a Vulkan driver; on a machine without a GPU, Mesa's software one
(Debian: ``apt-get install mesa-vulkan-drivers``). Where the viewer cannot
start, ``ViewerUnavailable`` says why (the viewer's last log lines).

Every wait is bounded: starting (``start_timeout``), loading (``load_timeout``)
and each client call (the client's own 15 s), and the viewer's process group
is killed on exit.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path


def rerun_command() -> list[str]:
    """The rerun executable: the ``rerun_cli`` package's binary itself (signals
    reach it, not a Python wrapper), else the CLI next to this Python, else on
    PATH, else ``python -m rerun``."""
    try:
        import rerun_cli  # deferred: an optional package, tried where it is used

        exe = Path(rerun_cli.__file__).parent / "rerun"
        if exe.is_file():
            return [str(exe)]
    except ImportError:
        pass
    here = Path(sys.executable).parent / "rerun"
    if here.is_file():
        return [str(here)]
    found = shutil.which("rerun")
    return [found] if found else [sys.executable, "-m", "rerun"]


_LOG_TAIL = 6


class ViewerUnavailable(Exception):
    """The headless viewer could not start here (one line with the reason)."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class HeadlessViewer:
    """A headless rerun viewer on ``files``; use as a context manager.

    Attributes:
        port: its gRPC port on 127.0.0.1.
        client: the connected ``ViewerClient``.
        log_path: where the viewer's output goes.
    """

    def __init__(
        self,
        files: Sequence[str | Path],
        size: tuple[int, int] = (1280, 800),
        start_timeout: float = 30.0,
        load_timeout: float = 30.0,
    ):
        self.files = [str(f) for f in files]
        self.size = size
        self.start_timeout = start_timeout
        self.load_timeout = load_timeout
        self.port = free_port()
        self._tmp = tempfile.TemporaryDirectory(prefix="cpg-viewer-")
        self.log_path = Path(self._tmp.name) / "viewer.log"
        self.proc: subprocess.Popen | None = None
        self.client = None

    def __enter__(self) -> HeadlessViewer:
        try:
            self._start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _log_tail(self) -> str:
        """The viewer's panic or error lines (else its last lines), plus a hint
        when it found no graphics adapter."""
        try:
            lines = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        lines = [ln.strip() for ln in lines if ln.strip()]
        keep = [ln for ln in lines if "panicked at" in ln or " ERROR " in ln or "error:" in ln]
        text = " | ".join((keep or lines)[-_LOG_TAIL:])
        if "render context" in text or "adapter" in text:
            text += " (no Vulkan driver? apt-get install mesa-vulkan-drivers)"
        return text

    def _start(self) -> None:
        from rerun.experimental import ViewerClient  # deferred: rerun takes 0.4 s to import

        env = dict(os.environ)
        runtime = Path(self._tmp.name) / "xdg"
        runtime.mkdir(mode=0o700)
        env.setdefault("XDG_RUNTIME_DIR", str(runtime))
        cmd = [
            *rerun_command(),
            "--headless",
            "--bind",
            "127.0.0.1",
            "--port",
            str(self.port),
            "--hide-welcome-screen",
            "--window-size",
            f"{self.size[0]}x{self.size[1]}",
            *self.files,
        ]
        log = open(self.log_path, "wb")
        try:
            self.proc = subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )
        except OSError as e:
            raise ViewerUnavailable(f"cannot start {cmd[0]}: {e}") from e
        finally:
            log.close()
        deadline = time.monotonic() + self.start_timeout
        last = None
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise ViewerUnavailable(
                    f"rerun --headless exited with status {self.proc.returncode}: "
                    f"{self._log_tail()}"
                )
            try:
                client = ViewerClient.connect(f"rerun+http://127.0.0.1:{self.port}/proxy")
                # The gRPC server answers before the renderer is up (and before it
                # panics without a graphics adapter): ready means a recording is in.
                if client.get_state().recordings:
                    self.client = client
                    return
                last = "no recording loaded yet"
            except Exception as e:  # not listening yet
                last = f"{type(e).__name__}: {e}"
            time.sleep(0.25)
        raise ViewerUnavailable(
            f"rerun --headless did not answer within {self.start_timeout:.0f} s "
            f"({last}); {self._log_tail()}"
        )

    def wait_loaded(self):
        """The viewer's state once every file is loaded (bounded by ``load_timeout``)."""
        deadline = time.monotonic() + self.load_timeout
        while True:
            state = self.client.get_state()
            if state.recordings and not state.loading and state.views:
                return state
            if time.monotonic() > deadline:
                raise TimeoutError(f"viewer still loading after {self.load_timeout:.0f} s")
            time.sleep(0.2)

    def view_id(self, name: str) -> str:
        """The id of the view titled ``name`` in the current blueprint."""
        state = self.wait_loaded()
        for v in state.views:
            if v.name == name:
                return v.view_id
        raise KeyError(f"no view {name!r}; views: {[v.name for v in state.views]}")

    def screenshot(
        self,
        path: str | Path,
        step: int | None = None,
        view: str | None = None,
        settle: float = 0.5,
    ) -> Path:
        """Save a PNG of the window (or of the view titled ``view``) with the
        time cursor paused at ``step`` of the ``step`` timeline, ``settle``
        seconds after the seek (the start-up notice fades after about 5 s)."""
        self.wait_loaded()
        if step is not None:
            self.client.set_time("step", sequence=int(step), play_state="paused")
        view_id = None if view is None else self.view_id(view)
        path = Path(path).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        # The viewer repaints on its own clock; a frame after the seek is enough.
        time.sleep(settle)
        self.client.save_screenshot(str(path), view_id=view_id)
        return path

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                    self.proc.wait(timeout=5)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    pass
        self.proc = None
        self._tmp.cleanup()
