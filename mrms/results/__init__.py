"""Results of runs: arrays, metrics and atomic ``.npz`` files."""

from mrms.results.result import ARRAY_KEYS, Result

__all__ = ["ARRAY_KEYS", "Result"]
