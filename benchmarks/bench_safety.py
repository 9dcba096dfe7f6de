"""Per-tick clearance cost with triangle-mesh zones (python-fcl runtime path).

* ``safety.mesh_clearance_tick``: one 150 Hz control tick = four instruments (shaft + jaw
  capsules) against ten forbidden zones that are triangle meshes of 1,280 triangles each
  (tessellated tissue ellipsoids, BVH models), plus the six instrument pairs, through
  ``ClearanceMonitor`` with meshes (python-fcl, one broad-phase call per tick, exact distances
  for the pairs within ``exact_within_m`` = 1 cm). Reference, timed in the same run: the same
  queries pair by pair (``backend="fcl_pairwise"``: 80 capsule-mesh and 24 capsule-capsule
  python-fcl distance calls per tick). Target: < 1 ms per tick (15 % of a 150 Hz tick).

Two pose sets, each shaft through its trocar: ``safety.mesh_clearance_tick`` uses random tips
in the tip box kept only when every instrument keeps every margin and touches no other one (the
ticks of a safe operation: what the monitor sees while the filter does its job);
``safety.mesh_clearance_tick_any_pose`` uses every random tip (as ``bench_sim.zone_check_tick``
does), so many ticks have instruments inside zones, where the contact-depth queries are dearer.

One run of the safety campaign (``skilltransfer campaign safety``, run 0 of seed 0: learn,
instantiate with OMPL, execute 1,741 ticks at 150 Hz with the safety filter on four arms):

* ``safety.campaign_run``: the whole run (``safety_run``), wall time. Target of issue 14's
  follow-up: <= 0.6 s CPU (medians of 20 campaign runs are in docs/safety.md);
* ``safety.campaign_run_clearance``: the execution monitor's queries of that run (every 5th
  tick, 300 of them, recorded while it ran: 4 instruments against the mock-up's primitives and the run's
  extra zones, meshes among them) through the default monitor (``"mixed"``: C++ primitives and
  pairs, bounding-sphere lower bounds, python-fcl only for mesh pairs below the 1 cm cutoff)
  against the exhaustive python-fcl query of every pair (``"fcl_pairwise"``).
"""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Benchmark

TICKS = 40
TICKS_RUN = 300  # recorded execution ticks replayed (every 5th of the run's first 1,500)
ARMS = ("left", "right", "assistant", "endoscope")

#: (name, centre [m], semi-axes [m], margin [m]) of the ten mesh zones.
MESH_TISSUE = (
    ("organ", (0.0, 0.0, 0.04), (0.06, 0.05, 0.04), 0.002),
    ("lung_left", (-0.16, 0.0, 0.06), (0.04, 0.07, 0.05), 0.003),
    ("lung_right", (0.16, 0.0, 0.06), (0.04, 0.07, 0.05), 0.003),
    ("vessel", (0.0, 0.075, 0.03), (0.07, 0.01, 0.01), 0.003),
    ("flap", (0.0, 0.03, 0.11), (0.012, 0.012, 0.012), 0.003),
    ("fat_pad_left", (-0.07, 0.06, 0.03), (0.02, 0.015, 0.01), 0.003),
    ("fat_pad_right", (0.07, 0.06, 0.03), (0.02, 0.015, 0.01), 0.003),
    ("nerve", (0.0, -0.07, 0.03), (0.05, 0.004, 0.004), 0.004),
    ("pericardium", (0.0, 0.0, 0.02), (0.075, 0.065, 0.03), 0.002),
    ("tumour", (0.03, -0.02, 0.10), (0.008, 0.008, 0.008), 0.003),
)


def mesh_zones():
    from skilltransfer.sim import ForbiddenZone
    from skilltransfer.sim._mesh import ellipsoid_mesh

    return [ForbiddenZone(n, "mesh", c, (0, 0, 0), m, mesh=ellipsoid_mesh(e, 3)) for n, c, e, m in MESH_TISSUE]


def _setup(safe_only: bool):
    def setup():
        from skilltransfer.sim import TROCAR_POINTS, WORKSPACE_BOX, ClearanceMonitor

        rng = np.random.default_rng(7)
        f = np.array([TROCAR_POINTS[a] for a in ARMS])
        zones = mesh_zones()
        broad, pairwise = ClearanceMonitor(zones), ClearanceMonitor(zones, backend="fcl_pairwise")
        assert broad.backend == "mixed" and all(z.mesh.n_triangles == 1280 for z in zones)
        tips, dirs = [], []
        while len(tips) < TICKS:
            t = rng.uniform(WORKSPACE_BOX[0], WORKSPACE_BOX[1], size=(4, 3))
            d = t - f
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            if safe_only:
                c = broad(t, d)
                if np.any(c.zone < broad.margins) or np.any(c.pair < 0):
                    continue
            tips.append(t)
            dirs.append(d)
        return broad, pairwise, np.array(tips), np.array(dirs)
    return setup


def _over_ticks(which: int):
    """Run monitor ``which`` (0: broad phase, 1: pair by pair) over the prepared ticks."""
    def run(arg):
        mon, tips, dirs = arg[which], arg[2], arg[3]
        for i in range(TICKS):
            mon(tips[i], dirs[i])
    return run


_broad, _pairwise = _over_ticks(0), _over_ticks(1)


BENCHMARKS = [
    Benchmark("safety.mesh_clearance_tick", _broad, reference=_pairwise, setup=_setup(True), work=TICKS,
              unit="ticks", target="< 1 ms/tick (> 1e3 ticks/s)",
              reference_name="python-fcl pair by pair"),
    Benchmark("safety.mesh_clearance_tick_any_pose", _broad, reference=_pairwise, setup=_setup(False),
              work=TICKS, unit="ticks", target="(no target: includes penetrating poses)",
              reference_name="python-fcl pair by pair"),
]


def _campaign_params():
    from skilltransfer.pipelines.campaign_safety import safety_campaign

    r = safety_campaign(1).runs[0]
    return dict(r.params), r.seed


def _campaign_run_setup():
    from skilltransfer.pipelines import campaign_safety as cs

    params, seed = _campaign_params()
    cs._pool(int(params["pool_seed"]))
    cs._template()
    return params, seed


def _campaign_run(arg):
    from skilltransfer.pipelines.campaign_safety import safety_run

    out = safety_run(*arg)
    assert out["outcome"] == "executed" and out["zone_penetrations"] == 0


def _recorded_ticks_setup():
    """Run the campaign run once, recording what the execution monitor was asked."""
    import skilltransfer.sim._execute as ex
    from skilltransfer.pipelines.campaign_safety import safety_run
    from skilltransfer.sim import ClearanceMonitor

    seen: list = []

    class Recording(ClearanceMonitor):
        def __call__(self, tips, directions):
            if not seen or seen[-1][0] is not self:
                seen.append((self, []))
            seen[-1][1].append((np.array(tips), np.array(directions)))
            return super().__call__(tips, directions)

    ex.ClearanceMonitor = Recording
    try:
        safety_run(*_campaign_params())
    finally:
        ex.ClearanceMonitor = ClearanceMonitor
    mon, ticks = seen[-1]
    ticks = ticks[::5][:TICKS_RUN]
    assert len(ticks) == TICKS_RUN
    assert mon.backend == "mixed" and any(z.is_mesh for z in mon.zones)
    return (ClearanceMonitor(mon.zones), ClearanceMonitor(mon.zones, backend="fcl_pairwise"),
            np.array([t for t, _ in ticks]), np.array([d for _, d in ticks]))


def _replay(which: int):
    def run(arg):
        mon, tips, dirs = arg[which], arg[2], arg[3]
        for i in range(tips.shape[0]):
            mon(tips[i], dirs[i])
    return run


BENCHMARKS += [
    Benchmark("safety.campaign_run", _campaign_run, setup=_campaign_run_setup, work=1, unit="runs",
              target="<= 0.6 s CPU per run (goal)"),
    Benchmark("safety.campaign_run_clearance", _replay(0), reference=_replay(1), setup=_recorded_ticks_setup,
              work=TICKS_RUN, unit="ticks", target="(culled vs exhaustive, one campaign run)",
              reference_name="python-fcl every pair"),
]
