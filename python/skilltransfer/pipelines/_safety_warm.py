"""Forkserver preload of the safety campaign: the demonstration pools and the knot template.

Importing this module fills :func:`~skilltransfer.pipelines.campaign_safety._pool` for every
``pool_seed`` of the campaign's space and parses the template once, in the local executor's
forkserver; every run is a fork of it and finds both ready (they are deterministic functions of
the seed, so a run's result is the same as with a cold cache, e.g. on a Ray worker).
"""

from __future__ import annotations

from .campaign_safety import SPACE, _pool, _template

for _seed in SPACE["pool_seed"]:
    _pool(int(_seed))
_template()
