"""The command line: ``mrms run``, ``plot``, ``replay``, ``sweep``... (``mrms --help``)."""

__all__: list[str] = []
