"""Replacements of numba internals that make loading cached kernels cheaper, process-wide.

Each one changes how numba loads code for every function in the process, vrender's or not,
so none is applied on import: ``vrender.tune_process()`` (which the ``render`` command, the
batch workers and the pytest plugin call) applies them all. Each needs numba names that a
later numba may rename or remove; ``PATCHES`` lists them, ``missing()`` says which are gone
(a test fails then, instead of the replacement silently doing nothing), and a replacement
whose names are missing is left out, numba then doing as it does.
"""
import os
from dataclasses import dataclass
from typing import Callable

import numba


@dataclass(frozen=True)
class Patch:
    """One replacement: what it does, the numba names it relies on, how it is applied."""

    name: str
    needs: tuple
    apply: Callable


def _cached_code_loaded_as_machine_code() -> None:
    """Load cached code as machine code only: its LLVM bitcode is parsed when a compilation
    links against it, and the JIT engine is asked for its symbols instead of listing them.

    numba caches each kernel as its machine code plus its LLVM bitcode, which a later
    compilation needs to link (inline) it into new code. Loading parses the bitcode at once
    and lists every symbol it defines, one foreign call at a time, to answer one question
    later, "is this name defined?" (a kernel's entry point, its recursion stubs): a large
    part of a kernel's load, for code that is only run (bench/README.md "Run of
    2026-12-23"). Here a
    loaded library keeps its bitcode unparsed until numba asks for the module to link, and
    a name that is not among the symbols of the modules numba compiled in this process is
    looked up in the engine, which knows the symbols of the machine code it loaded (functions
    and the globals other modules can see; a module's own constants are never asked for by
    name). Where numba lacks these methods it is left as it is."""
    import llvmlite.binding as ll
    from numba.core.codegen import CPUCodeLibrary, JitEngine

    if not all(hasattr(CPUCodeLibrary, name) for name in (
            "_unserialize", "_get_module_for_linking", "_set_compiled_object",
            "enable_object_caching", "_finalize_final_module")) or \
            not all(hasattr(JitEngine, name) for name in (
                "is_symbol_defined", "get_global_value_address")):
        return
    unserialize = CPUCodeLibrary._unserialize.__func__
    module_for_linking = CPUCodeLibrary._get_module_for_linking

    def load_machine_code(cls, codegen, state):
        name, kind, data = state
        if kind != "object":
            return unserialize(cls, codegen, state)
        object_code, shared_bitcode = data
        library = codegen.create_library(name)
        assert isinstance(library, cls)
        library.enable_object_caching()
        library._set_compiled_object(object_code)
        library._bitcode_to_link = shared_bitcode
        library._finalize_final_module()
        return library

    def parsed_for_linking(self):
        bitcode = self.__dict__.pop("_bitcode_to_link", None)
        if bitcode is not None and self._shared_module is None:
            self._shared_module = ll.parse_bitcode(bitcode)
        return module_for_linking(self)

    def is_symbol_defined(self, name):
        return name in self._defined_symbols or self.get_global_value_address(name) != 0

    CPUCodeLibrary._unserialize = classmethod(load_machine_code)
    CPUCodeLibrary._get_module_for_linking = parsed_for_linking
    JitEngine.is_symbol_defined = is_symbol_defined



def _runtime_name(codegen) -> str:
    """The file name of the runtime's machine code for ``codegen``, keyed by what the code
    depends on (numba's and llvmlite's versions, the target machine's triple, CPU and
    features, numba's NRT debugging settings); it is kept in the kernels' folders
    (``cache.roots``)."""
    import hashlib

    import llvmlite
    from numba.core import config

    key = repr((numba.__version__, llvmlite.__version__, codegen.magic_tuple(),
                config.DEBUG_NRT, config.DEBUG_NRT_STACK_LIMIT, config.MACHINE_BITS))
    return f"nrt-{hashlib.sha256(key.encode()).hexdigest()[:16]}.bin"


def _compile_runtime(ctx):
    """The runtime's library compiled as numba compiles it, its machine code kept for
    storing."""
    from numba.core.runtime import nrtdynmod

    ir_module, library = nrtdynmod.create_nrt_module(ctx)
    library.enable_object_caching()
    library.add_ir_module(ir_module)
    library.finalize()
    return library


def _runtime_paths(codegen) -> tuple[list[str], str | None]:
    """(the files the runtime's machine code for ``codegen`` is read from, in order; the
    one it is written to, None when no folder can be): in the kernels' folders."""
    from . import cache

    name = _runtime_name(codegen)
    read, written = cache.roots()
    return ([os.path.join(f, name) for f in read],
            None if written is None else os.path.join(written, name))


def _runtime_library(ctx):
    """numba's runtime (NRT) functions for ``ctx``: loaded from the kernels' folders, or
    compiled and kept there. A file that is missing, damaged or of another numba is compiled
    again."""
    import pickle

    from . import cache

    try:
        codegen = ctx.codegen()
        read, written = _runtime_paths(codegen)
    except Exception:       # no folder to use: compile, as numba does
        return _compile_runtime(ctx)
    for path in read:
        payload = cache.read_whole(path)
        if payload is None:
            continue
        try:
            return codegen.unserialize_library(pickle.loads(payload))
        except Exception:   # pickled by another numba
            continue
    library = _compile_runtime(ctx)
    if written is not None:
        try:
            cache.write_whole(written, pickle.dumps(library.serialize_using_object_code(),
                                                    protocol=4))
        except OSError:     # a full or read-only folder: the next process compiles again
            pass
    return library


def _runtime_from_cache() -> None:
    """Let numba's runtime load its few functions as machine code kept in the kernel cache,
    instead of compiling them from LLVM IR in every process (a cost every command paid;
    bench/README.md "Run of 2026-12-23"). numba makes them the same way each time from its own
    source, so the code depends only on what ``_runtime_file`` keys it by. Where numba lacks
    the functions used here, the runtime is left as numba makes it."""
    try:
        from numba.core.runtime import nrtdynmod
    except ImportError:
        return
    if not all((hasattr(nrtdynmod, "compile_nrt_functions"),
                hasattr(nrtdynmod, "create_nrt_module"))):
        return
    nrtdynmod.compile_nrt_functions = _runtime_library



def _environments_without_numba_s_modules() -> None:
    """Rebuild the environment of cached code from one of numba's own modules without
    importing that module.

    Each function of a kernel's cached code comes with an environment: the globals of the
    module it was written in and a list of constants. Loading rebuilds it by importing the
    module for its dictionary. A parallel kernel's code holds numba's implementations of
    array allocation and reductions, so the first one loaded imports ``numba.np.arrayobj``
    and ``numba.np.arraymath`` with their typing registrations, in every command. The
    globals are read only by code numba compiled in object mode, which numba's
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


def _arrays_typed_without_importing_numpy_ma() -> None:
    """Type an array argument without importing ``numpy.ma`` while no masked array can exist.

    numba's type of an array first asks whether it is one of ``numpy.ma``'s masked arrays,
    which it refuses. numpy imports ``numpy.ma`` at its first mention, so the first array
    any kernel of a process is given imports it: 8-26 ms of every command, for a module no
    render uses (bench/README.md "Typing the first array"). While ``numpy.ma`` is not
    imported, no masked array exists and the question has its answer; once it is imported,
    numba's own function answers every call. Where numba's function is not the one
    registered for arrays (another numba, or a registration of someone else's), it is left
    as it is."""
    import sys

    import numpy as np
    from numba.core import errors, types
    from numba.core.typing import typeof
    from numba.np import numpy_support

    numba_s = getattr(typeof, "_typeof_ndarray", None)
    if numba_s is None or typeof.typeof_impl.dispatch(np.ndarray) is not numba_s:
        return

    def typeof_ndarray(val, c):
        if "numpy.ma" in sys.modules:
            return numba_s(val, c)
        try:
            dtype = numpy_support.from_dtype(val.dtype)
        except errors.NumbaNotImplementedError:
            raise errors.NumbaValueError(f"Unsupported array dtype: {val.dtype}") from None
        return types.Array(dtype, val.ndim, numpy_support.map_layout(val),
                           readonly=not val.flags.writeable)

    typeof.typeof_impl.register(np.ndarray)(typeof_ndarray)


def _resolves(dotted: str) -> bool:
    """Whether a dotted name (module, then attributes) exists in this numba / llvmlite."""
    import importlib

    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


PATCHES = (
    Patch("cached code loaded as machine code", (
        "numba.core.codegen.CPUCodeLibrary._unserialize",
        "numba.core.codegen.CPUCodeLibrary._get_module_for_linking",
        "numba.core.codegen.CPUCodeLibrary._set_compiled_object",
        "numba.core.codegen.CPUCodeLibrary.enable_object_caching",
        "numba.core.codegen.CPUCodeLibrary._finalize_final_module",
        "numba.core.codegen.JitEngine.is_symbol_defined",
        "numba.core.codegen.JitEngine.get_global_value_address"),
        _cached_code_loaded_as_machine_code),
    Patch("numba's runtime kept as machine code", (
        "numba.core.runtime.nrtdynmod.compile_nrt_functions",
        "numba.core.runtime.nrtdynmod.create_nrt_module"),
        _runtime_from_cache),
    Patch("environments of numba's modules without importing them", (
        "numba.core.environment._rebuild_env",
        "numba.core.environment.Environment._memo",
        "numba.core.environment.lookup_environment"),
        _environments_without_numba_s_modules),
    Patch("arrays typed without importing numpy.ma", (
        "numba.core.typing.typeof.typeof_impl",
        "numba.core.typing.typeof._typeof_ndarray",
        "numba.np.numpy_support.from_dtype",
        "numba.np.numpy_support.map_layout",
        "numba.core.errors.NumbaNotImplementedError",
        "numba.core.errors.NumbaValueError"),
        _arrays_typed_without_importing_numpy_ma),
)

#: the names of the patches applied in this process
APPLIED: list = []


def missing() -> dict:
    """Patch name -> the numba names it relies on that this numba lacks (empty: all there)."""
    out = {}
    for patch in PATCHES:
        gone = [n for n in patch.needs if not _resolves(n)]
        if gone:
            out[patch.name] = gone
    return out


def apply_all() -> None:
    """Apply every patch whose names this numba has, once per process."""
    gone = missing()
    for patch in PATCHES:
        if patch.name not in APPLIED and patch.name not in gone:
            patch.apply()
            APPLIED.append(patch.name)
