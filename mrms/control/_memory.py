"""Views over adjacent arrays: one flat view of two arrays that follow each other in memory.

The fast loop keeps the follower and leader weights in one state vector, one after
the other; a norm (or a product) over both is then one call on :func:`joined`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["adjacent", "joined"]

FloatArray = NDArray[np.float64]


def adjacent(a: FloatArray, b: FloatArray) -> bool:
    """True when C-contiguous ``b`` starts where C-contiguous ``a`` ends in memory."""
    return (a.flags.c_contiguous and b.flags.c_contiguous
            and a.ctypes.data + a.nbytes == b.ctypes.data)


def joined(a: FloatArray, b: FloatArray) -> FloatArray | None:
    """One flat view over adjacent ``a`` and ``b`` (views of one buffer), else None."""
    if not (adjacent(a, b) and np.shares_memory(a, b) is False and a.base is not None
            and a.base is b.base):
        return None
    return np.lib.stride_tricks.as_strided(a.reshape(-1), shape=(a.size + b.size,),
                                           strides=(a.itemsize,), writeable=True)
