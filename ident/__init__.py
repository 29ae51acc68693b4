"""Identification: excitation trajectories, and base parameters and friction from measured data."""
