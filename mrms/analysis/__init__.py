"""mrms.analysis."""
