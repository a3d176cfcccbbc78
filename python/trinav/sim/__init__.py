"""Simulation: the scenario record, the plant, the episode loop (navigator) and its metrics."""
