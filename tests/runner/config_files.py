"""Helper shared by the config tests: the loader's error lines for a file."""

from __future__ import annotations

import pytest

from runner.config.loader import ConfigError
from runner.config.schema import load_config


def errors(path: str, overrides=()) -> list[str]:
    """The loader's error lines for ``path`` (it must fail)."""
    with pytest.raises(ConfigError) as e:
        load_config(path, list(overrides))
    return e.value.messages
