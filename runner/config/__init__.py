"""From a TOML file to a validated ``Config``: the generic loader (``loader``), the
schema's tables (``schema``, ``schema_*``), sweeps (``sweep``), profiles, key locations in
TOML source (``toml_locate``) and the cost estimate made before a run starts (``cost``).
"""
