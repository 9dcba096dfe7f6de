"""The two user-study tasks of the CHMM paper in the two-arm scene, and their demonstrations.

Needle passing (Section III-C1, Fig. 7), five primitive movements: 1) left instrument (holding
the needle) toward the hole in the card, 2) right instrument to grab the needle through the
hole, 3) right instrument above the card, 4) left instrument above the card to grab the
needle, 5) pull the needle to the left. Peg transfer (Section II-E): four primitive movements,
the first two by the left instrument (down to the triangle, pull it off the peg), the last two
by the right (meet and take it, bring it down onto the right peg).

Geometry is in the scene's world frame (z up, metres; :data:`skilltransfer.sim.WORKSPACE_BOX`);
every waypoint is reachable through the scene trocars (checked by a test). Each primitive is a
"simple line or arc" (Section II-A): a quadratic Bezier curve through a lifted midpoint, timed
by a minimum-jerk law, with a brief pause between movements so that velocity segmentation
finds them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..demonstration import ArmRecording, Demonstration
from ..timing import minimum_jerk

__all__ = ["GOAL_TOLERANCE_M", "StudyTask", "PrimitiveSpec", "STUDY_TASKS", "demonstrate", "bezier"]

#: How close to its goal a primitive must end to be done (the needle through the hole, the
#: triangle on the peg) [m]: the simulated operators correct until they are this close, and a
#: demonstration -- a successful execution -- ends this close too.
GOAL_TOLERANCE_M = 0.001


@dataclass(frozen=True)
class PrimitiveSpec:
    arm: str
    goal: tuple[float, float, float]
    lift_m: float  # arc height of the midpoint above the chord [m]
    duration_s: float


@dataclass(frozen=True)
class StudyTask:
    name: str
    start: dict  # arm -> start position
    primitives: tuple[PrimitiveSpec, ...]


STUDY_TASKS: dict[str, StudyTask] = {
    "needle_passing": StudyTask(
        "needle_passing",
        {"left": (-0.045, 0.010, 0.125), "right": (0.045, 0.010, 0.125)},
        (
            PrimitiveSpec("left", (-0.008, 0.000, 0.110), 0.006, 1.6),
            PrimitiveSpec("right", (0.006, 0.000, 0.108), 0.008, 1.6),
            PrimitiveSpec("right", (0.030, -0.010, 0.140), 0.006, 1.4),
            PrimitiveSpec("left", (0.018, -0.008, 0.142), 0.010, 1.8),
            PrimitiveSpec("left", (-0.050, 0.015, 0.130), 0.008, 1.8),
        ),
    ),
    "peg_transfer": StudyTask(
        "peg_transfer",
        {"left": (-0.040, -0.020, 0.140), "right": (0.040, -0.020, 0.140)},
        (
            PrimitiveSpec("left", (-0.030, 0.020, 0.100), 0.004, 1.5),
            PrimitiveSpec("left", (-0.025, 0.020, 0.135), 0.003, 1.2),
            PrimitiveSpec("right", (-0.002, 0.015, 0.130), 0.008, 1.6),
            PrimitiveSpec("right", (0.035, 0.030, 0.098), 0.010, 1.7),
        ),
    ),
}


def bezier(a: np.ndarray, b: np.ndarray, lift_m: float, s: np.ndarray) -> np.ndarray:
    """Quadratic Bezier from a to b whose control point is lifted ``lift_m`` in +z, at s in [0, 1]."""
    c = 0.5 * (a + b) + np.array([0.0, 0.0, 2.0 * lift_m])
    s = np.asarray(s, dtype=float)[:, None]
    return (1 - s) ** 2 * a + 2 * (1 - s) * s * c + s ** 2 * b


def _in_ball(rng: np.random.Generator, radius: float) -> np.ndarray:
    """A point uniformly distributed in the ball of ``radius`` about the origin."""
    d = rng.normal(size=3)
    return radius * rng.uniform() ** (1.0 / 3.0) * d / np.linalg.norm(d)


def demonstrate(task: StudyTask, rate_hz: float = 20.0, *, rng: np.random.Generator,
                noise_m: float = 0.0025, pause_s: float = 0.5,
                goal_tolerance_m: float = GOAL_TOLERANCE_M) -> Demonstration:
    """One demonstration of ``task``: every primitive in turn, the idle arm still.

    The demonstrator starts ``noise_m`` (per axis) from the task's start and follows its paths
    with a random arc height and duration (+-15 %), at the paper's 20 Hz. Each primitive ends
    at a point drawn uniformly within ``goal_tolerance_m`` of its goal: a demonstration is a
    successful execution (the expert's needle goes through the hole), so it ends where the task
    accepts the movement as done -- the same tolerance the simulated operators correct to.
    Before, the ends scattered by ``noise_m`` per axis (4 mm in 3-D), i.e. the demonstrations
    "finished" primitives that an operator would still have had to correct.
    """
    pos = {arm: np.array(p, float) + rng.normal(0.0, noise_m, 3) for arm, p in task.start.items()}
    track: dict[str, list[np.ndarray]] = {arm: [p.copy()] for arm, p in pos.items()}
    dt = 1.0 / rate_hz

    def hold(seconds: float) -> None:
        for _ in range(int(round(seconds * rate_hz))):
            for arm in track:
                track[arm].append(pos[arm].copy())

    hold(pause_s)
    for prim in task.primitives:
        goal = np.array(prim.goal) + _in_ball(rng, goal_tolerance_m)
        dur = prim.duration_s * rng.uniform(0.85, 1.15)
        n = max(int(round(dur * rate_hz)), 4)
        s = minimum_jerk(np.arange(1, n + 1) * dt / (n * dt))
        lift = prim.lift_m + rng.normal(0.0, 0.5 * noise_m)
        path = bezier(pos[prim.arm], goal, lift, s)
        for k in range(n):
            for arm in track:
                track[arm].append(path[k].copy() if arm == prim.arm else pos[arm].copy())
        pos[prim.arm] = path[-1].copy()
        hold(pause_s)
    n = len(track["left"])
    t = np.arange(n) * dt
    arms = {arm: ArmRecording(name=arm, time=t, position=np.asarray(v)) for arm, v in track.items()}
    return Demonstration(arms, {"source": "guidance_study", "task": task.name})
