"""Scaffolded learning: the per-demonstration pipeline and its two numerical kernels.

- ``scaffolding.smooth_arm``: the event-aware least-squares spline (knots dense at events)
  against scipy's penalised smoothing spline (``make_smoothing_spline``, GCV-chosen lambda) on
  the same noisy knot recording: the same job (remove tremor), without the breakpoints.
- ``scaffolding.similarity_64``: the Umeyama similarity (eqs. 8-12) of 64-point primitives against
  scipy's Kabsch (``Rotation.align_vectors``) plus the closed-form scale.
- ``scaffolding.learn_demo``: events, smoothing, decomposition and features of one synthetic
  three-instrument knot demonstration (no reference; the rate is demonstrations per second).
"""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Benchmark

N_SIM = 1000


def _knot():
    from skilltransfer.scaffolding import detect_events, parse_template
    from skilltransfer.pipelines.knot import template_text
    from skilltransfer.synthetic import generate_knot_demonstrations

    demo = generate_knot_demonstrations(1, seed=3, non_compliant_fraction=0.0)[0]
    tpl = parse_template(template_text())
    events = detect_events(demo, tpl.events)
    return tpl, demo, events


def _smooth_setup():
    _, demo, events = _knot()
    arm = demo["left"]
    return arm, [e.time for e in events if e.arm == "left" and e.type in ("movement_cluster", "gripper_close")]


def _smooth(arg):
    from skilltransfer.scaffolding import smooth_arm

    arm, bps = arg
    return smooth_arm(arm, bps).position


def _smooth_ref(arg):
    from scipy.interpolate import make_smoothing_spline

    arm, _ = arg
    return np.column_stack([make_smoothing_spline(arm.time, arm.position[:, j])(arm.time) for j in range(3)])


def _sim_setup():
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(7)
    qs = rng.normal(0, 0.02, (N_SIM, 64, 3))
    Rs = Rotation.random(N_SIM, random_state=7).as_matrix()
    ps = 0.8 * np.einsum("nij,nkj->nki", Rs, qs) + rng.normal(0, 1e-4, qs.shape)
    return ps, qs


def _sim(arg):
    from skilltransfer.scaffolding import similarity_transform

    for p, q in zip(*arg):
        similarity_transform(p, q)


def _sim_ref(arg):
    from scipy.spatial.transform import Rotation

    for p, q in zip(*arg):
        pc, qc = p - p.mean(0), q - q.mean(0)
        R = Rotation.align_vectors(pc, qc)[0].as_matrix()
        f = np.sum(pc * (qc @ R.T)) / np.sum(qc * qc)
        p.mean(0) - f * R @ q.mean(0)


def _learn(arg):
    from skilltransfer.scaffolding import process_demonstration

    tpl, demo, _ = arg
    out = process_demonstration(tpl, demo)
    assert out.accepted, out.reason


BENCHMARKS = [
    Benchmark("scaffolding.smooth_arm", _smooth, reference=_smooth_ref, setup=_smooth_setup, work=1,
              unit="arm", reference_name="scipy make_smoothing_spline (GCV)"),
    Benchmark("scaffolding.similarity_64", _sim, reference=_sim_ref, setup=_sim_setup, work=N_SIM,
              unit="fits", reference_name="scipy align_vectors + scale"),
    Benchmark("scaffolding.learn_demo", _learn, setup=_knot, work=1, unit="demos"),
]
