"""mrms: synchronized control of multiple robotic manipulators."""
from mrms.errors import MrmsError

__version__ = "0.1.0"
__all__ = ["MrmsError", "__version__"]
