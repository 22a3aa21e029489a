"""The one place numba's flags are chosen: ``kernel``, ``parallel_kernel`` and
``inline_kernel``.

``cache=True`` so that a second run does not pay the JIT: numba keeps the compiled code beside
the module when that folder is writable and falls back to a per-user cache folder otherwise
(``NUMBA_CACHE_DIR`` overrides both). ``fastmath`` stays off: pictures must be reproducible
to the bit, and depth tests must see IEEE comparisons.

Every kernel made here is listed in ``KERNELS`` (``render warmup --list`` shows them), and a
compilation of one of them (a kernel the cache did not hold) is reported to
``renderer/firstrun.py``, which says so once on the command line.
"""
import os
import threading

# Idle OpenMP workers sleep instead of spinning: renders often run many at once (make -j),
# and a spinning worker steals the core another render needs. Read when the pool starts.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
from numba.core import event  # noqa: E402
from numba.core.runtime import rtsys  # noqa: E402

from . import firstrun  # noqa: E402

#: every dispatcher made by the decorators below, in the order their modules were imported
KERNELS: list = []


def _load_without_refresh(dispatcher) -> None:
    """Load ``dispatcher``'s cached code without first refreshing numba's registries.

    numba's cache refreshes the target context before every load: on the first load in a
    process that imports and installs every typing and lowering registry numba has (linear
    algebra, random generators, typed containers...), a tenth of a second or more, and
    loading machine code needs none of it. numba refreshes the context itself before
    anything it compiles or lowers, so only the runtime (NRT), which the loaded code
    allocates through, is started here. Where numba's cache lacks these methods the load is
    left as numba does it."""
    cache = getattr(dispatcher, "_cache", None)
    guard = getattr(cache, "_guard_against_spurious_io_errors", None)
    load = getattr(cache, "_load_overload", None)
    if guard is None or load is None:
        return

    def load_overload(sig, target_context):
        rtsys.initialize(target_context)
        with guard():
            return load(sig, target_context)
        return None     # the guard swallowed an I/O error: compile instead

    cache.load_overload = load_overload


def _symbols_looked_up_when_asked() -> None:
    """Let numba's JIT engine look a symbol up in the modules of the code it loaded from the
    cache when it is asked for it, instead of listing every symbol of each module as it loads.

    numba keeps the names of the symbols its session defines to answer one question, "is
    this name defined?" (the address of a kernel's entry point, its recursion stubs). For
    code loaded from the cache it lists them by walking each module's functions and globals
    one foreign call at a time: a third of a kernel's load, 50 ms of a first `render house`.
    Here a loaded module is kept, and a name asked for is looked up in those modules
    directly: the same answers for every name that can be asked (functions and the globals
    other modules can see; a module's own constants are never asked for by name). Modules
    numba compiles are listed as numba lists them. Where numba's engine lacks these methods
    it is left as it is."""
    from numba.core.codegen import JitEngine

    if not all(hasattr(JitEngine, name) for name in (
            "_load_defined_symbols", "is_symbol_defined", "add_module")):
        return
    list_symbols = JitEngine._load_defined_symbols

    def keep_module(self, mod):
        self.__dict__.setdefault("_modules_to_ask", []).append(mod)

    def is_symbol_defined(self, name):
        if name in self._defined_symbols:
            return True
        for mod in self.__dict__.get("_modules_to_ask", ()):
            for find in (mod.get_function, mod.get_global_variable):
                try:
                    found = find(name)
                except NameError:
                    continue
                if not found.is_declaration:
                    self._defined_symbols.add(name)
                    return True
        return False

    def add_module(self, module):
        list_symbols(self, module)
        return self._ee.add_module(module)

    JitEngine._load_defined_symbols = keep_module
    JitEngine.is_symbol_defined = is_symbol_defined
    JitEngine.add_module = add_module


_symbols_looked_up_when_asked()


def _runtime_file(codegen) -> str:
    """Where the runtime's machine code for ``codegen`` is kept: the folder numba caches this
    module's kernels in, under a name keyed by what the code depends on (numba's and
    llvmlite's versions, the target machine's triple, CPU and features, numba's NRT debugging
    settings)."""
    import hashlib

    import llvmlite
    from numba.core import caching, config

    key = repr((numba.__version__, llvmlite.__version__, codegen.magic_tuple(),
                config.DEBUG_NRT, config.DEBUG_NRT_STACK_LIMIT, config.MACHINE_BITS))
    folder = caching.CompileResultCacheImpl(_runtime_file).locator.get_cache_path()
    return os.path.join(folder, f"nrt-{hashlib.sha256(key.encode()).hexdigest()[:16]}.bin")


def _load_runtime(path: str, codegen):
    """The runtime's library kept at ``path``, or None when its digest does not match."""
    import hashlib
    import pickle

    with open(path, "rb") as f:
        digest, payload = f.read(32), f.read()
    if hashlib.sha256(payload).digest() != digest:
        return None
    return codegen.unserialize_library(pickle.loads(payload))


def _store_runtime(path: str, library) -> None:
    """Keep ``library`` at ``path``, whole or not at all (a render started beside this one
    reads either no file or a complete one)."""
    import hashlib
    import pickle

    payload = pickle.dumps(library.serialize_using_object_code(), protocol=4)
    temp = f"{path}.{os.getpid()}-{threading.get_ident()}.tmp"
    try:
        with open(temp, "xb") as f:
            f.write(hashlib.sha256(payload).digest() + payload)
        os.replace(temp, path)
    except BaseException:
        if os.path.exists(temp):
            os.unlink(temp)
        raise


def _compile_runtime(ctx):
    """The runtime's library compiled as numba compiles it, its machine code kept for
    storing."""
    from numba.core.runtime import nrtdynmod

    ir_module, library = nrtdynmod.create_nrt_module(ctx)
    library.enable_object_caching()
    library.add_ir_module(ir_module)
    library.finalize()
    return library


def _runtime_library(ctx):
    """numba's runtime (NRT) functions for ``ctx``: loaded from the kernel cache, or compiled
    and kept there. A file that is missing, of another key or damaged is compiled again."""
    try:
        codegen = ctx.codegen()
        path = _runtime_file(codegen)
    except Exception:       # no cache folder numba could use: compile, as numba does
        return _compile_runtime(ctx)
    try:
        library = _load_runtime(path, codegen)
        if library is not None:
            return library
    except Exception:       # missing, cut short, or pickled by another numba
        pass
    library = _compile_runtime(ctx)
    try:
        _store_runtime(path, library)
    except OSError:         # a read-only cache folder: the next process compiles again
        pass
    return library


def _runtime_from_cache() -> None:
    """Let numba's runtime load its few functions as machine code kept in the kernel cache,
    instead of compiling them from LLVM IR in every process (20-30 ms of each command, a
    twentieth of a `render house`). numba makes them the same way each time from its own
    source, so the code depends only on what ``_runtime_file`` keys it by. Where numba lacks
    the functions used here, the runtime is left as numba makes it."""
    try:
        from numba.core import caching
        from numba.core.runtime import nrtdynmod
    except ImportError:
        return
    if not all((hasattr(nrtdynmod, "compile_nrt_functions"),
                hasattr(nrtdynmod, "create_nrt_module"),
                hasattr(caching, "CompileResultCacheImpl"))):
        return
    nrtdynmod.compile_nrt_functions = _runtime_library


_runtime_from_cache()


def _environments_without_numba_s_modules() -> None:
    """Rebuild the environment of cached code from one of numba's own modules without
    importing that module.

    Each function of a kernel's cached code comes with an environment: the globals of the
    module it was written in and a list of constants. Loading rebuilds it by importing the
    module for its dictionary. A parallel kernel's code holds numba's implementations of
    array allocation and reductions, so the first one loaded imports ``numba.np.arrayobj``
    and ``numba.np.arraymath`` with their typing registrations (30 to 45 ms of every
    command). The globals are read only by code numba compiled in object mode, which numba's
    implementations never are; so an environment of a numba module not imported yet gets a
    dictionary that holds the module's name only (what numba checks to pickle it again).
    Environments with constants, and those of any other module, are rebuilt as numba does.
    Where numba lacks the functions used here, it is left as it is."""
    import sys

    from numba.core import environment

    rebuild = getattr(environment, "_rebuild_env", None)
    Environment = getattr(environment, "Environment", None)
    if rebuild is None or getattr(Environment, "_memo", None) is None:
        return

    def rebuild_env(modname, consts, env_name):
        if (consts or not isinstance(modname, str) or not modname.startswith("numba.")
                or modname in sys.modules
                or environment.lookup_environment(env_name) is not None):
            return rebuild(modname, consts, env_name)
        env = Environment({"__name__": modname})
        env.env_name = env_name
        Environment._memo[env_name] = env
        return env

    # pickled environments name numba's function, as numba writes them, so that a cache
    # written here reads the same in a process without this change
    rebuild_env.__module__, rebuild_env.__qualname__ = rebuild.__module__, rebuild.__qualname__
    environment._rebuild_env = rebuild_env


_environments_without_numba_s_modules()


def _listed(decorator):
    """``decorator``, which also lists the dispatcher it makes in ``KERNELS``."""
    def make(f):
        dispatcher = decorator(f)
        _load_without_refresh(dispatcher)
        KERNELS.append(dispatcher)
        return dispatcher
    return make


kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy"))
parallel_kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False, parallel=True,
                                     error_model="numpy"))
# The named steps of a long kernel: numba inlines them into their caller before compiling
# it, which saves the call. The arrays a step takes are still reference-counted each time it
# runs, so a step that runs very often must take few arrays or stay written out in its
# caller's loop: as a step, the BSP build's partition of a list (a dozen arrays, once per
# node) cost 5 % of the build.
inline_kernel = _listed(numba.njit(cache=True, nogil=True, fastmath=False,
                                   error_model="numpy", inline="always"))
prange = numba.prange


class _Compiles(event.Listener):
    """Tells ``firstrun`` when numba compiles one of our kernels (never on a cache hit)."""

    def on_start(self, ev):
        dispatcher = (ev.data or {}).get("dispatcher")
        if dispatcher is not None and any(dispatcher is k for k in KERNELS):
            firstrun.compiling(dispatcher.py_func.__qualname__)

    def on_end(self, ev):
        pass


event.register("numba:compile", _Compiles())
