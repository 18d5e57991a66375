"""The one relative-error helper: its definition on hand-computed cases."""
import math

import pytest

from generator.verification.numerics import relative_error


def test_relative_error_definition():
    assert relative_error([3.0, 4.0], [0.0, 0.0]) == pytest.approx(5.0)              # floor 1: absolute
    assert relative_error([3.0, 4.0], [6.0, 8.0]) == pytest.approx(0.5)              # ||(-3, -4)|| / 10
    assert relative_error([1.0, 5.0], [2.0, 8.0], norm=math.inf) == pytest.approx(3 / 8)
    assert relative_error([1e-3], [2e-3], floor=0.0) == pytest.approx(0.5)
    assert relative_error([0.0], [0.0], floor=0.0) == 0.0
    assert relative_error([1.0], [0.0], floor=0.0) == math.inf
    assert relative_error([math.nan], [1.0]) == math.inf
    with pytest.raises(ValueError, match="shape"):
        relative_error([1.0, 2.0], [1.0])
