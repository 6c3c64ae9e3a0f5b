"""walker.validation: validators convert, check and return, or raise ValueError naming the parameter."""

import numpy as np
import pytest

from walker.validation import (as_float_array, check_bool, check_finite, check_int, check_range, check_shape,
                               check_transform, check_vector3)


def test_check_range_names_the_parameter_range_and_unit():
    assert check_range("1.5", 0, 2, "speed") == 1.5
    with pytest.raises(ValueError, match=r"^speed must be in \(0, 2\] m/s, got 4.2$"):
        check_range(4.2, 0, 2, "speed", unit="m/s", lo_open=True)
    with pytest.raises(ValueError, match=r"speed must be in \[0, 2\]"):
        check_range(np.nan, 0, 2, "speed")
    with pytest.raises(ValueError, match="speed must be a number, got 'fast'"):
        check_range("fast", 0, 2, "speed")
    with pytest.raises(ValueError, match=r"\[0, 2\)"):
        check_range(2.0, 0, 2, "x", hi_open=True)


def test_check_int_refuses_bools_and_floats():
    assert check_int(np.int64(3), 1, "steps") == 3
    for bad in (True, 2.0, "3"):
        with pytest.raises(ValueError, match="steps must be an integer, got"):
            check_int(bad, 1, "steps")
    with pytest.raises(ValueError, match=r"steps must be an integer in \[1, 5\], got 6"):
        check_int(6, 1, "steps", hi=5)
    with pytest.raises(ValueError, match="steps must be an integer >= 1, got 0"):
        check_int(0, 1, "steps")


def test_shapes_and_finiteness():
    assert check_shape([[1, 2, 3]], (3,), "p").dtype == np.float64
    with pytest.raises(ValueError, match=r"p must have shape \(\.\.\., 3\), got \(2,\)"):
        check_shape([1, 2], (3,), "p")
    with pytest.raises(ValueError, match="p must be finite"):
        check_shape([1, np.inf, 3], (3,), "p")
    assert np.isnan(check_shape([1, np.nan, 3], (3,), "p", finite=False)[1])
    with pytest.raises(ValueError, match="must be a numeric array, got dict"):
        as_float_array({}, "q")
    with pytest.raises(ValueError, match="q must be finite"):
        check_finite(np.array([np.nan]), "q")
    v = np.array([1.0, 2.0, 3.0])
    out = check_vector3(v, "eye")
    assert out is not v and np.array_equal(out, v)
    with pytest.raises(ValueError, match=r"eye must have shape \(3,\), got \(1, 3\)"):
        check_vector3([[1, 2, 3]], "eye")


def test_check_transform_wants_rigid_motions():
    T = np.eye(4)
    T[:3, 3] = (1, 2, 3)
    np.testing.assert_array_equal(check_transform(T), T)
    scaled, mirrored, bottom = T.copy(), T.copy(), T.copy()
    scaled[0, 0] = 2.0
    mirrored[0, 0] = -1.0
    bottom[3, 0] = 0.5
    with pytest.raises(ValueError, match="not orthonormal"):
        check_transform(scaled)
    with pytest.raises(ValueError, match="a reflection"):
        check_transform(mirrored)
    with pytest.raises(ValueError, match=r"last row must be \[0, 0, 0, 1\]"):
        check_transform(bottom)


@pytest.mark.parametrize("bad", [[1.0, 2.0 + 1e-3j], np.zeros(3, dtype=complex), np.complex128(1.0),
                                 np.array([1.0, np.complex64(1)], dtype=object), 1j])
def test_complex_arrays_are_refused_not_truncated(bad):
    """NumPy casts complex to float by dropping the imaginary part with only a ComplexWarning."""
    with pytest.raises(ValueError, match=r"^q must be real \(not complex\), got complex values$"):
        as_float_array(bad, "q")
    with pytest.raises(ValueError, match=r"^q must be real"):
        check_shape(bad, (), "q")


def test_none_is_not_an_array():
    with pytest.raises(ValueError, match="^q must be a numeric array, got None$"):
        as_float_array(None, "q")


@pytest.mark.parametrize("bad", [np.complex128(1.0), 1 + 0j, np.array(1.5 + 0j), True, np.bool_(False)])
def test_check_range_wants_a_real_number_not_a_complex_or_a_bool(bad):
    with pytest.raises(ValueError, match="^speed must be a real number, got"):
        check_range(bad, 0, 2, "speed")


def test_check_bool_takes_only_booleans():
    assert check_bool(True, "damped") is True and check_bool(np.bool_(False), "damped") is False
    for bad in ("False", "True", 0, 1, None, 1.0):
        with pytest.raises(ValueError, match="^damped must be True or False, got "):
            check_bool(bad, "damped")


def test_available_memory_is_a_byte_count_or_unknown():
    from walker.validation import available_memory

    free = available_memory()
    assert free is None or (isinstance(free, int) and free >= 0)
