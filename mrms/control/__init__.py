"""mrms.control."""
