"""Plugin kinds, their contracts and the registry that finds them through entry points.

Three kinds, one entry-point group each:

========================  ============================  =====================
kind                      entry-point group             base class
========================  ============================  =====================
``tasklets``              ``skilltransfer.tasklets``    :class:`Tasklet`
``segmenters``            ``skilltransfer.segmenters``  :class:`Segmenter`
``guidance``              ``skilltransfer.guidance``    :class:`GuidanceLaw`
========================  ============================  =====================

The built-in plugins (``skilltransfer_std``) register through the same groups as any
third party's package.
"""

from __future__ import annotations

from .base import GuidanceLaw, Segment, Segmenter, Tasklet
from .tasklet import Conditions, FeatureOutlier, ViaPoint
from .registry import KINDS, PluginFailure, Registry, get, get_registry, names

__all__ = [
    "Conditions",
    "FeatureOutlier",
    "ViaPoint",
    "KINDS",
    "GuidanceLaw",
    "PluginFailure",
    "Registry",
    "Segment",
    "Segmenter",
    "Tasklet",
    "get",
    "get_registry",
    "names",
]
