"""Simulation: the MuJoCo robot backend and its bundled models."""
