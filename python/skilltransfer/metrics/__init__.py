"""Metrics shared by every method: trajectory comparison and segmentation agreement.

Trajectories: :func:`rmse`, :func:`dtw_distance`, :func:`swept_error_area`,
:func:`distance_to_polyline`, :func:`max_deviation` (DTW and the polyline distance are C++,
``skilltransfer._core.metrics``). Segmentations: :func:`interval_iou`, :func:`boundary_errors`.

Examples
--------
>>> from skilltransfer.metrics import interval_iou
>>> interval_iou((0.0, 2.0), (1.0, 3.0))
0.3333333333333333
"""

from __future__ import annotations

from ._segments import BoundaryErrors, boundary_errors, interval_iou
from ._trajectory import (
    distance_to_polyline,
    dtw_distance,
    max_deviation,
    resample_by_time,
    rmse,
    swept_error_area,
    total_turning,
)

__all__ = [
    "BoundaryErrors",
    "boundary_errors",
    "distance_to_polyline",
    "dtw_distance",
    "interval_iou",
    "max_deviation",
    "resample_by_time",
    "rmse",
    "swept_error_area",
    "total_turning",
]
