"""What the fuzzing tests (tests/test_fuzz_*.py) share: the settings of a property, the
count of outcomes, and the clip-space batches of the clipping and culling properties.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import os

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import event as hypothesis_event

from vrender.renderer.model.batch import Polys

LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"


def fuzz(examples: int):
    """Settings of one property: ``examples`` by default, 50 times as many in the long
    campaign."""
    return settings(max_examples=examples * 50 if LONG else examples, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


def event(what: str) -> None:
    """Count an outcome for --hypothesis-show-statistics (also outside a property)."""
    try:
        hypothesis_event(what)
    except Exception:  # noqa: BLE001 - called from a plain test
        pass


def clip_batch(polygons):
    xyzw = np.concatenate(polygons).astype(float)
    start = np.concatenate([[0], np.cumsum([len(p) for p in polygons])]).astype(np.int64)
    return Polys(xyzw=xyzw, attr=xyzw.copy(), start=start,
                 vert=np.arange(len(xyzw), dtype=np.int64),
                 face=np.arange(len(polygons), dtype=np.int64), space="clip",
                 attr_names=("x", "y", "z", "w"))


def shoelace(p):
    x, y = p[:, 0], p[:, 1]
    return float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
