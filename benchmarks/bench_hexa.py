"""HEXA forward kinematics: C++ Newton-Raphson with warm start (eqs. 1-2) against
scipy.optimize.root (MINPACK hybr) on the same closure equations, both warm-started from the
previous pose of the same 50 Hz trajectory."""

from __future__ import annotations

import numpy as np

from benchmarks._harness import Benchmark

N = 500  # 10 s of a 50 Hz trajectory


def _setup():
    from skilltransfer.kinematics import Hexa
    from skilltransfer.kinematics.hexa import pose_from_xyz_rpy

    hexa = Hexa()
    t = np.arange(N) / 50.0
    home = hexa.home[:3, 3]
    poses = np.array([
        pose_from_xyz_rpy(np.r_[home + 0.03 * np.array([np.cos(s), np.sin(s), 0.3 * np.sin(2 * s)]),
                                0.05 * np.sin(1.3 * s), 0.04 * np.cos(0.7 * s), 0.15 * np.sin(5 * s)])
        for s in t])
    return hexa, hexa.inverse_batch(poses), poses


def _cpp(arg):
    hexa, theta, poses = arg
    out, _ = hexa.forward_batch(theta, seed=poses[0])
    return out


def _scipy(arg):
    from skilltransfer.kinematics.hexa import forward_scipy

    hexa, theta, poses = arg
    g = hexa.geometry
    prev = poses[0]
    out = np.empty((len(theta), 4, 4))
    for j, th in enumerate(theta):
        prev = out[j] = forward_scipy(g, th, prev)
    return out


BENCHMARKS = [
    Benchmark("hexa.forward_warm_start", _cpp, reference=_scipy, setup=_setup, work=N,
              unit="solves", target="ratio >= 50", reference_name="scipy.optimize.root (hybr)"),
]
