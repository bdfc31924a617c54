"""mrms.sim."""
