"""What is computed from a scene once and kept with it: ``@derived`` accessors.

A scene is immutable, so what a render computes from it (its bounds, its faces' normals, its
shading mesh, its BSP tree...) is kept in ``Scene.cache`` for the next render of it. Each
such value has one accessor, a function of the scene (and of hashable parameters) decorated
with ``@derived``: the accessor itself is the key it is kept under, so a value is named by the
function that makes it, in the module that knows how, and ``DERIVED`` lists them all.
"""
from __future__ import annotations

import functools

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
        return cache[key]

    DERIVED.append(accessor)
    return accessor


def seed(scene, accessor, value, *params) -> None:
    """Keep ``value`` as what ``accessor(scene, *params)`` returns (a reader that computed
    it on the way)."""
    scene.cache[(accessor,) + params if params else accessor] = value


def known(scene, accessor, *params) -> bool:
    """Whether ``accessor(scene, *params)`` is kept already."""
    return ((accessor,) + params if params else accessor) in scene.cache
