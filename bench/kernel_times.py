#!/usr/bin/env python
"""Per kernel, what one command spends on it: loading it from the kernels' cache, or compiling it.

    .venv/bin/python bench/kernel_times.py house -o /tmp/house.png
    VRENDER_KERNEL_CACHE=$(mktemp -d) .venv/bin/python bench/kernel_times.py house -o /tmp/house.png

Runs ``render ARGS`` in this process. A kernel loaded from the cache is timed around its
dispatcher's cache load (the first load of a process also pays numba's own start: its
runtime and code generator); a compiled one from numba's compile event, exclusive of the
other kernels it compiles on the way, with the numba library functions it needs counted in
it. Prints a markdown table, slowest first, and the totals.
"""
import sys
import time

from numba.core import event

from vrender.renderer.runtime import cache, jit

loads = {}       # kernel -> seconds
compiles = {}    # kernel -> seconds (exclusive of our other kernels)
_stack = []      # [name or None, start, seconds of nested kernels]


def _name(dispatcher):
    f = dispatcher.py_func
    return f"{f.__module__.removeprefix('vrender.')}.{f.__qualname__}"


_load = cache.KernelCache.load_overload


def _timed_load(self, sig, target_context):
    t = time.perf_counter()
    try:
        return _load(self, sig, target_context)
    finally:
        name = f"{self._py_func.__module__.removeprefix('vrender.')}.{self._py_func.__qualname__}"
        loads[name] = loads.get(name, 0.0) + time.perf_counter() - t


cache.KernelCache.load_overload = _timed_load


class _Compiles(event.Listener):
    def on_start(self, ev):
        d = (ev.data or {}).get("dispatcher")
        ours = d is not None and any(d is k for k in jit.KERNELS)
        _stack.append([_name(d) if ours else None, time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, t0, nested = _stack.pop()
        total = time.perf_counter() - t0
        if name is None:
            return          # a numba library function: counted in the kernel that needs it
        compiles[name] = compiles.get(name, 0.0) + total - nested
        owner = next((s for s in reversed(_stack) if s[0] is not None), None)
        if owner is not None:
            owner[2] += total


event.register("numba:compile", _Compiles())


def main():
    from vrender.cli.main import main as render

    t = time.perf_counter()
    code = render(sys.argv[1:])
    wall = time.perf_counter() - t
    kinds = {}
    for d in jit.KERNELS:
        o = d.targetoptions
        kinds[_name(d)] = ("inline" if o.get("inline") == "always" else
                           "parallel" if o.get("parallel") else "serial")
    print("| kernel | kind | loaded from the cache, ms | compiled, s |")
    print("|---|---|---:|---:|")
    for name in sorted(set(loads) | set(compiles),
                       key=lambda n: -(compiles.get(n, 0.0) + loads.get(n, 0.0))):
        lo, co = loads.get(name), compiles.get(name)
        print(f"| {name} | {kinds.get(name, '?')} | {'-' if lo is None else f'{1000 * lo:.1f}'} "
              f"| {'-' if co is None else f'{co:.2f}'} |")
    print(f"\n`render {' '.join(sys.argv[1:])}`: exit {code}, {wall:.2f} s in this process; "
          f"{len(loads)} cache loads, {sum(loads.values()):.3f} s; {len(compiles)} kernels "
          f"compiled, {sum(compiles.values()):.1f} s")


if __name__ == "__main__":
    import vrender

    vrender.tune_process()  # as the render command does
    main()
