"""mrms.results."""
