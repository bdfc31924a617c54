"""mrms.team."""
