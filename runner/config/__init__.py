"""From a TOML file to a validated ``Config``: the generic loader (``loader``), the
schema's tables (``schema``, ``schema_*``), the experiment kinds (``kinds``) and genome
strategies (``strategies``) the schema checks names against, sweeps (``sweep``), profiles
and key locations in TOML source (``toml_locate``).

The bottom layer of ``runner``: nothing here imports ``runner.evolution``,
``runner.experiments``, ``runner.see``, ``runner.measure`` or ``runner.cluster``.
"""
