"""trinav._validate: the quick paths of the shared checks decide as the full checks do."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import trinav as tn
from trinav._validate import float_array, point

ENTRIES = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from(
    [1.7e308, -1.7e308, 0.0]
)


@settings(max_examples=400, deadline=None)
@given(
    a=hnp.arrays(
        np.float64, hnp.array_shapes(min_dims=1, max_dims=2, max_side=40), elements=ENTRIES
    )
)
def test_float_arrays_pass_exactly_when_every_entry_is_finite(a):
    """Sums that overflow (finite entries near the float limit) still pass; one inf or nan
    anywhere is refused, naming the argument."""
    shape = (None,) * a.ndim
    if np.isfinite(a).all():
        out = float_array("thing", a, shape)
        assert out is a
        exact = (None, a.shape[1]) if a.ndim == 2 else a.shape
        assert float_array("thing", a, exact) is a
    else:
        with pytest.raises(tn.InvalidInputError, match="thing"):
            float_array("thing", a, shape)


@given(a=hnp.arrays(np.float64, (6, 2), elements=st.floats(-1e3, 1e3)))
def test_float_arrays_of_another_form_are_converted_or_refused(a):
    assert float_array("p", a.T, (2, 6)).flags.c_contiguous
    np.testing.assert_array_equal(
        float_array("p", a.astype(np.float32), (None, 2)), a.astype(np.float32)
    )
    for bad in ((6, 3), (None, 3), (6,), (5, 2)):
        with pytest.raises(tn.InvalidInputError, match="p must have shape"):
            float_array("p", a, bad)


def test_points_take_python_and_numpy_floats():
    x, y = point("goal", (np.float64(1.5), 2.5))
    assert (x, y) == (1.5, 2.5) and type(x) is float and type(y) is float
    for bad in ((np.float64(math.nan), 0.0), (0.0, math.inf), (np.float64(-math.inf), 1.0)):
        with pytest.raises(tn.InvalidInputError, match="goal"):
            point("goal", bad)


def test_the_quick_path_neither_warns_nor_raises_under_strict_float_errors():
    big = np.full(20, 1.7e308)
    small = np.full(4, 1.7e308)
    with np.errstate(all="raise"):
        assert float_array("a", big, (None,)) is big
        assert float_array("a", small, (None,)) is small
        with pytest.raises(tn.InvalidInputError, match="a must be finite"):
            float_array("a", np.array([np.inf, -np.inf]), (None,))
