"""When a config key has no effect: the declarations beside the fields, and their warnings.

A field of a config table declares, in its metadata (``meta(..., no_effect=(...))``), the
settings under which it does nothing: on some experiment kinds, while other keys hold some
values, or both (``NoEffect``). ``cpg validate`` and ``cpg run`` warn, with the file and
the key, when a file or a ``--set`` gives such a key under such settings
(``runner.config.schema.table_warnings``)::

    walk.toml: warning: coupling.stiffness has no effect with coupling.mapping = 'servo' (...)
    walk.toml: warning: ctrnn.net_steps has no effect on experiment.kind 'fig2_noise' (...)

The declaration is the only list: the warnings are read from it, and
tests/runner/test_keys_act.py checks it against the code both ways (a key that warns
leaves a run's results as they were; every other key changes them or is refused).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from runner.config.loader import field_meta

Test = Callable[[Any], bool]


@dataclass(frozen=True)
class NoEffect:
    """The key does nothing on the experiment kinds ``kinds`` (empty: on every kind that
    reads its table, ``runner.config.kinds.TABLES``) while each ``(dotted key, test)`` of
    ``when`` holds of that key's value; ``why`` says why, for the warning."""

    why: str
    kinds: tuple[str, ...] = ()
    when: tuple[tuple[str, Test], ...] = ()

    def applies(self, cfg) -> bool:
        """Whether the key does nothing under the config ``cfg``."""
        if self.kinds and cfg.experiment.kind not in self.kinds:
            return False
        return all(test(value_of(cfg, key)) for key, test in self.when)

    def reason(self, cfgs: Sequence) -> str:
        """What follows ``<key> has no effect`` in the warning, for the configs ``cfgs``
        (a sweep's points, every one of which it applies to): the kind, the values of the
        keys of ``when`` (each value the points have), and why."""
        out = f" on experiment.kind {cfgs[0].experiment.kind!r}" if self.kinds else ""
        values = []
        for key, _ in self.when:
            seen: list[str] = []
            for cfg in cfgs:
                shown = show(value_of(cfg, key))
                if shown not in seen:
                    seen.append(shown)
            values.append(f"{key} = {' or '.join(seen)}")
        if values:
            out += " with " + " and ".join(values)
        return f"{out} ({self.why})"


def acts_only_with(key: str, *values: Any, why: str, kinds: tuple[str, ...] = ()) -> NoEffect:
    """No effect while ``key`` holds none of ``values`` (it acts with those only)."""
    return NoEffect(why, kinds, ((key, lambda v: v not in values),))


def inert_with(key: str, *values: Any, why: str, kinds: tuple[str, ...] = ()) -> NoEffect:
    """No effect while ``key`` holds one of ``values``."""
    return NoEffect(why, kinds, ((key, lambda v: v in values),))


def inert_on(*kinds: str, why: str) -> NoEffect:
    """No effect on the experiment kinds ``kinds``, whatever the other keys."""
    return NoEffect(why, tuple(kinds))


def value_of(cfg, key: str) -> Any:
    """The value of the dotted ``table.key`` in the config ``cfg``."""
    table, _, name = key.partition(".")
    return getattr(getattr(cfg, table), name)


def show(value: Any) -> str:
    """A value as the warnings write it: strings quoted, TOML's booleans, lists."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple | list):
        return "[" + ", ".join(show(v) for v in value) + "]"
    return repr(value)


def declarations(cfg_class, tables: Sequence[str]) -> dict[str, tuple[NoEffect, ...]]:
    """Dotted key -> its ``NoEffect`` declarations, for the keys of ``tables`` (fields of
    the root config dataclass ``cfg_class``) that declare any."""
    hints = typing.get_type_hints(cfg_class)
    return {
        f"{table}.{f.name}": field_meta(f).no_effect
        for table in tables
        for f in dataclasses.fields(hints[table])
        if f.init and field_meta(f).no_effect
    }


def unused(cfgs: Sequence, decl: dict[str, tuple[NoEffect, ...]]) -> dict[str, str]:
    """Dotted key -> the rest of its warning (``NoEffect.reason``), for each key of
    ``decl`` that has no effect under every config of ``cfgs`` (a sweep's points: a key
    one point uses is used). The first declaration that applies to every point gives the
    reason; else the first point's."""
    out = {}
    for key, entries in decl.items():
        per_point = [next((e for e in entries if e.applies(c)), None) for c in cfgs]
        if any(e is None for e in per_point):
            continue
        common = next((e for e in entries if all(e.applies(c) for c in cfgs)), None)
        out[key] = common.reason(cfgs) if common else per_point[0].reason(cfgs[:1])
    return out
