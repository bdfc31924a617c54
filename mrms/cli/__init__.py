"""mrms.cli."""
