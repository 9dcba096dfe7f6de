"""skilltransfer: teach robots manipulation skills from human demonstrations.

The C++ core (``skilltransfer._core``) holds the numerics that must be fast; the Python
package holds the framework: demonstrations (arms with pose, force, gripper, joint and actuation
streams; label tracks; named frames), plugins (one abstract base class per kind), loaders and the
command line.
"""

from __future__ import annotations

from . import errors
from ._version import __version__
from .demonstration import ArmRecording, Demonstration, JointStream
from .labels import Interval, LabelTrack

__all__ = [
    "__version__",
    "errors",
    "ArmRecording",
    "Demonstration",
    "Interval",
    "JointStream",
    "LabelTrack",
]
