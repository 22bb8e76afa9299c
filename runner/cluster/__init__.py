"""Dask scale-out: the client (``client``), ``--scheduler`` (``cli``), what runs in a
worker (``worker``), the probe sent to every worker (``probe``) and SLURM workers
(``slurm``); docs/cluster.md.
"""
