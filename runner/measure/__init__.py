"""Measurements on trajectories and results: the network studies' analysis
(``analysis``), gait classes (``gait``) and the Mann-Whitney test (``stats``).
"""
