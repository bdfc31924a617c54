"""mrms.scenarios."""
