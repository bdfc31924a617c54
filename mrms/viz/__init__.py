"""mrms.viz."""
