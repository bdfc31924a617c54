"""mrms.robots."""
