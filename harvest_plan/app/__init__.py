"""User-facing entry points: the harvest-plan CLI, the simulated demo and the meshcat preview."""
