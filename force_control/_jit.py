"""numba's `njit` when numba is installed, else a no-op decorator (same results, slower).

The control kernels are plain scalar Python so that they run either way; numba only makes the
fixed-rate loop fast enough for hour-long jobs at 10 kHz.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:  # pragma: no cover - which branch runs depends on the machine
    from numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False


def njit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile `function` with numba (cached, no Python objects) if numba is available."""
    if HAVE_NUMBA:
        return _njit(cache=True, nogil=True)(function)
    return function
