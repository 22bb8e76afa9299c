"""Parameter sweeps in a config: a TOML list where a single value is expected.

``ctrnn.coef = [0.005, 0.01, 0.1]`` (or ``--set ctrnn.coef=[0.005,0.01]``) makes the
experiment a sweep over that key. The loader (``runner.config.loader``) validates every
element like the single value it stands for (errors name the element,
``FILE:LINE: ctrnn.coef[1]: must be >= 0, got -1``), keeps the first value in the
field and records every swept key with its values, in the order the schema declares
them, in the root's ``sweep`` field (``Config.sweep``: ``((dotted key, values), ...)``).

- A scalar field (int, float, bool, str, a choice) swept: a list of such values.
- A tuple field (``tau_range``, ``variances``) swept: a list of lists, each one value
  of the field (``tau_range = [[0.5, 5], [0.5, 10]]``); a plain list keeps its
  ordinary meaning.
- Several swept keys expand into the cross product of their values, the last key
  varying fastest, unless a group of them is zipped (the root's ``sweep_groups()``,
  ``experiment.sweep_zip`` in the schema): the keys of a group have lists of one
  length and take their i-th values together, as one axis.
- A point's label names its values: ``coef=0.01,mass_scale=2`` (a key by its last
  name, or its dotted path where two swept keys share a last name).

``points(config)`` gives the concrete configs, each without a sweep; a config that
sweeps nothing is one point with the label ``""``.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
import typing
from collections.abc import Callable, Sequence
from typing import Any, Literal

_PIECE_RE = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
_UNSAFE_RE = re.compile(r"[^A-Za-z0-9._=,+\[\]-]")


def _is_scalar_type(tp: Any) -> bool:
    return tp in (int, float, bool, str) or typing.get_origin(tp) is Literal


def is_sweep(value: Any, tp: Any) -> bool:
    """A list where one scalar is expected, or a list holding lists where one tuple of
    scalars is expected (a plain list is the tuple's own value)."""
    if not isinstance(value, list):
        return False
    if _is_scalar_type(tp):
        return True
    args = typing.get_args(tp)
    return (
        typing.get_origin(tp) is tuple
        and bool(args)
        and _is_scalar_type(args[0])
        and any(isinstance(v, list) for v in value)
    )


def takes_sweeps(cls: type) -> bool:
    return any(f.name == "sweep" and not f.init for f in dataclasses.fields(cls))


def path_parts(dotted: str) -> list[str | int]:
    """``a.b[0].c`` -> ``["a", "b", 0, "c"]``: the key paths of sweeps and of ``--set``
    (``runner.config.loader.parse_override``). Spaces around a piece are ignored; raises
    ValueError for anything else."""
    parts: list[str | int] = []
    for piece in dotted.split("."):
        m = _PIECE_RE.match(piece.strip())
        if not m:
            raise ValueError("not a dotted key path (a.b.c or a.b[0].c)")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\d+", m.group(2)))
    return parts


def _last_name(dotted: str) -> str:
    return re.sub(r"\[\d+\]", "", dotted).rsplit(".", 1)[-1]


def label_value(v: Any) -> str:
    """A value as it appears in a point's label: ``0.01``, ``2`` (not 2.0), ``[0.5,5]``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(v, (tuple, list)):
        return "[" + ",".join(label_value(x) for x in v) + "]"
    return str(v)


def label_names(keys: Sequence[str]) -> dict[str, str]:
    """Each swept key's name in labels: its last name, or the dotted path when shared."""
    last = [_last_name(k) for k in keys]
    return {k: (n if last.count(n) == 1 else k) for k, n in zip(keys, last, strict=True)}


def label(point: dict[str, Any], names: dict[str, str]) -> str:
    return ",".join(f"{names[k]}={label_value(v)}" for k, v in point.items())


def dirname(text: str) -> str:
    """A label made safe as a file or directory name (characters outside
    ``A-Za-z0-9._=,+-[]`` become ``_``)."""
    return _UNSAFE_RE.sub("_", text) or "point"


def axes(sweep: dict[str, tuple], groups: Sequence[Sequence[str]] = ()) -> list[list[str]]:
    """The sweep's axes: lists of keys taking their values together, in the order of
    each axis's first key in ``sweep``. Keys of ``groups`` missing from ``sweep`` are
    ignored (the schema's check reports them)."""
    group_of = {}
    for g in groups:
        members = [k for k in sweep if k in g]
        for k in members:
            group_of.setdefault(k, members)
    out: list[list[str]] = []
    for key in sweep:
        axis = group_of.get(key, [key])
        if axis not in out:
            out.append(axis)
    return out


def point_values(
    sweep: dict[str, tuple], groups: Sequence[Sequence[str]] = ()
) -> list[dict[str, Any]]:
    """Every point as {dotted key: value}, keys in ``sweep``'s order; the cross product
    over the axes, the last axis varying fastest. Zipped lists must be of equal length
    (the schema checks it; here the shortest wins)."""
    if not sweep:
        return [{}]
    per_axis = []
    for axis in axes(sweep, groups):
        n = min(len(sweep[k]) for k in axis)
        per_axis.append([{k: sweep[k][i] for k in axis} for i in range(n)])
    out = []
    for combo in itertools.product(*per_axis):
        merged = {k: v for part in combo for k, v in part.items()}
        out.append({k: merged[k] for k in sweep})
    return out


def replace_at(obj: Any, parts: Sequence[str | int], value: Any) -> Any:
    """``obj`` (frozen dataclasses) with the value at ``parts`` replaced. Fields the
    dataclass does not take in ``__init__`` (the root's ``sweep``) get their defaults."""
    head, rest = parts[0], parts[1:]
    if not rest:
        return dataclasses.replace(obj, **{head: value})
    child = getattr(obj, head)
    if isinstance(rest[0], int):
        items = list(child)
        items[rest[0]] = replace_at(items[rest[0]], rest[1:], value) if rest[1:] else value
        return dataclasses.replace(obj, **{head: tuple(items)})
    return dataclasses.replace(obj, **{head: replace_at(child, rest, value)})


def set_raw(raw: dict, parts: Sequence[str | int], value: Any) -> None:
    """Set a value in a raw TOML dict in place (tuples written as lists)."""
    node: Any = raw
    for p in parts[:-1]:
        node = node[p]
    node[parts[-1]] = list(value) if isinstance(value, tuple) else value


def check(
    obj: Any, raw: dict, point_errors: Callable[[dict], list[tuple[str, str]]]
) -> list[tuple[str, str]]:
    """(key, message) errors of ``obj``'s sweep: the root's ``check_sweep()``, then
    every point's, found by building ``raw`` with the point's values again
    (``point_errors(raw)``) and marked ``(sweep point LABEL)``; an error repeated at
    several points is given once, for the first."""
    errors = list(getattr(obj, "check_sweep", lambda: [])())
    sweep = dict(getattr(obj, "sweep", ()) or ())
    if errors or not sweep:
        return errors
    names = label_names(list(sweep))
    seen = set()
    for values in point_values(sweep, groups_of(obj)):
        for key, value in values.items():
            set_raw(raw, path_parts(key), value)
        for key, message in point_errors(raw):
            if (key, message) not in seen:
                seen.add((key, message))
                errors.append((key, f"{message} (sweep point {label(values, names)})"))
    return errors


def groups_of(obj: Any) -> tuple[tuple[str, ...], ...]:
    fn = getattr(obj, "sweep_groups", None)
    return tuple(fn()) if callable(fn) else ()


def points(obj: Any) -> list[tuple[str, Any]]:
    """(label, concrete config) for every point of ``obj``'s sweep, in sweep order.

    A config that sweeps nothing gives ``[("", obj)]``. The concrete configs carry
    no sweep (``obj.sweep == ()``) and were validated by the loader.
    """
    sweep = dict(getattr(obj, "sweep", ()) or ())
    if not sweep:
        return [("", obj)]
    names = label_names(list(sweep))
    out = []
    for values in point_values(sweep, groups_of(obj)):
        concrete = obj
        for key, value in values.items():
            concrete = replace_at(concrete, path_parts(key), value)
        if getattr(concrete, "sweep", ()):  # a root whose sweep survived replace
            object.__setattr__(concrete, "sweep", ())
        if getattr(getattr(concrete, "experiment", None), "sweep_zip", ()):
            # A point sweeps nothing: its zip groups would name keys that are not swept,
            # and its dumped config.toml must load back (cpg replay reads it).
            concrete = replace_at(concrete, ("experiment", "sweep_zip"), ())
        out.append((label(values, names), concrete))
    return out
