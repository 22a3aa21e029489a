"""The sorting steps of the kernels give numpy's results."""
import numba
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from kernel_code import kernels_reading
from vrender.renderer.kernels.sort import heap_sort, median

SETTINGS = settings(max_examples=naive.examples(100), deadline=None)


@numba.njit
def _median(values):
    return median(values)


@SETTINGS
@given(a=arrays(np.int32, st.integers(0, 80), elements=st.integers(-50, 50)),
       cut=st.tuples(st.integers(0, 80), st.integers(0, 80)))
def test_a_run_sorted_in_place_is_numpys_sort_of_it_and_the_rest_is_untouched(a, cut):
    s, e = sorted(min(c, len(a)) for c in cut)
    got = a.copy()
    heap_sort(got, s, e)
    want = a.copy()
    want[s:e] = np.sort(a[s:e])
    assert np.array_equal(got, want)


@SETTINGS
@given(a=arrays(np.float64, st.integers(1, 60),
                elements=st.floats(-1e300, 1e300, allow_nan=False) | st.sampled_from(
                    [0.0, -0.0, 1.0, 1.0, np.inf, -np.inf])))
def test_the_median_is_numpys_to_the_bit(a):
    got, want = _median(a), np.median(a)
    assert got == want or (np.isnan(got) and np.isnan(want)), (got, want)


def test_the_median_of_nothing_is_nan_and_the_input_is_left_as_it_was():
    assert np.isnan(_median(np.zeros(0)))
    a = np.array([3.0, 1.0, 2.0])
    assert _median(a) == 2.0 and a.tolist() == [3.0, 1.0, 2.0]


def test_no_kernel_sorts_searches_or_reduces_an_array_with_numbas_functions():
    """Each compiles a few functions of numba's per element type in every process.
    ``np.argsort`` stays: it orders equal keys as numba's quicksort does, and the
    depth-sort's list of polygons and the edges' pieces are in that order."""
    numbas = {"sort", "median", "searchsorted", "partition", "percentile", "max", "min"}
    n_kernels, calling = kernels_reading(numbas, ("LOAD_ATTR", "LOAD_METHOD"))
    assert n_kernels > 200 and calling == []
