"""The Progress reporter (``runner.progress``): plain lines in a log, the rich display on a
terminal, quiet, and the timings the manifest keeps."""

from __future__ import annotations

import io
import re

from runner.progress import Progress, format_duration

_CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f]")  # any control character but "\n"
_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_plain_lines_are_periodic_and_carry_no_control_characters():
    clock, out = FakeClock(), io.StringIO()
    p = Progress(stream=out, tty=False, interval=10.0, clock=clock)
    with p.task("search", total=100) as t:
        for _ in range(100):
            clock.t += 0.5
            t.advance(1, best=3.25)
    with p.phase("figures"):
        clock.t += 3
        p.log("tau=[1, 2] [bold]as typed[/bold] " + "x" * 150)  # no markup, no wrapping
    text = out.getvalue()
    lines = text.splitlines()
    assert lines[0] == "search: started (100 to do)"
    assert lines[1] == "search 20/100 20% 2/s ETA 40s best=3.25"
    assert lines[5] == "search 100/100 100% 2/s in 50s best=3.25"  # start, every 10 s, end
    assert lines[6:] == [
        "figures: started",
        "tau=[1, 2] [bold]as typed[/bold] " + "x" * 150,
        "figures done in 3.0s",
    ]
    assert not _CONTROL.search(text)
    assert p.timings == {"search": 50.0, "figures": 3.0}


def test_terminal_shows_the_open_tasks_as_rich_rows():
    clock, out = FakeClock(), io.StringIO()
    p = Progress(stream=out, tty=True, clock=clock)
    t = p.task("eval", total=4)
    clock.t += 1
    t.advance(2, best=1.5)
    p.log("note")
    with p.phase("inner"):  # a second row under the task's
        clock.t += 1
    assert p._bars is not None and len(p._bars.tasks) == 1
    t.advance(2)
    t.close()
    assert p._bars is None  # nothing open: the display is gone
    text = _ANSI.sub("", out.getvalue())
    assert "━" in text and re.search(r"eval +━+.* 2/4 +50% .* best=1\.5", text)
    assert "note\n" in text and "inner done in 1.0s\n" in text
    assert text.endswith("eval 4/4 100% 2/s in 2.0s best=1.5\n")
    assert p.timings == {"inner": 1.0, "eval": 2.0}


def test_quiet_shows_only_errors():
    out, err = io.StringIO(), io.StringIO()
    p = Progress(stream=out, quiet=True, tty=True, err_stream=err)
    with p.phase("figures"):
        p.log("hidden")
        with p.task("count", total=2) as t:
            t.advance(2)
    p.error("shown")
    assert (out.getvalue(), err.getvalue()) == ("", "shown\n")
    assert set(p.timings) == {"figures", "count"} and p._bars is None


def test_format_duration():
    assert [format_duration(s) for s in (0.42, 12.4, 185, 7300)] == [
        "0.4s",
        "12s",
        "3m05s",
        "2h01m",
    ]
