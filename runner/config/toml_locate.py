"""Locating keys in TOML source text, for error lines ``FILE:LINE: key: ...``.

tomllib gives no positions, so ``Locator`` scans the text line by line,
following ``[table]`` / ``[[array]]`` headers and ``key = value`` lines.
``Source`` names where a value came from: ``FILE:LINE``, ``FILE`` or ``--set``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable

_KEY_PART = r"""(?:[A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*"|'[^']*')"""
_DOTTED = rf"{_KEY_PART}(?:\s*\.\s*{_KEY_PART})*"
_HEADER_RE = re.compile(rf"^\s*(\[\[?)\s*({_DOTTED})\s*\]\]?\s*(?:#.*)?$")
_KEY_RE = re.compile(rf"^\s*({_DOTTED})\s*=(.*)$")
_PART_RE = re.compile(_KEY_PART)


def _split_key(dotted: str) -> list[str]:
    parts = []
    for p in _PART_RE.findall(dotted):
        if p[0] == '"':
            p = json.loads(p)
        elif p[0] == "'":
            p = p[1:-1]
        parts.append(p)
    return parts


class Locator:
    """Maps dotted key paths (``a.b[0].c``) to the line where they appear.

    A line scanner, not a parser: it follows ``[table]`` and ``[[array]]``
    headers and ``key = value`` lines, skipping multi-line strings. Paths it
    cannot see (inside inline tables, multi-line arrays, keys not in the file)
    fall back to the nearest enclosing path it has seen.
    """

    def __init__(self, text: str = ""):
        self.lines: dict[str, int] = {}
        self._scan(text)

    def _scan(self, text: str) -> None:
        table: list[str] = []
        counts: dict[str, int] = {}  # plain dotted path of an array of tables -> last index
        in_string: str | None = None
        for lineno, line in enumerate(text.splitlines(), 1):
            if in_string:
                if line.count(in_string) % 2 == 1:
                    in_string = None
                continue
            header = _HEADER_RE.match(line)
            if header:
                parts = _split_key(header.group(2))
                if header.group(1) == "[[":
                    plain = ".".join(parts)
                    counts[plain] = counts.get(plain, -1) + 1
                table = self._indexed(parts, counts)
                self.lines.setdefault(self._join(table), lineno)
                self.lines.setdefault(self._join(table).rsplit("[", 1)[0], lineno)
                continue
            kv = _KEY_RE.match(line)
            if kv:
                parts = table + _split_key(kv.group(1))
                for i in range(len(table) + 1, len(parts) + 1):
                    self.lines.setdefault(self._join(parts[:i]), lineno)
                rest = kv.group(2)
                for quote in ('"""', "'''"):
                    if rest.count(quote) % 2 == 1:
                        in_string = quote

    @staticmethod
    def _indexed(parts: list[str], counts: dict[str, int]) -> list[str]:
        out = []
        for i, p in enumerate(parts):
            plain = ".".join(parts[: i + 1])
            out.append(f"{p}[{counts[plain]}]" if plain in counts else p)
        return out

    @staticmethod
    def _join(parts: list[str]) -> str:
        return ".".join(parts)

    def line(self, path: str) -> int | None:
        # Walk up: an array element or a key of an inline table is on the line
        # of the assignment containing it; a key missing from a table is
        # reported at the table's header.
        p: str | None = path
        while p is not None:
            if p in self.lines:
                return self.lines[p]
            p = parent_path(p)
        return None


def parent_path(path: str) -> str | None:
    if path.endswith("]"):
        return path[: path.rindex("[")]
    if "." in path:
        return path.rsplit(".", 1)[0]
    return None


class Source:
    """Where the raw values came from: a file and ``--set`` overrides."""

    def __init__(self, name: str, text: str = "", overridden: Iterable[str] = ()):
        self.name = name
        self.locator = Locator(text)
        self.overridden = set(overridden)

    def where(self, path: str) -> str:
        p: str | None = path
        while p is not None:
            if p in self.overridden:
                return "--set"
            p = parent_path(p)
        line = self.locator.line(path)
        return f"{self.name}:{line}" if line else self.name

    def order(self, path: str) -> tuple[int, int]:
        """Sort key: file errors by line, then those without a line, then --set."""
        where = self.where(path)
        if where == "--set":
            return (2, 0)
        line = self.locator.line(path)
        return (0, line) if line else (1, 0)

    def format(self, path: str, message: str) -> str:
        return f"{self.where(path)}: {path}: {message}" if path else f"{self.name}: {message}"
