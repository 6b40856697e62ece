"""numba's `njit` when numba is installed, else a no-op decorator (same results, slower).

The control kernels are plain scalar Python so that they run either way; numba only makes the
fixed-rate loop fast enough for hour-long jobs at 10 kHz.

Caching: numba stamps a cached kernel with its own file's content only, so a kernel that calls
(or inlines) a kernel of another file, or reads its constants, would load a stale machine code
after that other file changed. The simulation loops compose the laws of several files, so
without a cache they were compiled in every new process (~4 s of each `polishplan run`).
`_PackageStampedLocator` stamps every kernel of this package with the digest of all of the
package's source files instead: any change to any file of `force_control` recompiles them all
(once), and otherwise each process loads them from the cache. It is registered with numba's
cache (a private but stable list, numba pinned in pyproject) for this package's files only.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

PACKAGE_DIR = Path(__file__).resolve().parent

try:  # pragma: no cover - which branch runs depends on the machine
    from numba import njit as _njit
    from numba.core import caching as _caching

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False


@cache
def package_source_digest() -> str:
    """SHA-256 over the names and contents of every .py file of this package (sorted)."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().parent == PACKAGE_DIR
    except OSError:  # pragma: no cover
        return False


if HAVE_NUMBA:

    class _PackageStamp:
        """Mixin: the source stamp is the whole package's digest, not one file's."""

        def get_source_stamp(self) -> Any:
            return ("force_control", package_source_digest())

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if not _in_package(py_file):
                return None  # any other function: numba's own locators
            return super().from_function(py_func, py_file)  # type: ignore[misc]

    class _UserProvided(_PackageStamp, _caching.UserProvidedCacheLocator):
        """NUMBA_CACHE_DIR when it is set."""

    class _InTree(_PackageStamp, _caching.InTreeCacheLocator):
        """The package's __pycache__ when it is writable."""

    class _UserWide(_PackageStamp, _caching.UserWideCacheLocator):
        """The user's cache folder otherwise (an installed, read-only package)."""

    _PACKAGE_LOCATORS = [_UserProvided, _InTree, _UserWide]
    _locators = _caching.CacheImpl._locator_classes
    if not any(locator in _locators for locator in _PACKAGE_LOCATORS):
        _locators[:0] = _PACKAGE_LOCATORS


def njit(
    function: Callable[..., Any] | None = None, *, cache: bool = True, inline: bool = False
) -> Any:
    """Compile `function` with numba (no Python objects) if numba is available.

    Cached on disk, stamped with the whole package's sources (see the module docstring), so
    kernels may call and inline kernels of other files of this package (`cache=False`: compiled
    in every process).
    `inline=True` inlines the function into its callers (numba's `inline="always"`): the
    small per-sample steps of the controller, which are called from the loops once a sample.
    """

    def decorate(f: Callable[..., Any]) -> Callable[..., Any]:
        if not HAVE_NUMBA:
            return f
        return _njit(cache=cache, nogil=True, inline="always" if inline else "never")(f)

    return decorate if function is None else decorate(function)
