"""Figures for result files, drawn without touching the caller's matplotlib state.

Library functions draw on a :class:`matplotlib.figure.Figure` of their own, never through
pyplot: pyplot's current figure and the process-wide backend belong to the caller, and
``matplotlib.use("Agg")`` inside a library would switch a user's interactive session or
notebook. ``Figure.savefig`` renders PNG through Agg whatever the backend is, and a figure
that is not registered with pyplot is freed with its last reference (nothing to close).
matplotlib is imported when a figure is made, not with the package.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["new_figure", "png_bytes", "image_png_bytes"]


def new_figure(**kwargs: Any) -> Figure:
    """A free-standing figure; keyword arguments go to :class:`matplotlib.figure.Figure`."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def png_bytes(fig: Figure, **savefig_kwargs: Any) -> bytes:
    """The figure as PNG bytes (keyword arguments go to ``Figure.savefig``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", **savefig_kwargs)
    return buf.getvalue()


def image_png_bytes(image: np.ndarray) -> bytes:
    """An image array, shape (h, w, 3 or 4), as PNG bytes."""
    from matplotlib.image import imsave

    buf = io.BytesIO()
    imsave(buf, np.asarray(image), format="png")
    return buf.getvalue()
