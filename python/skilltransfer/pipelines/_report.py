"""What the main jobs' ``report.json`` files share: JSON-ready values and the collision summary."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["collision_summary", "jsonable"]


def collision_summary(sim_report: Any) -> dict[str, Any]:
    """Collision counts and the closest instrument pair of a :func:`execute_trajectory` report.

    ``total``/``instrument_contacts``/``zone_penetrations``: ticks with contact (issue 5 asks for
    zero); ``min_instrument_clearance_m``: smallest shaft-shaft/shaft-jaw clearance of any pair
    (jaw-to-jaw contact at thread handovers is allowed and not counted).
    """
    if not isinstance(sim_report, Mapping):
        return {"total": None}
    col = sim_report.get("collisions", {})
    col = col if isinstance(col, Mapping) else {"total": col}
    pairs = sim_report.get("instrument_pairs", {}) or {}
    out: dict[str, Any] = {k: col.get(k) for k in ("total", "instrument_contacts", "zone_penetrations")}
    if pairs:
        name = min(pairs, key=lambda k: pairs[k])
        out["min_instrument_clearance_m"] = float(pairs[name])
        out["closest_pair"] = name
    return out


def jsonable(v: Any, max_len: int = 64) -> Any:
    """``v`` with numpy values as JSON types, floats rounded to 1e-9 and arrays longer than
    ``max_len`` summarised by their shape, minimum and maximum (reports stay readable)."""
    if isinstance(v, np.ndarray):
        if v.size > max_len:
            return {"shape": list(v.shape), "min": float(v.min()), "max": float(v.max())}
        return np.round(v, 9).tolist()
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, float):
        return round(v, 9)
    if isinstance(v, Mapping):
        return {str(k): jsonable(x, max_len) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x, max_len) for x in v]
    return v
