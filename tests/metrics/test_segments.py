"""Segmentation agreement metrics against hand-computed values."""

import pytest

from skilltransfer.errors import InvalidInputError
from skilltransfer.metrics import boundary_errors, interval_iou, max_deviation


@pytest.mark.parametrize(
    ("a", "b", "iou"),
    [
        ((0.0, 2.0), (1.0, 3.0), 1.0 / 3.0),  # overlap 1 of a union 3
        ((0.0, 1.0), (2.0, 3.0), 0.0),  # disjoint
        ((0.0, 4.0), (1.0, 2.0), 0.25),  # nested
        ((1.0, 2.0), (1.0, 2.0), 1.0),
        ((1.0, 1.0), (1.0, 1.0), 1.0),  # two instants at the same time
    ],
)
def test_interval_iou(a, b, iou):
    assert interval_iou(a, b) == pytest.approx(iou, abs=1e-15)
    assert interval_iou(b, a) == pytest.approx(iou, abs=1e-15)


def test_boundary_errors_and_bad_intervals():
    e = boundary_errors((1.5, 4.0), (1.0, 5.0))
    assert (e.start_s, e.end_s, e.mean_s) == (0.5, 1.0, 0.75)
    with pytest.raises(InvalidInputError, match="start <= end"):
        interval_iou((2.0, 1.0), (0.0, 1.0))


def test_max_deviation_of_points_off_a_line():
    assert max_deviation([[0.5, 0.2], [0.7, -0.4]], [[0.0, 0.0], [1.0, 0.0]]) == pytest.approx(0.4)
