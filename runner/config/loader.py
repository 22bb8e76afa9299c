"""Generic TOML -> frozen dataclass loader (cleanrl/dacite style).

A schema is a tree of frozen dataclasses, one per TOML table. Every field is
declared with ``field(default=..., metadata=meta(doc=..., unit=..., ge=...))``;
the loader walks the dataclasses, converts and checks every value and collects
**all** errors at once, one line each::

    FILE[:LINE]: dotted.key: message

``LINE`` comes from scanning the TOML text (tomllib gives no positions) and is
left out when unknown; for values given by ``--set`` the place is ``--set``.

Supported field types: ``int``, ``float`` (an int is accepted, a bool never),
``bool``, ``str``, ``Literal[...]``, fixed-length tuples (``tuple[float,
float]``), variable-length tuples (``tuple[float, ...]``), nested dataclasses
(tables), tuples of dataclasses (arrays of tables, ``[[a.b]]``) and a scalar or a
table (``float | Dataclass``: a table value takes the dataclass). Cross-field
checks live in a dataclass's ``check(self) -> list[tuple[str, str]]`` returning
(key relative to that table, message) pairs.

Extending: a new section is a new dataclass and one field on the root; a new
field type is one branch in ``_Walker.convert`` (and ``toml_value`` for
``dump_toml``).

Sweeps (``runner.config.sweep``, which documents them): a root dataclass with a
``sweep`` field that ``__init__`` does not take accepts a list where one value is
expected; ``_Walker.convert_sweep`` checks each element, ``_resolve_sweep`` records
``root.sweep`` and checks every point.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import re
import sys
import types
import typing
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, Literal

import tomli_w

from runner.config import sweep as config_sweep
from runner.config.toml_locate import Locator, Source

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["ConfigError", "Locator", "Meta", "Source", "dump_toml", "field_meta", "load", "meta"]


class ConfigError(Exception):
    """Bad configuration input. ``messages`` holds one complete line per error."""

    def __init__(self, messages: Sequence[str]):
        self.messages = list(messages)
        super().__init__("\n".join(self.messages))


@dataclasses.dataclass(frozen=True)
class Meta:
    """What the loader knows about a field besides its type.

    Attributes:
        doc: one-line description (written into dumped configs as a comment).
        unit: unit of the value, "" when dimensionless.
        ge, gt, le, lt: bounds on a number (each element for tuples of numbers).
        choices: valid values of a string; any iterable, evaluated at load time
            (so a registry dict can be passed and its keys are the choices).
        increasing: a tuple of numbers must be strictly increasing (a range).
        no_effect: the settings under which the key does nothing, for the warnings
            (``runner.config.no_effect.NoEffect``; the loader does not read them).
    """

    doc: str
    unit: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: Iterable[str] | Callable[[], Iterable[str]] | None = None
    increasing: bool = False
    no_effect: tuple = ()

    def valid_choices(self) -> tuple[str, ...] | None:
        if self.choices is None:
            return None
        source = self.choices() if callable(self.choices) else self.choices
        return tuple(source)


def meta(
    doc: str,
    *,
    unit: str = "",
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    choices: Iterable[str] | Callable[[], Iterable[str]] | None = None,
    increasing: bool = False,
    no_effect: tuple = (),
) -> dict[str, Meta]:
    """Field metadata for ``dataclasses.field(metadata=meta(...))``."""
    return {"cfg": Meta(doc, unit, ge, gt, le, lt, choices, increasing, tuple(no_effect))}


_NO_META = Meta(doc="")


def field_meta(f: dataclasses.Field) -> Meta:
    """The ``Meta`` of a dataclass field (an empty one if it has none)."""
    return f.metadata.get("cfg", _NO_META)


# ---------------------------------------------------------------------------
# Describing values in messages.


_BARE_KEY_RE = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY_RE.match(key) else toml_value(key)


def toml_value(v: Any) -> str:
    """A value written as TOML on one line (in dumped files and in messages).

    tomli_w writes every scalar (strings escaped as TOML requires, U+007F included;
    inf, nan); arrays and tables stay inline on one line here, because tomli_w puts every
    array item on a line of its own.
    """
    if isinstance(v, (bool, int, float, str)):
        return tomli_w.dumps({"v": v})[len("v = ") : -1]
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        items = (f"{_toml_key(str(k))} = {toml_value(x)}" for k, x in v.items())
        return "{" + ", ".join(items) + "}"
    if dataclasses.is_dataclass(v):
        return toml_value({f.name: getattr(v, f.name) for f in dataclasses.fields(v)})
    return str(v)


def _describe(v: Any) -> str:
    if isinstance(v, bool):
        return f"boolean {toml_value(v)}"
    if isinstance(v, int):
        return f"integer {v}"
    if isinstance(v, float):
        return f"float {toml_value(v)}"
    if isinstance(v, str):
        return f"string {v!r}"
    if isinstance(v, list):
        return f"array {toml_value(v)}"
    if isinstance(v, dict):
        return "table"
    return f"{type(v).__name__} {v}"


_NOUNS = {int: ("an integer", "integers"), float: ("a number", "numbers")}
_NOUNS.update({bool: ("a boolean", "booleans"), str: ("a string", "strings")})


def _union_arms(tp: Any) -> tuple[Any, Any] | None:
    """(scalar type, dataclass) of a ``scalar | Dataclass`` field, else None."""
    if typing.get_origin(tp) not in (typing.Union, types.UnionType):
        return None
    args = typing.get_args(tp)
    tables = [a for a in args if dataclasses.is_dataclass(a)]
    others = [a for a in args if not dataclasses.is_dataclass(a)]
    if len(tables) != 1 or len(others) != 1:
        raise TypeError(f"unsupported config union {tp!r}: one scalar type and one table")
    return others[0], tables[0]


def _nouns(tp: Any) -> tuple[str, str]:
    if typing.get_origin(tp) is Literal:
        return ("a string", "strings")
    if dataclasses.is_dataclass(tp):
        return ("a table", "tables")
    if typing.get_origin(tp) is tuple:
        return ("an array", "arrays")
    return _NOUNS.get(tp, (str(tp), str(tp)))


def _fmt_bound(b: float) -> str:
    return str(int(b)) if isinstance(b, float) and b.is_integer() else str(b)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _last_key(path: str) -> str:
    return re.sub(r"\[\d+\]$", "", path).rsplit(".", 1)[-1]


# ---------------------------------------------------------------------------
# The walker.

_INVALID: Any = object()


class _Walker:
    """Converts a raw TOML dict into dataclasses, collecting (path, message)."""

    def __init__(self, sweeps: bool = False, refusal: str | None = None) -> None:
        self.errors: list[tuple[str, str]] = []
        self.sweeps = sweeps  # a list where one value is expected is a sweep
        self.refusal = refusal  # why this config takes no sweep (an error per list)
        self.sweep: dict[str, tuple] = {}  # dotted key -> values, in walk order

    def error(self, path: str, message: str) -> Any:
        self.errors.append((path, message))
        return _INVALID

    def build(self, cls: type, raw: Any, path: str) -> Any:
        if not isinstance(raw, dict):
            return self.error(path, f"expected a table, got {_describe(raw)}")
        hints = typing.get_type_hints(cls, include_extras=True)
        fields = [f for f in dataclasses.fields(cls) if f.init]
        names = [f.name for f in fields]
        for key, value in raw.items():
            if key not in names:
                self._unknown(_join(path, key), key, names, cls, isinstance(value, dict))
        kwargs: dict[str, Any] = {}
        ok = True
        for f in fields:
            sub, tp = _join(path, f.name), hints[f.name]
            has_default = not (
                f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
            )
            if f.name in raw:
                value = self.convert(raw[f.name], tp, sub, field_meta(f))
            elif has_default:
                continue
            elif dataclasses.is_dataclass(tp):
                value = self.build(tp, {}, sub)  # report its missing keys, not the table
            else:
                value = self.error(sub, "missing required key")
            if value is _INVALID:
                ok = False
            else:
                kwargs[f.name] = value
        if not ok:
            return _INVALID
        obj = cls(**kwargs)
        n_errors = len(self.errors)
        for key, message in getattr(obj, "check", lambda: [])():
            self.error(_join(path, key), message)
        return obj if len(self.errors) == n_errors else _INVALID

    def _unknown(self, path: str, key: str, names: list[str], cls: type, is_table: bool) -> None:
        tables = [n for n, tp in typing.get_type_hints(cls).items() if _is_table(tp)]
        candidates = tables if is_table and tables else names
        what = "unknown table" if is_table and tables else "unknown key"
        close = difflib.get_close_matches(key, candidates, n=1, cutoff=0.6)
        if not close:  # a key one table too high (`seed` for `experiment.seed`)?
            prefix = path[: -len(key)]
            hints = typing.get_type_hints(cls)
            close = [
                f"{prefix}{table}.{key}"
                for table in tables
                if dataclasses.is_dataclass(hints[table])
                and key in (f.name for f in dataclasses.fields(hints[table]))
            ][:1]
        if close:
            self.error(path, f"{what} (did you mean {close[0]!r}?)")
        else:
            self.error(path, f"{what} (valid: {', '.join(candidates)})")

    def convert(self, value: Any, tp: Any, path: str, m: Meta) -> Any:
        arms = _union_arms(tp)
        if arms:  # a number or a table (``ctrnn.coef``): the value's own form decides
            tp = arms[1] if isinstance(value, dict) else arms[0]
        if dataclasses.is_dataclass(tp):
            return self.build(tp, value, path)
        if self.sweeps and config_sweep.is_sweep(value, tp):
            return self.convert_sweep(value, tp, path, m)
        if typing.get_origin(tp) is tuple:
            return self.convert_tuple(value, tp, path, m)
        return self.convert_scalar(value, tp, path, m)

    def convert_sweep(self, value: list, tp: Any, path: str, m: Meta) -> Any:
        """A sweep: every element converted as one value of the field (``path[i]``)."""
        if not value or self.refusal:
            args = typing.get_args(tp)
            n = "" if len(args) == 2 and args[1] is Ellipsis else f"{len(args)} "
            one = f"an array of {n}{_nouns(args[0])[1]}" if args else _nouns(tp)[0]
            why = f" (a list of values is a sweep: {self.refusal})" if value else ""
            return self.error(path, f"expected {one}, got {_describe(value)}{why}")
        one = self.convert_tuple if typing.get_origin(tp) is tuple else self.convert_scalar
        items = [one(v, tp, f"{path}[{i}]", m) for i, v in enumerate(value)]
        if any(v is _INVALID for v in items):
            return _INVALID
        self.sweep[path] = tuple(items)
        return items[0]

    def convert_tuple(self, value: Any, tp: Any, path: str, m: Meta) -> Any:
        args = typing.get_args(tp)
        variable = len(args) == 2 and args[1] is Ellipsis
        elem = args[0]
        if not variable and any(a != elem for a in args):
            raise TypeError(f"{path}: mixed tuple element types are not supported: {tp}")
        one, many = _nouns(elem)
        expected = f"an array of {many}" if variable else f"an array of {len(args)} {many}"
        if not isinstance(value, list) or (not variable and len(value) != len(args)):
            return self.error(path, f"expected {expected}, got {_describe(value)}")
        items = [self.convert(v, elem, f"{path}[{i}]", m) for i, v in enumerate(value)]
        if any(v is _INVALID for v in items):
            return _INVALID
        if m.increasing and any(b <= a for a, b in zip(items, items[1:], strict=False)):
            return self.error(path, f"must be increasing, got {toml_value(items)}")
        return tuple(items)

    def convert_scalar(self, value: Any, tp: Any, path: str, m: Meta) -> Any:
        if typing.get_origin(tp) is Literal:
            return self.check_choice(value, tuple(typing.get_args(tp)), path)
        if tp is bool:
            ok = isinstance(value, bool)
        elif tp is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif tp is float:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        elif tp is str:
            ok = isinstance(value, str)
        else:
            raise TypeError(f"{path}: unsupported config field type {tp!r}")
        if not ok:
            return self.error(path, f"expected {_nouns(tp)[0]}, got {_describe(value)}")
        choices = m.valid_choices()
        if choices is not None:
            return self.check_choice(value, choices, path)
        # Bounds first, so the message shows the value as written.
        if self.check_bounds(value, path, m) is _INVALID:
            return _INVALID
        return float(value) if tp is float else value

    def check_choice(self, value: Any, choices: tuple, path: str) -> Any:
        if not isinstance(value, str):
            return self.error(path, f"expected a string, got {_describe(value)}")
        if value not in choices:
            valid = ", ".join(str(c) for c in choices)
            return self.error(path, f"unknown {_last_key(path)} {value!r} (valid: {valid})")
        return value

    def check_bounds(self, value: Any, path: str, m: Meta) -> Any:
        if isinstance(value, (str, bool)):
            return value
        for bound, op, fails in (
            (m.gt, ">", lambda v, b: not v > b),
            (m.ge, ">=", lambda v, b: not v >= b),
            (m.lt, "<", lambda v, b: not v < b),
            (m.le, "<=", lambda v, b: not v <= b),
        ):
            if bound is not None and fails(value, bound):
                got = toml_value(value)
                return self.error(path, f"must be {op} {_fmt_bound(bound)}, got {got}")
        return value


def _is_table(tp: Any) -> bool:
    if dataclasses.is_dataclass(tp):
        return True
    args = typing.get_args(tp)
    return typing.get_origin(tp) is tuple and bool(args) and dataclasses.is_dataclass(args[0])


# ---------------------------------------------------------------------------
# Overrides (--set key.path=value).


def parse_override(text: str) -> tuple[list[str | int], str, Any]:
    """Parse ``key.path=value`` into (path parts, dotted path, value).

    The value is read as a TOML value; a bare word that is not valid TOML
    (``foo``, ``run-1``) is taken as a string. Raises ValueError with a message.
    """
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"--set: {text!r}: expected key.path=value")
    try:
        parts = config_sweep.path_parts(key)
    except ValueError as e:
        raise ValueError(f"--set: {key}: {e}") from None
    raw = raw.strip()
    try:
        parsed = tomllib.loads("v = " + raw)
        if list(parsed) != ["v"]:
            raise tomllib.TOMLDecodeError("more than one value")
        value = parsed["v"]
    except tomllib.TOMLDecodeError as e:
        if not raw or raw[0] in "[{\"'" or any(c in raw for c in "\n#="):
            reason = str(e).replace(" (at end of document)", "")
            raise ValueError(f"--set: {key}: invalid TOML value {raw!r} ({reason})") from None
        value = raw
    return parts, _dotted(parts), value


def _dotted(parts: Sequence[str | int]) -> str:
    out = ""
    for p in parts:
        out = f"{out}[{p}]" if isinstance(p, int) else _join(out, p)
    return out


def apply_overrides(raw: dict, overrides: Sequence[str]) -> tuple[dict, list[str], list[str]]:
    """Apply ``--set`` overrides to a copy of ``raw``.

    Returns (new raw dict, dotted paths overridden, error lines).
    """
    raw = copy.deepcopy(raw)
    paths: list[str] = []
    errors: list[str] = []
    for text in overrides:
        try:
            parts, dotted, value = parse_override(text)
        except ValueError as e:
            errors.append(str(e))
            continue
        trial = copy.deepcopy(raw)  # a failed override leaves no half-made tables behind
        error = _set_path(trial, parts, dotted, value)
        if error:
            errors.append(error)
        else:
            raw = trial
            paths.append(dotted)
    return raw, paths, errors


def _set_path(raw: dict, parts: list[str | int], dotted: str, value: Any) -> str | None:
    """Set ``raw[parts...] = value`` in place; returns an error line or None."""
    node: Any = raw
    for i, part in enumerate(parts[:-1]):
        here = _dotted(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return f"--set: {here}: no such element in the file"
            node = node[part]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            return f"--set: {_dotted(parts[:i])}: cannot set a key inside {_describe(node)}"
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            return f"--set: {dotted}: no such element in the file"
    elif not isinstance(node, dict):
        return f"--set: {_dotted(parts[:-1])}: cannot set a key inside {_describe(node)}"
    node[last] = value
    return None


# ---------------------------------------------------------------------------
# Loading.

_POS_RE = re.compile(r"^(.*) \(at line (\d+), column (\d+)\)$")


def read_toml(path: str | Path) -> tuple[dict, str]:
    """Read and parse a TOML file; raises ConfigError with one line on failure."""
    name = str(path)
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError([f"{name}: no such file"]) from None
    except IsADirectoryError:
        raise ConfigError([f"{name}: is a directory, not a TOML file"]) from None
    except UnicodeDecodeError as e:
        raise ConfigError([f"{name}: not UTF-8 text ({e.reason} at byte {e.start})"]) from None
    except OSError as e:
        raise ConfigError([f"{name}: cannot read ({e.strerror})"]) from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = _POS_RE.match(msg)
        if m:
            raise ConfigError([f"{name}:{m.group(2)}:{m.group(3)}: {m.group(1)}"]) from None
        raise ConfigError([f"{name}: {msg}"]) from None


def build(cls: type, raw: dict, source: Source) -> Any:
    """Convert ``raw`` into ``cls``; raises ConfigError with every error line."""
    refuse = getattr(cls, "sweep_refusal", None)
    walker = _Walker(config_sweep.takes_sweeps(cls), refuse(raw) if callable(refuse) else None)
    obj = walker.build(cls, raw, "")
    if not walker.errors and walker.sweeps:
        obj = _resolve_sweep(cls, obj, raw, walker)
    if walker.errors:
        ordered = sorted(walker.errors, key=lambda e: source.order(e[0]))  # stable
        raise ConfigError([source.format(path, msg) for path, msg in ordered])
    return obj


def _resolve_sweep(cls: type, obj: Any, raw: dict, walker: _Walker) -> Any:
    """Record the sweep on ``obj`` and check it and each of its points."""

    def point_errors(point_raw: dict) -> list[tuple[str, str]]:
        point = _Walker()
        point.build(cls, point_raw, "")
        return point.errors

    object.__setattr__(obj, "sweep", tuple(walker.sweep.items()))
    for key, message in config_sweep.check(obj, copy.deepcopy(raw), point_errors):
        walker.error(key, message)
    return obj


def load(
    path: str | Path,
    cls: type,
    overrides: Sequence[str] = (),
    prepare: Callable[[dict, Path], None] | None = None,
    layer: Callable[[dict, Path, Sequence[str]], dict] | None = None,
) -> Any:
    """Load a TOML file into the dataclass ``cls``, with ``--set`` overrides.

    ``layer(raw, path, overrides)`` may lay other values over the file's (a profile;
    it runs before the overrides, so ``--set`` wins) and raises ConfigError for its own
    errors. ``prepare(raw, path)`` may fill in file-dependent defaults (it runs after
    the overrides, before validation). Raises ConfigError listing every error.
    """
    raw, text = read_toml(path)
    if layer is not None:
        raw = layer(raw, Path(path), overrides)
    raw, overridden, errors = apply_overrides(raw, overrides)
    if prepare is not None:
        prepare(raw, Path(path))
    source = Source(str(path), text, overridden)
    try:
        obj = build(cls, raw, source)
    except ConfigError as e:
        errors = e.messages + errors  # malformed --set arguments last
    if errors:
        raise ConfigError(errors)
    return obj


# ---------------------------------------------------------------------------
# Dumping.


def dump_toml(obj: Any, header: str = "") -> str:
    """The resolved config as TOML: every field, defaults included, with docs.

    ``load`` of the result gives back an equal object.
    """
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    sweep = dict(getattr(obj, "sweep", ()) or ()) if config_sweep.takes_sweeps(type(obj)) else {}
    _dump_table(obj, "", lines, array=False, sweep=sweep)
    return "\n".join(lines).strip("\n") + "\n"


def _comment(f: dataclasses.Field) -> str:
    m = field_meta(f)
    if not m.doc:
        return ""
    return f"# {m.doc}" + (f" [{m.unit}]" if m.unit else "")


def _dump_table(
    obj: Any,
    path: str,
    lines: list[str],
    array: bool,
    doc: str = "",
    sweep: dict | None = None,
    at: str = "",
) -> None:
    """``path``: the table's header path; ``at``: its indexed path (``a.b[1]``), the
    key of swept values (written back as their list)."""
    sweep = sweep or {}
    fields = [f for f in dataclasses.fields(obj) if f.init]
    if path:
        lines.append("")
        doc = doc if array else _comment_for_table(obj)
        if doc:
            lines.append(doc)
        lines.append(f"[[{path}]]" if array else f"[{path}]")
    tables = []
    for f in fields:
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) or (
            isinstance(value, tuple) and value and all(dataclasses.is_dataclass(v) for v in value)
        ):
            tables.append((f, value))
            continue
        comment = _comment(f)
        if comment:
            lines.append(comment)
        if _join(at, f.name) in sweep:
            value = list(sweep[_join(at, f.name)])
        lines.append(f"{f.name} = {toml_value(value)}")
    for f, value in tables:
        sub = _join(path, f.name)
        if isinstance(value, tuple):
            for i, item in enumerate(value):
                doc_i = "" if i else _comment(f)
                _dump_table(item, sub, lines, True, doc_i, sweep, f"{_join(at, f.name)}[{i}]")
        else:
            _dump_table(value, sub, lines, False, sweep=sweep, at=_join(at, f.name))


def _comment_for_table(obj: Any) -> str:
    doc = (type(obj).__doc__ or "").strip().splitlines()
    return f"# {doc[0]}" if doc else ""
