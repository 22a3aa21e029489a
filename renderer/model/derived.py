"""What is computed from a scene once and kept with it: ``@derived`` accessors.

A scene is immutable, so what a render computes from it (its bounds, its faces' normals, its
shading mesh, its BSP tree...) is kept in ``Scene.cache`` for the next render of it. Each
such value has one accessor, a function of the scene (and of hashable parameters) decorated
with ``@derived``: the accessor itself is the key it is kept under, so a value is named by the
function that makes it, in the module that knows how, and ``DERIVED`` lists them all.

A value a later stage needs can be started ``ahead`` on a thread of its own, while this one
goes on with other work (a serial kernel beside the stages' own); reading it waits for it.
"""
from __future__ import annotations

import functools
import threading

#: every accessor of derived data, in the order their modules were imported
DERIVED: list = []


def derived(make):
    """``make(scene, *params, **data)`` computed once per scene and (hashable, positional)
    ``params``, then kept; ``data``, by keyword, are what it is made from that the
    parameters name already (a mesh named by its id, say) and are no part of the key."""
    @functools.wraps(make)
    def accessor(scene, *params, **data):
        key = (accessor,) + params if params else accessor
        cache = scene.cache
        if key not in cache:
            cache[key] = make(scene, *params, **data)
        value = cache[key]
        if type(value) is _Pending:
            value.done.wait()
            # what failed on the other thread is made again here, to raise here
            cache[key] = value = (value.value if value.error is None
                                  else make(scene, *params, **data))
        return value

    accessor.make = make
    DERIVED.append(accessor)
    return accessor


class _Pending:
    """A value being made on another thread (``ahead``): ``done`` is set once ``value`` or
    ``error`` is."""

    def __init__(self):
        self.done = threading.Event()
        self.value = None
        self.error: BaseException | None = None


def ahead(scene, accessor, *params) -> None:
    """Start making ``accessor(scene, *params)`` on a thread of its own, unless it is kept
    or on its way already; the first read of it waits for it. For a value that serial
    kernels make (on that thread, or over the render's blocks, whose pool serves several
    callers at once) and a later stage reads: the thread runs beside this one's work."""
    key = (accessor,) + params if params else accessor
    cache = scene.cache
    if key in cache:
        return
    pending = cache[key] = _Pending()

    def make():
        try:
            pending.value = accessor.make(scene, *params)
        except BaseException as e:  # noqa: BLE001 - made again, and raised, where it is read
            pending.error = e
        finally:
            pending.done.set()

    threading.Thread(target=make, name="vrender-ahead", daemon=True).start()


def seed(scene, accessor, value, *params) -> None:
    """Keep ``value`` as what ``accessor(scene, *params)`` returns (a reader that computed
    it on the way)."""
    scene.cache[(accessor,) + params if params else accessor] = value


def known(scene, accessor, *params) -> bool:
    """Whether ``accessor(scene, *params)`` is kept already."""
    return ((accessor,) + params if params else accessor) in scene.cache
