"""mrms.trajectories."""
