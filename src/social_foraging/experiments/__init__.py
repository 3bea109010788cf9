"""Experiments above the core: the paper's Monte Carlo study, its figures and report."""
