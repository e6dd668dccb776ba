"""Simulation: the supervisor (reset, settle, run, stop at a fall), fitness and batched evaluation."""
