"""What numba compiles, and what the renderer's kernels read, for tests that keep numba's
costly functions out of the kernels."""
import contextlib
import dis


@contextlib.contextmanager
def compiled():
    """A list of the qualified names of the functions numba compiles inside the block."""
    from numba.core import event

    names = []

    class Compiles(event.Listener):
        def on_start(self, ev):
            names.append(ev.data["dispatcher"].py_func.__qualname__)

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Compiles()):
        yield names


def _names_read(code, opnames) -> set:
    """The names the ``opnames`` instructions of ``code`` and of the functions inside it read."""
    names = {i.argval for i in dis.get_instructions(code) if i.opname in opnames}
    for const in code.co_consts:
        if hasattr(const, "co_code"):
            names |= _names_read(const, opnames)
    return names


def kernels_reading(names, opnames) -> tuple[int, list]:
    """(how many kernels the renderer has, the sorted names of those whose code reads one of
    ``names`` by an ``opnames`` instruction: LOAD_GLOBAL for a builtin, LOAD_ATTR or
    LOAD_METHOD for an attribute)."""
    from vrender.renderer.jobs.warmup import kernel_modules
    from vrender.renderer.runtime.jit import KERNELS

    kernel_modules()
    return len(KERNELS), sorted(f"{d.py_func.__module__}.{d.py_func.__qualname__}"
                                for d in KERNELS
                                if set(names) & _names_read(d.py_func.__code__, opnames))
