"""Simulated operators for the guidance user study (CHMM paper, Sections III-C and IV).

An operator holds the two haptic handles. Each hand is a mass-spring-damper whose spring
pulls toward the point the operator intends (their "muscle" impedance), disturbed by
physiological tremor (a sinusoidal force near 9 Hz) and slow motor wander (an
Ornstein-Uhlenbeck force); the guidance force is added to the hand. The intended path of
each primitive movement is the task's path seen through the operator's eyes: with a constant
bias and a depth-perception error along the camera's viewing direction (a monocular monitor,
Section III-B), at the operator's own speed. At the end of a movement the operator corrects
what they can see -- the error across the viewing direction -- in a Fitts-like time that grows
with the log of that error. The error along the viewing direction cannot be seen on the
monocular monitor (Section III-B: "compromised depth perception makes the task somewhat
challenging"), but the primitive is not done while it lasts -- the needle misses the hole, the
triangle misses the peg -- so the operator then probes along the line of sight until the
instrument gets there, in a Fitts-like time with twice the seen correction's time per bit (no
visual feedback), and pauses briefly before the next movement. (Without this step a depth
error cost nothing: an unguided operator "finished" a primitive millimetres off the hole.)

The hand dynamics are integrated at ``rate_hz`` with semi-implicit Euler; the recognizer and
guidance law are called once per tick, exactly as in the haptic loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim import ENDOSCOPE_TIP, WORKSPACE_BOX
from ..timing import minimum_jerk
from ._guidance_tasks import GOAL_TOLERANCE_M, StudyTask, bezier

__all__ = ["BIAS_STD_M", "DEPTH_ERROR_RANGE_M", "Operator", "POSITION_ERROR_STD_M", "make_operators",
           "perform"]


@dataclass(frozen=True)
class Operator:
    """One simulated user.

    Attributes
    ----------
    name : str
    tremor_n : float
        Tremor force amplitude [N].
    tremor_hz : float
    wander_n : float
        Standard deviation of the slow wander force [N].
    bias_m : tuple of float
        Constant offset of every intended point [m].
    depth_error_m : float
        Misjudged depth along the camera's viewing direction [m].
    speed : float
        Speed factor (1 = the demonstrator's pace).
    seed : int
    """

    name: str
    tremor_n: float
    tremor_hz: float
    wander_n: float
    bias_m: tuple[float, float, float]
    depth_error_m: float
    speed: float
    seed: int


#: Spread of the operators' constant aiming bias, per axis [m], and range of the magnitude of
#: their depth misjudgement along the viewing direction [m] (:func:`make_operators`).
BIAS_STD_M = 0.0015
DEPTH_ERROR_RANGE_M = (0.003, 0.007)
#: Per-axis RMS of an operator's positional error about the intended path implied by those
#: distributions: sqrt(bias variance + E[depth^2] / 3) = 3.3 mm (the depth error lies along one
#: direction, a third of its mean square per axis on average). What the recognizer must tolerate
#: in live movements that the demonstrations do not contain (guidance_study.build_library).
_D0, _D1 = DEPTH_ERROR_RANGE_M
POSITION_ERROR_STD_M = math.sqrt(BIAS_STD_M ** 2 + (_D1 ** 3 - _D0 ** 3) / (3.0 * (_D1 - _D0)) / 3.0)


def make_operators(n: int = 8, seed: int = 7) -> list[Operator]:
    """``n`` operators with their own tremor, bias, speed and depth error (seeded)."""
    rng = np.random.default_rng(seed)
    ops = []
    for i in range(n):
        bias = rng.normal(0.0, BIAS_STD_M, 3)
        ops.append(Operator(f"user{i + 1}", float(rng.uniform(0.02, 0.05)), float(rng.uniform(8.0, 11.0)),
                            float(rng.uniform(0.15, 0.35)), tuple(float(b) for b in bias),
                            float(rng.choice([-1, 1]) * rng.uniform(*DEPTH_ERROR_RANGE_M)),
                            float(rng.uniform(0.75, 1.25)), int(rng.integers(1 << 30))))
    return ops


_MASS_KG = 0.08
_K_HAND = 300.0  # N/m
_B_HAND = 2.0 * 0.9 * math.sqrt(_K_HAND * _MASS_KG)
_WANDER_TAU_S = 0.4
_FITTS_S = 0.35  # seconds per bit of visible error
_PROBE_S = 2.0 * _FITTS_S  # seconds per bit of depth error, found without visual feedback
_TOL_M = GOAL_TOLERANCE_M


def _view_dir(target: np.ndarray) -> np.ndarray:
    d = target - np.asarray(ENDOSCOPE_TIP)
    return d / np.linalg.norm(d)


def perform(task: StudyTask, op: Operator, recognizer=None, *, rate_hz: float = 200.0,
            trial: int = 0) -> dict:
    """One execution of ``task`` by ``op``; guided when a recognizer with a guidance law is given.

    Returns
    -------
    dict
        ``time`` (k,), ``positions`` {arm: (k, 3)}, ``t_start``/``t_end`` of the task [s],
        ``forces`` {arm: (k, 3)}, ``events`` (recognizer state changes).
    """
    rng = np.random.default_rng((op.seed, trial, 1 if recognizer is not None else 0))
    dt = 1.0 / rate_hz
    arms = list(task.start)
    x = {a: np.array(task.start[a], float) for a in arms}
    v = {a: np.zeros(3) for a in arms}
    intent = {a: x[a].copy() for a in arms}
    wander = {a: np.zeros(3) for a in arms}
    phase = {a: rng.uniform(0, 2 * np.pi, 3) for a in arms}
    t = 0.0
    T: list[float] = []
    P: dict[str, list[np.ndarray]] = {a: [] for a in arms}
    F: dict[str, list[np.ndarray]] = {a: [] for a in arms}
    bias = np.asarray(op.bias_m)
    lo, hi = np.asarray(WORKSPACE_BOX[0]), np.asarray(WORKSPACE_BOX[1])

    def tick() -> None:
        nonlocal t
        forces = recognizer.step(t, x) if recognizer is not None else {}
        a_ou = math.exp(-dt / _WANDER_TAU_S)
        for a in arms:
            wander[a] = a_ou * wander[a] + math.sqrt(1 - a_ou * a_ou) * op.wander_n * rng.normal(size=3)
            trem = op.tremor_n * np.sin(2 * np.pi * op.tremor_hz * t + phase[a])
            fg = np.asarray(forces.get(a, np.zeros(3)))
            f = _K_HAND * (intent[a] - x[a]) - _B_HAND * v[a] + trem + wander[a] + fg
            v[a] = v[a] + dt * f / _MASS_KG
            x[a] = np.clip(x[a] + dt * v[a], lo - 0.02, hi + 0.02)
            P[a].append(x[a].copy())
            F[a].append(fg.copy())
        T.append(t)
        t += dt

    def hold(seconds: float) -> None:
        for _ in range(int(round(seconds * rate_hz))):
            tick()

    hold(0.5)
    t_start = None
    for prim in task.primitives:
        a = prim.arm
        goal = np.asarray(prim.goal, float)
        seen = goal + bias + op.depth_error_m * _view_dir(goal)
        dur = prim.duration_s / op.speed
        n = max(int(round(dur * rate_hz)), 2)
        start = intent[a].copy()
        path = bezier(start, seen, prim.lift_m, minimum_jerk(np.arange(1, n + 1) / n))
        if t_start is None:
            t_start = t
        for k in range(n):
            intent[a] = path[k]
            tick()
        hold(0.15)
        # Visible correction: remove the error across the viewing direction.
        err = x[a] - goal
        d = _view_dir(goal)
        lateral = err - (err @ d) * d
        bits = math.log2(1.0 + float(np.linalg.norm(lateral)) / _TOL_M)
        m = max(int(round(_FITTS_S * bits / op.speed * rate_hz)), 1)
        c0 = intent[a].copy()
        for k in range(m):
            intent[a] = c0 - minimum_jerk((k + 1) / m) * lateral
            tick()
        # Depth probing: remove the error along the viewing direction, felt, not seen.
        depth = float((x[a] - goal) @ d)
        bits = math.log2(1.0 + abs(depth) / _TOL_M)
        m = max(int(round(_PROBE_S * bits / op.speed * rate_hz)), 1)
        c0 = intent[a].copy()
        for k in range(m):
            intent[a] = c0 - minimum_jerk((k + 1) / m) * depth * d
            tick()
        hold(0.35)
    t_end = t
    hold(0.3)
    if recognizer is not None:
        recognizer.finish()
    return {"time": np.asarray(T), "positions": {a: np.asarray(P[a]) for a in arms},
            "forces": {a: np.asarray(F[a]) for a in arms}, "t_start": float(t_start), "t_end": float(t_end),
            "events": list(recognizer.events) if recognizer is not None else []}
