"""``larger`` and ``smaller`` are numba's ``max`` and ``min`` of numbers, to the bit and to
the type, and compile nothing of their own; ``bits_of`` is a float's bit pattern."""
import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import naive
from kernel_code import compiled, kernels_reading
from vrender.renderer.kernels.scalars import bits_of, larger, smaller

SETTINGS = settings(max_examples=naive.examples(200), deadline=None)


@numba.njit
def _ours(a, b, c):
    return larger(a, b), smaller(a, b), larger(a, b, c), smaller(a, b, c), larger(0, a)


@numba.njit
def _numbas(a, b, c):
    return max(a, b), min(a, b), max(a, b, c), min(a, b, c), max(0, a)


SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1.0, -1.0, 5e-324]
floats = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, width=64))
TYPES = {  # the argument types kernels pass, and a mixed few
    "f8": (floats, np.float64),
    "f4": (st.floats(width=32, allow_nan=True), np.float32),
    "i8": (st.integers(-2**63, 2**63 - 1), np.int64),
    "u8": (st.integers(0, 2**64 - 1), np.uint64),
    "i4": (st.integers(-2**31, 2**31 - 1), np.int32),
    "b": (st.booleans(), np.bool_),
}
COMBOS = ["f8 f8 f8", "i8 i8 i8", "i8 f8 i4", "f4 f8 f4", "u8 i8 u8", "b i8 f8", "i4 i4 i8"]


def _same(x, y) -> bool:
    """The same value of the same type, NaN equal to NaN and -0.0 apart from 0.0."""
    return type(x) is type(y) and (repr(x) == repr(y))


@pytest.mark.parametrize("combo", COMBOS)
@SETTINGS
@given(data=st.data())
def test_larger_and_smaller_are_numbas_max_and_min(combo, data):
    values = [t(data.draw(s)) for s, t in (TYPES[k] for k in combo.split())]
    ours, numbas = _ours(*values), _numbas(*values)
    assert all(_same(x, y) for x, y in zip(ours, numbas)), (values, ours, numbas)


def test_a_tie_or_a_nan_keeps_the_earlier_argument_as_python_does():
    @numba.njit
    def pick(a, b):
        return larger(a, b), smaller(a, b)

    for a, b in [(0.0, -0.0), (-0.0, 0.0), (math.nan, 1.0), (1.0, math.nan)]:
        assert [repr(v) for v in pick(a, b)] == [repr(max(a, b)), repr(min(a, b))]


def test_a_kernel_calling_them_compiles_no_function_for_them():
    @numba.njit
    def clamp(x, lo, hi):
        return smaller(larger(x, lo), hi)

    @numba.njit
    def clamp_builtin(x, lo, hi):
        return min(max(x, lo), hi)

    with compiled() as seen:
        assert clamp(np.int16(7), np.uint8(1), 3.5) == 3.5
    assert seen == ["test_a_kernel_calling_them_compiles_no_function_for_them.<locals>.clamp"]
    with compiled() as seen:
        clamp_builtin(np.int16(7), np.uint8(1), 3.5)
    assert len(seen) > 1  # the control: numba's own compile a function per argument types


@numba.njit
def _bits(x):
    return bits_of(x)


@SETTINGS
@given(x=floats)
def test_bits_of_is_the_float64s_bit_pattern(x):
    assert _bits(x) == np.float64(x).view(np.uint64)
    assert _bits.nopython_signatures[0].return_type == numba.types.uint64


def test_no_kernel_calls_numbas_max_or_min():
    n_kernels, calling = kernels_reading({"max", "min"}, ("LOAD_GLOBAL",))
    assert n_kernels > 200 and calling == []
