"""Evolving controllers: genomes (``genome``), the GA (``ga``), the fused episode kernel
(``episode``), evolutions with checkpoints (``evolve``), one GA run as a unit of work
(``runs``), a sweep's points (``sweep``) and an evolution's cost, estimated before it
starts (``cost``).
"""
