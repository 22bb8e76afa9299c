"""Progress reporting for experiments: ``rich.progress`` on a terminal, plain lines elsewhere,
and the timings that go into manifest.json.

    with progress.task("search", total=2000) as t:
        for ...:
            t.advance(1, best=3.2)
    with progress.phase("figures"):
        ...
    progress.log("found network 17")

On a terminal every open task and phase is a row of a live ``rich.progress`` display (name,
bar, count, percent, elapsed, remaining, fields); a closed one leaves its final line above
it, and the display goes when nothing is open. Elsewhere (a log file, a pipe, CI) plain
text without control characters: a line when a task starts, at most one every ``interval``
seconds while it runs, and one when it or a phase ends. ``quiet`` silences everything but
``error``. Every task and phase is timed: ``timings`` (seconds per name, a repeated name
added up) is what the manifest keeps.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from rich import progress as rich_progress
from rich.console import Console
from rich.text import Text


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


class _CountColumn(rich_progress.MofNCompleteColumn):
    """``done/total`` of a counted task; nothing for a phase."""

    def render(self, task: rich_progress.Task) -> Text:
        return super().render(task) if task.fields["counted"] else Text("")


def _columns() -> tuple[rich_progress.ProgressColumn, ...]:
    return (
        rich_progress.TextColumn("{task.description}", markup=False),
        rich_progress.BarColumn(),
        _CountColumn(),
        rich_progress.TaskProgressColumn(),
        rich_progress.TimeElapsedColumn(),
        rich_progress.TimeRemainingColumn(),
        rich_progress.TextColumn("{task.fields[info]}", markup=False),
    )


class Progress:
    """Reporter handed to experiments.

    Args:
        stream: where progress goes (default ``sys.stdout``).
        quiet: print nothing but errors.
        tty: force the live display on/off (default: ``stream.isatty()``).
        interval: seconds between plain progress lines when not on a terminal.
        clock: monotonic time source in seconds (tests inject a fake one).
        err_stream: where ``error`` goes (default ``sys.stderr``; while the live display is
            up, rich shows what goes to ``sys.stderr`` above it).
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
        if tty is None:
            isatty = getattr(stream if stream is not None else sys.stdout, "isatty", None)
            tty = bool(isatty and isatty())
        self.tty = tty
        self.quiet = quiet
        self.interval = interval
        self.clock = clock
        self.err_stream = err_stream
        self.timings: dict[str, float] = {}
        # Text as given: no markup ("[1, 2]"), no highlighting, no wrapping in a log file.
        self.console = Console(
            file=stream,
            force_terminal=tty,
            markup=False,
            emoji=False,
            highlight=False,
            soft_wrap=True,
        )
        self._bars: rich_progress.Progress | None = None  # the live display, while up

    def task(self, name: str, total: int | None = None) -> Task:
        """Start a counted task (use as a context manager, or call ``close``)."""
        return Task(self, name, total)

    def phase(self, name: str) -> Task:
        """A timed phase without a count: ``with progress.phase("figures"): ...``."""
        return Task(self, name, None, counted=False)

    def log(self, message: str) -> None:
        """A plain line (suppressed when quiet)."""
        if not self.quiet:
            self.console.print(message)

    def error(self, message: str) -> None:
        """An error line, always shown (on stderr)."""
        stream = self.err_stream if self.err_stream is not None else sys.stderr
        stream.write(message + "\n")
        stream.flush()

    def _open_bars(self) -> rich_progress.Progress:
        if self._bars is None:
            self._bars = rich_progress.Progress(
                *_columns(),
                console=self.console,
                get_time=self.clock,
                transient=True,  # closed tasks leave their own final line instead
                refresh_per_second=4,
            )
            self._bars.start()
        return self._bars

    def _close_bar(self, task_id: rich_progress.TaskID) -> None:
        bars = self._bars
        if bars is None:
            return
        bars.remove_task(task_id)
        if bars.task_ids:
            bars.refresh()  # the line printed next is drawn above the rows as they are now
        else:
            bars.stop()
            self._bars = None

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
        self._bar: rich_progress.TaskID | None = None
        p = progress
        if p.quiet:
            return
        if p.tty:
            self._bar = p._open_bars().add_task(
                name, total=total if counted else None, counted=counted, info=""
            )
        else:
            what = f" ({total} to do)" if counted and total is not None else ""
            p.console.print(f"{name}: started{what}")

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
        if self._bar is not None and p._bars is not None:
            p._bars.update(self._bar, completed=self.done, info=self._fields_text())
            return
        now = p.clock()
        if now - self._last_print >= p.interval and not self._finished:
            self._last_print = now
            p.console.print(self.line())

    def _fields_text(self) -> str:
        return " ".join(f"{k}={_format_field(v)}" for k, v in self.fields.items())

    def line(self, final: bool = False) -> str:
        """The plain status text: name, counts, percent, rate, ETA, fields."""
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
        if self.fields:
            parts.append(self._fields_text())
        return " ".join(parts)

    def close(self, failed: bool = False) -> None:
        """Finish the task: record its time and print the final line."""
        if self.closed:
            return
        self.closed = True
        p = self.progress
        p._record(self.name, self.elapsed)
        if p.quiet:
            return
        if self._bar is not None:
            p._close_bar(self._bar)
        p.console.print(self.line(final=True) + (" (failed)" if failed else ""))
