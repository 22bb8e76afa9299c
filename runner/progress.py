"""Progress reporting for experiments (dependency-free).

    with progress.task("search", total=2000) as t:
        for ...:
            t.advance(1, best=3.2)
    with progress.phase("figures"):
        ...
    progress.log("found network 17")

On a terminal a task is one live line (``search 120/2000 6% 40.1/s ETA 47s
best=3.2``) redrawn at most 10 times a second; otherwise (a log file, CI)
plain lines at the start, at most every ``interval`` seconds, and at the end.
``quiet`` silences everything but ``error``. Every task and phase is timed;
``timings`` feeds the manifest.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

_REDRAW_S = 0.1


def format_duration(seconds: float) -> str:
    """``0.4s``, ``12s``, ``3m05s``, ``2h01m``."""
    if seconds < 10:
        return f"{seconds:.1f}s"
    s = int(round(seconds))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


def _format_field(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


class Progress:
    """Reporter handed to experiments.

    Args:
        stream: where progress goes (default ``sys.stdout``).
        quiet: print nothing but errors.
        tty: force live-line mode on/off (default: ``stream.isatty()``).
        interval: seconds between plain progress lines when not on a terminal.
        clock: monotonic time source in seconds (tests inject a fake one).
        err_stream: where ``error`` goes (default ``sys.stderr``).
    """

    def __init__(
        self,
        stream: TextIO | None = None,
        quiet: bool = False,
        tty: bool | None = None,
        interval: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
        err_stream: TextIO | None = None,
    ):
        self.stream = stream if stream is not None else sys.stdout
        self.err_stream = err_stream
        self.quiet = quiet
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty and isatty())
        self.tty = tty
        self.interval = interval
        self.clock = clock
        self.timings: dict[str, float] = {}
        self._live: Task | None = None

    def task(self, name: str, total: int | None = None) -> Task:
        """Start a counted task (use as a context manager, or call ``close``)."""
        return Task(self, name, total)

    def phase(self, name: str) -> Task:
        """A timed phase without a count: ``with progress.phase("figures"): ...``."""
        return Task(self, name, None, counted=False)

    def log(self, message: str) -> None:
        """A plain line (suppressed when quiet)."""
        if not self.quiet:
            self._clear_live()
            self._write(message + "\n")

    def error(self, message: str) -> None:
        """An error line, always shown (on stderr)."""
        self._clear_live()
        stream = self.err_stream if self.err_stream is not None else sys.stderr
        stream.write(message + "\n")
        stream.flush()

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()

    def _clear_live(self) -> None:
        if self._live is not None and self.tty and not self.quiet:
            self._write("\r\x1b[K")
            self._live._drawn = False

    def _record(self, name: str, seconds: float) -> None:
        # Repeated names (a phase per run) add up.
        self.timings[name] = self.timings.get(name, 0.0) + seconds


class Task:
    """A running task; ``advance(n, **fields)`` reports ``n`` more items done.

    Extra ``fields`` (``best=3.2``) are shown after the counts and kept until
    replaced.
    """

    def __init__(self, progress: Progress, name: str, total: int | None, counted: bool = True):
        self.progress = progress
        self.name = name
        self.total = total
        self.counted = counted
        self.done = 0
        self.fields: dict[str, Any] = {}
        self.closed = False
        self._start = progress.clock()
        self._last_print = self._start
        self._last_draw = -float("inf")
        self._drawn = False
        p = progress
        if not p.quiet:
            if p.tty:
                p._live = self
                self._draw(force=True)
            else:
                what = f" ({total} to do)" if counted and total is not None else ""
                p._write(f"{name}: started{what}\n")

    def __enter__(self) -> Task:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(failed=exc_type is not None)

    @property
    def _finished(self) -> bool:  # the end line follows; no periodic line for it
        return self.total is not None and self.done >= self.total

    @property
    def elapsed(self) -> float:
        return self.progress.clock() - self._start

    def advance(self, n: int = 1, **fields: Any) -> None:
        self.done += n
        self.set(**fields)

    def set(self, **fields: Any) -> None:
        """Update the extra fields without advancing."""
        self.fields.update(fields)
        p = self.progress
        if p.quiet or self.closed:
            return
        now = p.clock()
        if p.tty:
            self._draw()
        elif now - self._last_print >= p.interval and not self._finished:
            self._last_print = now
            p._write(self.line() + "\n")

    def line(self, final: bool = False) -> str:
        """The status text: name, counts, percent, rate, ETA, fields."""
        elapsed = max(self.elapsed, 1e-9)
        parts = [self.name]
        if self.counted:
            parts.append(f"{self.done}/{self.total}" if self.total is not None else f"{self.done}")
            if self.total:
                parts.append(f"{100 * self.done / self.total:.0f}%")
            rate = self.done / elapsed
            if self.done:
                parts.append(f"{rate:.3g}/s")
            if final:
                parts.append(f"in {format_duration(elapsed)}")
            elif self.total is not None and self.done:
                parts.append(f"ETA {format_duration(max(self.total - self.done, 0) / rate)}")
            else:
                parts.append(format_duration(elapsed))
        else:
            parts.append(f"done in {format_duration(elapsed)}" if final else "...")
        parts.extend(f"{k}={_format_field(v)}" for k, v in self.fields.items())
        return " ".join(parts)

    def _draw(self, force: bool = False) -> None:
        p = self.progress
        now = p.clock()
        if not force and now - self._last_draw < _REDRAW_S:
            return
        self._last_draw = now
        # A wrapped line could not be redrawn in place: cut it to the width.
        width = shutil.get_terminal_size((100, 24)).columns - 1
        p._write("\r\x1b[K" + self.line()[:width])
        self._drawn = True

    def close(self, failed: bool = False) -> None:
        """Finish the task: record its time and print the final line."""
        if self.closed:
            return
        self.closed = True
        p = self.progress
        p._record(self.name, self.elapsed)
        if p._live is self:
            p._live = None
        if p.quiet:
            return
        line = self.line(final=True) + (" (failed)" if failed else "")
        if p.tty:
            p._write("\r\x1b[K" + line + "\n")
        else:
            p._write(line + "\n")
