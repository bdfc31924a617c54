"""mrms.plant."""
