"""Plots, animations and 3D scenes (matplotlib with the Agg backend)."""
