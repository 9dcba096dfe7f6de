"""The built-in ``promp`` primitive: :class:`skilltransfer.primitives.ProMP` as a plugin."""

from __future__ import annotations

from skilltransfer.plugins.primitive import Primitive
from skilltransfer.primitives import ProMP


class ProMPPrimitive(ProMP, Primitive):
    """Probabilistic movement primitive (Paraschos et al. 2013); see :class:`~skilltransfer.primitives.ProMP`.

    Parameters
    ----------
    n_dims : int
    n_basis : int
        Normalised Gaussian basis functions per dimension (default 10).
    overlap : float
        Basis width (default 0.7).
    ridge : float
        Ridge coefficient of the weight regression.
    cov_reg : float
        Diagonal regulariser of the weight covariance.
    """

    name = "promp"
