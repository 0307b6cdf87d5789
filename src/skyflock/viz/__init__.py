"""Figures of trajectories and metrics (matplotlib, imported on use)."""
