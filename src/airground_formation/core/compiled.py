"""Optional numba compilation of the elementwise control core.

:func:`elementwise` compiles a function with numba when numba is installed (and
``AIRGROUND_NO_NUMBA`` is not set), and leaves it as it is otherwise. The
functions it decorates are written with NumPy ufuncs only, so they mean the
same compiled or not, on floats or arrays: the controller nodes, the bag
analysis and the offline study all call the same code. numba's on-disk cache
is used where the package's folder is writable (or ``NUMBA_CACHE_DIR`` is set).
"""

import os

try:
    if os.environ.get("AIRGROUND_NO_NUMBA"):
        raise ImportError("disabled by AIRGROUND_NO_NUMBA")
    import numba
except ImportError:  # numba is optional: everything runs, slower, without it
    numba = None

#: True when the control core is compiled.
ENABLED = numba is not None


def _cache_usable(func) -> bool:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return True
    return os.access(os.path.dirname(os.path.abspath(func.__code__.co_filename)), os.W_OK)


def elementwise(func):
    """Compile ``func`` with numba (nopython, NumPy error model) when available."""
    if numba is None:
        return func
    return numba.njit(cache=_cache_usable(func), error_model="numpy")(func)


def python_version_of(func):
    """The plain-Python function behind a compiled one (itself when not compiled)."""
    return getattr(func, "py_func", func)
