"""numba compilation of the elementwise control core, on demand, for the offline study.

There is one implementation of each function: plain Python over NumPy ufuncs and
``math``, elementwise, meaning the same on floats or arrays. The controller nodes and the
bag analysis call these functions as they are, and never import numba (it takes about
0.3 s to import and as long again to load its cached code, for nothing on NumPy arrays
or one control step).

:func:`elementwise` only registers a function. :func:`jit` builds, on first use and once
per process, a numba copy of a registered function (typically the offline study's kernel)
*together with its callees*: the copy is the same code object under new globals, in
which every registered function is replaced by its own compiled copy and every module
holding registered functions (``models``, ``control``, ``apf``, ``guard``...) by a mirror
module whose registered functions are compiled copies. numba resolves ``models.f`` on a
module object by attribute lookup at typing time, so a compiled kernel calls compiled
callees and a plain one plain callees. numba is imported by :func:`jit` only, and only
when installed and ``AIRGROUND_NO_NUMBA`` is not set (otherwise :func:`jit` returns the
function itself). numba's on-disk cache is used where the package's folder is writable
(or ``NUMBA_CACHE_DIR`` is set): the copies keep the functions' code objects, hence
their source files, so a second process loads the compiled kernel from the cache.

numba checks a cached function against its own source file only, not its callees': a
kernel cached before an edit of ``control.py`` would still run the old law. So before
the first compilation of a process, :func:`jit` compares a fingerprint of the package's
Python files (the path and contents of each: all of them, whatever this process imported)
with the one stored beside the cache, and drops the package's cached code when they differ
(:func:`drop_stale_cache`). (A file edited between a process's import and its first
compilation still gets code compiled from what it imported, under the new stamp; the next
edit drops it.)
"""

import glob
import hashlib
import importlib.util
import os
import threading
import types

#: The registered functions (plain Python), and the names of the modules that hold them.
_REGISTERED = set()
_MODULES = set()

_LOCK = threading.RLock()
_COMPILED = {}   # plain function -> its numba dispatcher
_MIRRORS = {}    # module name -> mirror module (registered functions compiled)
_PLAIN_OF = {}   # id of a compiled copy's Python function -> the registered function
_NUMBA = []      # [numba module or None], once imported (or found missing)


def elementwise(func):
    """Register ``func`` for :func:`jit`; it is returned unchanged (plain Python)."""
    _REGISTERED.add(func)
    _MODULES.add(func.__module__)
    return func


def numba_installed() -> bool:
    """numba can be found and is not disabled by ``AIRGROUND_NO_NUMBA`` (not imported)."""
    if os.environ.get("AIRGROUND_NO_NUMBA"):
        return False
    return importlib.util.find_spec("numba") is not None


def _numba():
    """The numba module, imported on the first call; None when missing or disabled."""
    with _LOCK:
        if not _NUMBA:
            module = None
            if numba_installed():
                try:
                    import numba as module
                except ImportError:  # installed but unusable (e.g. a NumPy it does not know)
                    module = None
            _NUMBA.append(module)
        return _NUMBA[0]


def enabled() -> bool:
    """True when :func:`jit` compiles (imports numba if it was not yet)."""
    return _numba() is not None


def __getattr__(name):
    # ``compiled.ENABLED``, as before, but computed (numba imported) only when asked for.
    if name == "ENABLED":
        return enabled()
    raise AttributeError("module {!r} has no attribute {!r}".format(__name__, name))


def _cache_usable(func) -> bool:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return True
    return os.access(os.path.dirname(os.path.abspath(func.__code__.co_filename)), os.W_OK)


def _resolve(value, numba):
    """What ``value`` (a global of a function being compiled) becomes in the copy."""
    try:
        registered = value in _REGISTERED
    except TypeError:  # unhashable globals are left as they are
        registered = False
    if registered:
        return _compile(value, numba)
    if isinstance(value, types.ModuleType) and value.__name__ in _MODULES:
        return _mirror(value, numba)
    return value


def _mirror(module, numba):
    mirror = _MIRRORS.get(module.__name__)
    if mirror is None:
        mirror = types.ModuleType(module.__name__, module.__doc__)
        _MIRRORS[module.__name__] = mirror  # before filling it: modules may refer to each other
        for name, value in list(vars(module).items()):
            if name not in ("__name__", "__doc__"):
                setattr(mirror, name, _resolve(value, numba))
    return mirror


def _compile(func, numba):
    dispatcher = _COMPILED.get(func)
    if dispatcher is not None:
        return dispatcher
    new_globals = {}  # type: dict
    copy = types.FunctionType(func.__code__, new_globals, func.__name__, func.__defaults__,
                              func.__closure__)
    copy.__qualname__ = func.__qualname__
    copy.__module__ = func.__module__
    copy.__doc__ = func.__doc__
    copy.__kwdefaults__ = func.__kwdefaults__
    dispatcher = numba.njit(cache=_cache_usable(func), error_model="numpy")(copy)
    _COMPILED[func] = dispatcher
    _PLAIN_OF[id(copy)] = func
    # Filled after the dispatcher is memoised (numba reads the globals when it compiles,
    # at the first call), so that functions calling each other resolve to one copy.
    for name, value in list(func.__globals__.items()):
        new_globals[name] = _resolve(value, numba)
    return dispatcher


_FINGERPRINT_FILE = "airground_numba.fingerprint"
_CHECKED = []    # [True] once this process has checked the cache


def _sources():
    """Every Python file of the package: the fingerprint must not depend on which modules
    a process happens to have imported (each kind of process would otherwise drop the
    others' cache)."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = []
    for folder, _, files in os.walk(package):
        out.extend(os.path.join(folder, f) for f in files if f.endswith(".py"))
    return sorted(out)


def _cache_dirs(sources):
    """The folders where numba keeps the cached code of these source files: the
    ``__pycache__`` beside each, and with ``NUMBA_CACHE_DIR`` every folder below it (numba
    names its folders there after the source folder and a hash of its path)."""
    dirs = {os.path.join(os.path.dirname(path), "__pycache__") for path in sources}
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        dirs.update(folder for folder, _, _ in os.walk(root))
    return sorted(dirs)


def drop_stale_cache() -> bool:
    """Drop the package's numba cache when a file of the package changed since it was
    written (see the module docstring). Returns True when it dropped it."""
    sources = _sources()
    digest = hashlib.sha256()
    for path in sources:
        try:
            with open(path, "rb") as fh:   # contents, not times: a touch or a checkout
                content = fh.read()         # of the same code keeps the cache
        except OSError:
            continue
        digest.update(path.encode() + b"\0" + hashlib.sha256(content).digest())
    fingerprint = digest.hexdigest()
    dirs = _cache_dirs(sources)
    stamp_dir = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "__pycache__")
    stamp = os.path.join(stamp_dir, _FINGERPRINT_FILE)
    try:
        with open(stamp) as fh:
            if fh.read().strip() == fingerprint:
                return False
    except OSError:
        pass
    stems = {os.path.splitext(os.path.basename(p))[0] for p in sources}
    for folder in dirs:
        for cached in glob.glob(os.path.join(folder, "*.nb[ic]")):
            if os.path.basename(cached).split(".", 1)[0] in stems:
                try:
                    os.remove(cached)
                except OSError:
                    pass
    try:
        os.makedirs(stamp_dir, exist_ok=True)
        with open(stamp, "w") as fh:
            fh.write(fingerprint + "\n")
    except OSError:
        pass
    return True


def jit(func):
    """The numba-compiled copy of the registered function ``func``, whose callees are
    compiled copies too (built on the first call, then memoised); ``func`` itself when
    numba is missing or disabled. Compilation proper happens at the copy's first call,
    for the argument types it gets (or is loaded from numba's cache)."""
    numba = _numba()
    if numba is None:
        return func
    if func not in _REGISTERED:
        raise ValueError("{} is not registered with @elementwise".format(func.__qualname__))
    with _LOCK:
        if not _CHECKED:
            drop_stale_cache()
            _CHECKED.append(True)
        return _compile(func, numba)


def with_compiled_callees(func):
    """A plain-Python copy of the registered ``func`` whose callees are compiled copies
    (the benchmarks' "Python loop over compiled functions"); ``func`` without numba."""
    numba = _numba()
    if numba is None:
        return func
    with _LOCK:
        new_globals = {name: _resolve(value, numba) for name, value in func.__globals__.items()}
    copy = types.FunctionType(func.__code__, new_globals, func.__name__, func.__defaults__,
                              func.__closure__)
    copy.__qualname__ = func.__qualname__
    copy.__module__ = func.__module__
    return copy


def python_version_of(func):
    """The plain-Python function behind a compiled copy (``func`` itself when plain)."""
    py_func = getattr(func, "py_func", func)
    return _PLAIN_OF.get(id(py_func), py_func)
