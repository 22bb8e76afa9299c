"""Seeing a run from its saved data: replays (``replay``, ``trajectory``), rerun
recordings (``recording``, ``recorders``), figures (``figures``, ``figures_evolution``,
``plotting``), viewer screenshots (``screenshot``) and ``cpg figures|view|replay``
(``commands``).
"""
