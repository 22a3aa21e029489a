"""Where compiled kernels are kept: a cache keyed by what the code is made from, so that it
travels between folders, machines of one platform, wheels and CI jobs.

numba's own cache keys a kernel by the path of its source file and the exact CPU of the
machine that compiled it; this one keys it by:

- the **target**: kernels are compiled for a named baseline CPU, ``x86-64-v3`` (AVX2, FMA,
  BMI2: every x86-64 machine since 2015) when this machine has its features, so that code
  compiled on one machine runs on any other that has them; a machine without them (or
  ``VRENDER_KERNEL_TARGET=host``, or numba's own ``NUMBA_CPU_NAME``) compiles for itself;
- numba's, llvmlite's and Python's versions and the platform, in the folder's name;
- the **content** of the kernel's module and of every module of the package it imports,
  transitively (the code of a kernel called or inlined from another module, and the
  constants it reads there, are compiled into it); a file's time and path play no part;
- within a module, numba's key: the signature, the code generator's target and the
  function's bytecode.

The folder: the package's own ``compiled/`` (what a wheel ships; in a checkout, what
``render warmup`` fills), read first and written when it is writable, else followed by the
user's cache folder (``$XDG_CACHE_HOME/vrender/kernels``) for what it lacks. A folder named
by ``VRENDER_KERNEL_CACHE`` (or numba's ``NUMBA_CACHE_DIR``) replaces both: a CI job's
restored cache, a benchmark's empty one.

A data file holds one compiled signature under a name made from its key, whole (written to
a temporary name, then renamed) and with a digest: renders racing to fill an empty cache
never see a half-written file nor one another's code under their key, and a file cut short,
damaged or pickled by another numba is compiled again instead of loaded. A folder that
cannot be written is no error: the kernel compiles in the next process again.
"""
from __future__ import annotations

import contextlib
import functools
import glob
import hashlib
import os
import pickle
import platform
import re
import shutil
import sys
import threading

import llvmlite
import numba
from numba.core import config
from numba.core.caching import Cache, CompileResultCacheImpl, _CacheLocator

#: the named CPU the kernels are compiled for where this machine has its features
BASELINE = "x86-64-v3"
#: LLVM's names for the features x86-64-v3 adds to x86-64 (with v2's)
BASELINE_FEATURES = ("avx", "avx2", "bmi", "bmi2", "cx16", "f16c", "fma", "lzcnt", "movbe",
                     "popcnt", "sahf", "sse3", "sse4.1", "sse4.2", "ssse3", "xsave")

#: the numba and llvmlite names this module relies on (a test fails when one is gone)
NEEDS = ("numba.core.caching.Cache._index_key",
         "numba.core.caching.CompileResultCacheImpl.reduce",
         "numba.core.caching.CompileResultCacheImpl.rebuild",
         "numba.core.caching.CompileResultCacheImpl.check_cachable",
         "numba.core.caching.CompileResultCacheImpl.filename_base",
         "numba.core.caching._CacheLocator",
         "numba.core.serialize.dumps",
         "numba.core.registry.cpu_target",
         "numba.core.config.CPU_NAME",
         "numba.core.config.CPU_FEATURES",
         "numba.core.config.CACHE_DIR",
         "numba.core.config.reload_config",
         "numba.core.runtime.rtsys.initialize",
         "llvmlite.binding.ffi.lib._lock._cblist",
         "llvmlite.binding.get_host_cpu_features",
         "llvmlite.binding.get_host_cpu_name")

#: the start of every data file, then the payload's sha256, then the payload
MAGIC = b"vrender-kernel-1\n"

#: the package's folder of compiled kernels (shipped in a wheel, filled in a checkout)
PACKAGE_FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                              "compiled")


@functools.lru_cache(maxsize=1)
def _host_features() -> frozenset:
    import llvmlite.binding as ll

    return frozenset(f[1:] for f in ll.get_host_cpu_features().flatten().split(",")
                     if f.startswith("+"))


def _numba_codegen_made() -> bool:
    from numba.core import registry

    return "_toplevel_target_context" in vars(registry.cpu_target)


#: why the kernels are compiled for this machine's CPU rather than BASELINE (None: they are not)
HOST_REASON: str | None = None


def choose_target() -> str:
    """Set numba's target CPU to ``BASELINE`` where this machine has its features, before
    numba makes its code generator, and return the CPU the kernels are compiled for.
    ``HOST_REASON`` says why, when that is this machine's own."""
    global HOST_REASON
    import llvmlite.binding as ll

    if config.CPU_NAME is not None:
        return config.CPU_NAME              # chosen by the user (NUMBA_CPU_NAME)
    wanted = os.environ.get("VRENDER_KERNEL_TARGET", BASELINE)
    lacking = sorted(set(BASELINE_FEATURES) - _host_features())
    if wanted == "host":
        HOST_REASON = "VRENDER_KERNEL_TARGET=host"
    elif wanted != BASELINE:
        HOST_REASON = f"VRENDER_KERNEL_TARGET={wanted} is not {BASELINE} or host"
    elif platform.machine().lower() not in ("x86_64", "amd64"):
        HOST_REASON = f"{BASELINE} is an x86-64 baseline, this is {platform.machine()}"
    elif lacking:
        HOST_REASON = "this CPU lacks " + ", ".join(lacking) + f" of {BASELINE}"
    elif _numba_codegen_made():
        HOST_REASON = "numba compiled code in this process before vrender was imported"
    else:
        # numba's configuration only, not the environment the host's subprocesses inherit;
        # the code generator numba makes next, shared by every function of the process,
        # targets the baseline (code any CPU with its features runs, this one included)
        config.CPU_NAME, config.CPU_FEATURES = BASELINE, ""
        _keep_through_reloads()
        return BASELINE
    return ll.get_host_cpu_name()


def _keep_through_reloads() -> None:
    """numba processes its environment again before compiling when a ``NUMBA_`` variable
    has changed since (a script setting NUMBA_NUM_THREADS), which would forget the target;
    it is set again after each such reload, unless the environment now names a CPU."""
    reload = config.reload_config
    if getattr(reload, "keeps_vrender_target", False):
        return

    def reload_config():
        reload()
        if config.CPU_NAME is None and not os.environ.get("NUMBA_CPU_NAME"):
            config.CPU_NAME, config.CPU_FEATURES = BASELINE, ""

    reload_config.keeps_vrender_target = True
    config.reload_config = reload_config


def target() -> str:
    """The CPU name of the code numba makes in this process."""
    import llvmlite.binding as ll

    return config.CPU_NAME or ll.get_host_cpu_name()


def tag() -> str:
    """The folder name of one platform, target and numba/llvmlite/Python versions."""
    return (f"{sys.platform}-{platform.machine().lower()}-{target()}-py{sys.version_info[0]}"
            f"{sys.version_info[1]}-numba{numba.__version__}-llvmlite{llvmlite.__version__}")


def user_folder() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "vrender", "kernels")


@functools.lru_cache(maxsize=None)
def _writable(folder: str) -> bool:
    try:
        os.makedirs(folder, exist_ok=True)
        probe = os.path.join(folder, f".probe-{os.getpid()}-{threading.get_ident()}")
        with open(probe, "xb"):
            pass
        os.unlink(probe)
        return True
    except OSError:
        return False


def override() -> str | None:
    """The folder named by the user for the kernels instead of the package's:
    ``VRENDER_KERNEL_CACHE``, else numba's ``NUMBA_CACHE_DIR`` (its ``vrender`` folder)."""
    if os.environ.get("VRENDER_KERNEL_CACHE"):
        return os.path.abspath(os.environ["VRENDER_KERNEL_CACHE"])
    if config.CACHE_DIR:
        return os.path.join(os.path.abspath(config.CACHE_DIR), "vrender")
    return None


def roots() -> tuple[list[str], str | None]:
    """(folders read, in order; the folder written, None when none can be), each with
    ``tag()`` appended: the folder the user named (``override``) alone; else the package's
    own, then, when that is not writable, the user's cache folder."""
    t = tag()
    named = override()
    if named is not None:
        chosen = os.path.join(named, t)
        return [chosen], (chosen if _writable(chosen) else None)
    package = os.path.join(PACKAGE_FOLDER, t)
    if _writable(package):
        return [package], package
    chosen = os.path.join(user_folder(), t)
    return [package, chosen], (chosen if _writable(chosen) else None)


_IMPORT = re.compile(r"^[ \t]*from[ \t]+(\.+)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)",
                     re.M)


def _imported_files(path: str, text: str) -> list[str]:
    """The package's source files that ``path`` imports relatively (``from ..x import y``)."""
    out = []
    for dots, module, names in _IMPORT.findall(text):
        base = os.path.dirname(path)
        for _ in range(len(dots) - 1):
            base = os.path.dirname(base)
        target_path = os.path.join(base, *module.split(".")) if module else base
        names = re.sub(r"#[^\n]*", "", names).strip("()")
        for candidate in [target_path + ".py", os.path.join(target_path, "__init__.py")] + [
                os.path.join(target_path, n.split()[0] + ".py") for n in names.split(",")
                if n.split()]:
            if os.path.isfile(candidate):
                out.append(os.path.normpath(candidate))
    return out


@functools.lru_cache(maxsize=None)
def _file_facts(path: str) -> tuple[bytes, tuple]:
    """(sha256 of ``path``'s bytes, the package files it imports)."""
    with open(path, "rb") as f:
        data = f.read()
    return hashlib.sha256(data).digest(), tuple(_imported_files(path, data.decode("utf-8",
                                                                                   "replace")))


def source_files(path: str) -> list[str]:
    """``path`` and every package file it imports, transitively, sorted."""
    seen, todo = set(), [os.path.normpath(path)]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_file_facts(p)[1])
    return sorted(seen)


@functools.lru_cache(maxsize=None)
def source_digest(path: str) -> str:
    """sha256 of ``path``'s content and of every package file it imports, transitively."""
    h = hashlib.sha256()
    for p in source_files(path):
        h.update(_file_facts(p)[0])
        # the name a file is imported under is part of what it means, not its folder
        h.update(os.path.relpath(p, os.path.dirname(path)).encode())
    return h.hexdigest()[:20]


def module_folder(py_func) -> str:
    """The folder name of ``py_func``'s module: its name under the package, its digest."""
    import inspect

    path = inspect.getfile(py_func)
    name = py_func.__module__
    name = name.split("renderer.", 1)[1] if "renderer." in name else name
    return f"{name}-{source_digest(os.path.abspath(path))}"


def _key_name(key) -> str:
    return hashlib.sha256(repr(key).encode()).hexdigest()[:20]


@contextlib.contextmanager
def _without_llvm_lock_events():
    """No numba events around each foreign call into LLVM while cached code loads.

    numba broadcasts an event each time a thread takes LLVM's lock, for the timings it
    reports of a compilation; loading a kernel takes the lock many times, and the events
    cost more than the calls (bench/README.md "Run of 2026-12-23"). A load runs under numba's
    compiler lock, so no compilation, whose timings they are, runs meanwhile."""
    from llvmlite.binding import ffi

    callbacks = getattr(getattr(getattr(ffi, "lib", None), "_lock", None), "_cblist", None)
    if not isinstance(callbacks, list):
        yield
        return
    held = callbacks[:]
    callbacks.clear()
    try:
        yield
    finally:
        callbacks[:] = held + [c for c in callbacks if c not in held]


def write_whole(path: str, payload: bytes) -> None:
    """``MAGIC``, the digest and ``payload`` at ``path``, whole or not at all."""
    temp = f"{path}.{os.getpid()}-{threading.get_ident()}.tmp"
    try:
        with open(temp, "xb") as f:
            f.write(MAGIC + hashlib.sha256(payload).digest() + payload)
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise


def read_whole(path: str) -> bytes | None:
    """The payload ``write_whole`` wrote at ``path``; None when missing, cut short or damaged."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    n = len(MAGIC)
    if data[:n] != MAGIC or hashlib.sha256(data[n + 32:]).digest() != data[n:n + 32]:
        return None
    return data[n + 32:]


class KernelCache:
    """numba's cache interface for one dispatcher (``load_overload``, ``save_overload``,
    ``enable``, ``disable``, ``flush``, ``cache_path``), over the folders of ``roots``."""

    def __init__(self, py_func):
        self._py_func = py_func
        self._impl = _CompileResults(py_func)
        self._base = self._impl.filename_base
        self._folder = None
        self._enabled = True

    @property
    def _module(self) -> str:
        """``module_folder`` of the kernel, found at its first load (not at import)."""
        if self._folder is None:
            self._folder = module_folder(self._py_func)
        return self._folder

    def __repr__(self):
        return f"<KernelCache {self._module}/{self._base}>"

    @property
    def cache_path(self) -> str:
        read, written = roots()
        return os.path.join(written or read[-1], self._module)

    def enable(self):
        self._enabled = True

    def disable(self):
        self._enabled = False

    def flush(self):
        pass

    def _index_key(self, sig, codegen):
        """numba's own key: signature, code generator target, bytecode and closure."""
        return Cache._index_key(self, sig, codegen)

    def files(self) -> list[str]:
        """The data files held for this kernel's current source, in every folder read."""
        read, _ = roots()
        out = []
        for root in read:
            out += glob.glob(os.path.join(glob.escape(os.path.join(root, self._module)),
                                          glob.escape(self._base) + ".*.nbc"))
        return out

    def load_overload(self, sig, target_context):
        """The compiled code of ``sig``, or None (compile it). Loaded without first refreshing
        numba's registries: on the first load in a process that imports every typing and
        lowering registry numba has (bench/README.md "Figures behind the code's choices"),
        and machine code needs none of it; numba refreshes the context itself before anything
        it compiles. Only its runtime (NRT), which the code allocates through, is started."""
        from numba.core.runtime import rtsys

        if not self._enabled:
            return None
        key = self._index_key(sig, target_context.codegen())
        name, wanted = f"{self._base}.{_key_name(key)}.nbc", repr(key)
        read, _ = roots()
        for root in read:
            payload = read_whole(os.path.join(root, self._module, name))
            if payload is None:
                continue
            try:
                stored, data = pickle.loads(payload)
                if stored != wanted:
                    continue
                rtsys.initialize(target_context)
                with _without_llvm_lock_events():
                    return self._impl.rebuild(target_context, data)
            except Exception:       # pickled by another numba, or unreadable: compile
                continue
        return None

    def save_overload(self, sig, data):
        """Keep ``data`` (a compile result of ``sig``) in the folder written, if any."""
        from numba.core.serialize import dumps

        if not self._enabled or not self._impl.check_cachable(data):
            return
        _, written = roots()
        if written is None:
            return
        key = self._index_key(sig, data.codegen)
        folder = os.path.join(written, self._module)
        try:
            os.makedirs(folder, exist_ok=True)
            write_whole(os.path.join(folder, f"{self._base}.{_key_name(key)}.nbc"),
                        dumps((repr(key), self._impl.reduce(data))))
        except OSError:             # a full or read-only folder: compile again next time
            pass


class _Locator(_CacheLocator):
    """What numba's compile-result reducer asks of a locator here: the source file and
    line, for a warning that a kernel cannot be cached."""

    def __init__(self, py_func, py_file):
        self._py_file, self._lineno = py_file, py_func.__code__.co_firstlineno

    def get_cache_path(self):
        return PACKAGE_FOLDER

    def get_source_stamp(self):
        return None

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        return cls(py_func, py_file)


class _CompileResults(CompileResultCacheImpl):
    """numba's reduce and rebuild of a compile result, and its file name base."""

    _locator_classes = [_Locator]


def prune(folder: str | None = None) -> int:
    """Remove, under the folder written, the module folders of sources that are no longer
    the current ones (another content of a module once compiled here). Returns how many."""
    from .jit import KERNELS

    _, written = roots()
    folder = folder or written
    if folder is None or not os.path.isdir(folder):
        return 0
    current = {module_folder(k.py_func) for k in KERNELS}
    names = {c.rsplit("-", 1)[0] for c in current}
    removed = 0
    for entry in os.listdir(folder):
        path = os.path.join(folder, entry)
        if (os.path.isdir(path) and entry not in current
                and entry.rsplit("-", 1)[0] in names):
            shutil.rmtree(path, ignore_errors=True)
            removed += 1
    return removed
