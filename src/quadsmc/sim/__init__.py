"""Simulation: RK4, the batched kernel, the runner and typed results."""
