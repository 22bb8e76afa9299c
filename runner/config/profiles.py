"""Profiles: named readings of the paper laid over an experiment file (issue: walkers).

A profile is a TOML fragment, ``experiments/profiles/<name>.toml``, that sets keys of any
table but ``[experiment]`` (e.g. the walkable profile: the body, actuator and rhythm
readings under which walkers evolve). An experiment selects it with
``experiment.profile = "<name>"`` or ``--set experiment.profile=<name>`` (``cpg run
--profile <name>``). Layers, lowest first: the schema's defaults, the file, the profile,
``--set``. One exception keeps an experiment's subject: a key the file sweeps (gives a
list where one value is expected) keeps the file's list, so Fig. 10 under a profile that
sets ``ctrnn.coef`` still sweeps coef; likewise a key the file gives as a table where the
profile gives a number (a ``ctrnn.coef`` schedule) keeps the file's table.

Where ``<name>`` is looked up: a path (it contains ``/`` or ends in ``.toml``) as given;
else ``profiles/<name>.toml`` beside the experiment file, then this project's
``experiments/profiles/<name>.toml``.

A resolved config (a run's ``config.toml``, a champion file: ``experiment.resolved =
true``, written by ``runner.config.schema.dump_config``) keeps ``experiment.profile`` as a record
only: its values are final (a ``--set`` or a sweep point may have changed a key the
profile sets), so the profile is not laid over them again.
"""

from __future__ import annotations

from pathlib import Path

from runner.config.loader import ConfigError, parse_override, read_toml

PROJECT_PROFILES = Path(__file__).resolve().parents[2] / "experiments" / "profiles"


def _name(raw: dict, overrides) -> str:
    name = ""
    experiment = raw.get("experiment")
    if isinstance(experiment, dict) and isinstance(experiment.get("profile"), str):
        name = experiment["profile"]
    for text in overrides:
        try:
            parts, _, value = parse_override(text)
        except Exception:  # malformed --set: the loader reports it
            continue
        if parts == ["experiment", "profile"] and isinstance(value, str):
            name = value
    return name


def locate(name: str, file: Path) -> Path:
    """The profile file of ``name`` for an experiment file (ConfigError if none)."""
    if "/" in name or name.endswith(".toml"):
        candidates = [Path(name)]
    else:
        candidates = [file.parent / "profiles" / f"{name}.toml", PROJECT_PROFILES / f"{name}.toml"]
    for c in candidates:
        if c.is_file():
            return c
    known = sorted(p.stem for p in PROJECT_PROFILES.glob("*.toml"))
    raise ConfigError(
        [
            f"{file}: experiment.profile: no profile {name!r} (looked for "
            f"{', '.join(str(c) for c in candidates)}; known: {', '.join(known) or 'none'})"
        ]
    )


def apply(raw: dict, file: Path, overrides=()) -> dict:
    """``raw`` with its profile's values laid over it (see the module docstring)."""
    name = _name(raw, overrides)
    experiment = raw.get("experiment")
    if not name or (isinstance(experiment, dict) and experiment.get("resolved") is True):
        return raw  # no profile, or a resolved config whose values are final
    path = locate(name, file)
    profile, _ = read_toml(path)
    errors = []
    for table, values in profile.items():
        if table == "experiment":
            errors.append(f"{path}: experiment: a profile cannot set [experiment]")
        elif not isinstance(values, dict):
            errors.append(f"{path}: {table}: a profile holds tables of keys, got a value")
    if errors:
        raise ConfigError(errors)
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    for table, values in profile.items():
        target = out.setdefault(table, {})
        if not isinstance(target, dict):
            continue  # the loader reports the file's malformed table
        for key, value in values.items():
            mine = target.get(key)
            if isinstance(mine, list) and not isinstance(value, list):
                continue  # the file sweeps this key: its subject stays
            if isinstance(mine, dict) and not isinstance(value, dict):
                continue  # the file gives this key as a table (a coef schedule): it stays
            target[key] = value
    return out
