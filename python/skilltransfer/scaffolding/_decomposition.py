"""Decomposition of a demonstration into primitives and chunk sections (paper, eqs. 3–5).

The template's event sequence is matched against the detected events from left to right on the
time line, per arm: a primitive starts where the previous one of its arm ended (or at the first
``start_event`` after that) and ends at the first ``end_event`` after its start; any other
events on the way are skipped, as in the paper ("All other events occurring before this
movement cluster ... will be skipped"). The stretch between two primitives of an arm is a chunk
section X_i, which carries no task information and is later replaced by a direct (or planned)
connection. A synchronised tasklet without an end event spans the primitive it follows.

If a tasklet finds no instance the demonstration is rejected with :class:`DemonstrationRejected`
naming the tasklet and the reason.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..demonstration import ArmRecording, Demonstration
from ..errors import InvalidInputError
from ._events import Event, filtered_speed
from ._template import EventMatch, TaskTemplate

__all__ = ["ChunkSection", "Decomposition", "DemonstrationRejected", "Primitive", "decompose"]

#: A primitive needs at least this many pose samples to carry features.
MIN_PRIMITIVE_SAMPLES = 4


class DemonstrationRejected(InvalidInputError):
    """The demonstration is no instance of the task template.

    Attributes
    ----------
    tasklet : str or None
        The tasklet that found no instance (None when the demonstration as a whole is unusable).
    reason : str
    """

    def __init__(self, tasklet: str | None, reason: str) -> None:
        self.tasklet = tasklet
        self.reason = reason
        super().__init__(f"tasklet {tasklet!r}: {reason}" if tasklet else reason)


@dataclass(frozen=True)
class Primitive:
    """One matched primitive P_i: tasklet, arm, time span [s] and the events delimiting it."""

    tasklet: str
    arm: str
    t_start: float
    t_end: float
    start_event: Event | None
    end_event: Event | None
    trimmed_s: float = 0.0

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def as_dict(self) -> dict[str, Any]:
        return {"tasklet": self.tasklet, "arm": self.arm, "t_start": self.t_start,
                "t_end": self.t_end, "trimmed_s": self.trimmed_s,
                "start_event": None if self.start_event is None else self.start_event.as_dict(),
                "end_event": None if self.end_event is None else self.end_event.as_dict()}


@dataclass(frozen=True)
class ChunkSection:
    """A chunk section X_i of one arm: no task content, replaced by a connection later.

    ``before`` is the tasklet that follows it (``None`` for the trailing chunk).
    """

    arm: str
    t_start: float
    t_end: float
    before: str | None

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


@dataclass
class Decomposition:
    """Result of :func:`decompose`: primitives by tasklet id, chunk sections per arm."""

    primitives: dict[str, Primitive]
    chunks: dict[str, list[ChunkSection]]
    skipped: dict[str, list[Event]] = field(default_factory=dict)

    def check_non_overlapping(self) -> None:
        """Eq. (5): primitives of one arm never overlap (raises AssertionError otherwise)."""
        by_arm: dict[str, list[Primitive]] = {}
        for p in self.primitives.values():
            by_arm.setdefault(p.arm, []).append(p)
        for arm, ps in by_arm.items():
            ps.sort(key=lambda p: p.t_start)
            for a, b in zip(ps, ps[1:]):
                assert a.t_end <= b.t_start + 1e-12, f"{arm}: {a.tasklet} overlaps {b.tasklet}"


def _trim_rest(arm: ArmRecording, t0: float, t1: float, speed_m_s: float, sigma_s: float) -> float:
    """First time in [t0, t1) where the arm moves faster than ``speed_m_s`` (t0 if it never rests).

    The paper notes that a primitive may start with a time lag (Fig. 9) and that pauses are
    re-inserted by the synchronisation after instantiation; cutting the lead-in rest keeps it
    out of the primitive's features.
    """
    m = (arm.time >= t0) & (arm.time < t1)
    if m.sum() < 3:
        return t0
    v = filtered_speed(arm, sigma_s)[m]
    t = arm.time[m]
    # The movement starts with the first run above the rest speed that lasts 0.15 s (a blip at
    # the recording's edge or a twitch is not the start).
    edges = np.diff(np.concatenate(([0], (v > speed_m_s).astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    for a, b in zip(starts, stops):
        if t[b - 1] - t[a] >= 0.15:
            return t0 if a == 0 else float(t[a - 1])
    return t0


def decompose(template: TaskTemplate, demo: Demonstration, events: Sequence[Event], *,
              trim_rest: bool = True) -> Decomposition:
    """Match ``template`` against ``events`` of ``demo`` (see the module docstring).

    Parameters
    ----------
    template : TaskTemplate
    demo : Demonstration
        Must contain every arm of the template.
    events : sequence of Event
        Detected events of ``demo`` (any order).
    trim_rest : bool
        Cut a leading rest (speed below the template's pause speed) from each primitive into
        the preceding chunk section.

    Returns
    -------
    Decomposition

    Raises
    ------
    DemonstrationRejected
        An arm is missing or a tasklet finds no instance; the message names the tasklet.
    """
    missing = [a for a in template.arms if a not in demo.arms]
    if missing:
        raise DemonstrationRejected(None, f"demonstration has no arm(s) {missing}; it has {demo.arm_names}")
    by_arm: dict[str, list[Event]] = {a: [] for a in template.arms}
    for e in events:
        if e.arm in by_arm:
            by_arm[e.arm].append(e)
    for lst in by_arm.values():
        lst.sort(key=lambda e: e.time)
    cfg = template.events
    prims: dict[str, Primitive] = {}
    cursor: dict[str, float] = {a: float(demo[a].time[0]) for a in template.arms}
    skipped: dict[str, list[Event]] = {}

    def matching(m: EventMatch, own: str) -> list[Event]:
        return [e for e in by_arm[m.arm or own] if e.type == m.type and e.duration >= m.min_hold_s - 1e-9]

    def first_end(m: EventMatch, own: str, t0: float) -> Event | None:
        # An end at an event's start must come after t0; an end at an event's end may use an
        # event that starts at t0 itself (a dwell on the pause that started the tasklet).
        for e in matching(m, own):
            if (e.time > t0 if m.at == "start" else (e.time >= t0 - 1e-9 and e.anchor("end") > t0)):
                return e
        return None

    for spec in template.dependency_order():
        arm = demo[spec.arm]
        t_free = cursor[spec.arm]
        # A waited-for tasklet must have ended before this one starts.
        for w in spec.wait_for:
            t_free = max(t_free, prims[w].t_end)
        sm, em = spec.start_match, spec.end_match
        if spec.follows and em is None:
            ref = prims[spec.follows]
            t0, t1 = ref.t_start, ref.t_end
            if t0 < cursor[spec.arm] - 1e-9:
                raise DemonstrationRejected(
                    spec.id, f"its reference {spec.follows!r} starts at t={t0:.2f} s, before arm "
                    f"{spec.arm!r} finished its previous primitive (t={cursor[spec.arm]:.2f} s)")
            start_ev = end_ev = None
        else:
            assert em is not None  # the template guarantees an end event here
            start_ev = None
            t0 = t_free
            if spec.follows:  # synchronised with its own end event: starts with the reference
                t0 = max(t0, prims[spec.follows].t_start)
            if sm is not None and sm.search == "first":
                start_ev = next((e for e in matching(sm, spec.arm) if e.anchor(sm.at) >= t0), None)
                if start_ev is None and not sm.optional:
                    raise DemonstrationRejected(
                        spec.id, f"no {sm.describe(spec.arm)} after t={t0:.2f} s"
                        f"{_earlier(matching(sm, spec.arm), t0, sm.at)} "
                        f"(events there: {_summary(by_arm[sm.arm or spec.arm], t0)})")
                if start_ev is not None:
                    t0 = start_ev.anchor(sm.at)
            end_ev = first_end(em, spec.arm, t0)
            if end_ev is None:
                raise DemonstrationRejected(
                    spec.id, f"no {em.describe(spec.arm)} after t={t0:.2f} s"
                    f"{_earlier(matching(em, spec.arm), t0, em.at)} "
                    f"(events there: {_summary(by_arm[em.arm or spec.arm], t0)})")
            t1 = end_ev.anchor(em.at)
            if sm is not None and sm.search == "last":
                cands = [e for e in matching(sm, spec.arm) if t0 <= e.anchor(sm.at) < t1 - 1e-9]
                if cands:
                    start_ev = cands[-1]
                    t0 = start_ev.anchor(sm.at)
                elif not sm.optional:
                    raise DemonstrationRejected(
                        spec.id, f"no {sm.describe(spec.arm)} between t={t0:.2f} s and its end at "
                        f"t={t1:.2f} s (events there: {_summary(by_arm[sm.arm or spec.arm], t0)})")
        trimmed = 0.0
        if trim_rest and not spec.follows and start_ev is None:
            t0_new = _trim_rest(arm, t0, t1, cfg.for_arm(arm).pause_speed_m_s, cfg.speed_sigma_s)
            trimmed, t0 = t0_new - t0, t0_new
        if t1 - t0 < spec.min_duration_s:
            raise DemonstrationRejected(
                spec.id, f"the primitive on arm {spec.arm!r} from t={t0:.2f} s to the first "
                f"{spec.end_event!r} at t={t1:.2f} s lasts {t1 - t0:.2f} s, shorter than its "
                f"min_duration_s = {spec.min_duration_s:g} s")
        n = int(((arm.time >= t0) & (arm.time <= t1)).sum())
        if n < MIN_PRIMITIVE_SAMPLES:
            raise DemonstrationRejected(
                spec.id, f"primitive on arm {spec.arm!r} from t={t0:.3f} s to t={t1:.3f} s has only "
                f"{n} samples (need {MIN_PRIMITIVE_SAMPLES})")
        skipped[spec.id] = [e for e in by_arm[spec.arm] if cursor[spec.arm] <= e.time < t1
                            and e is not start_ev and e is not end_ev]
        prims[spec.id] = Primitive(spec.id, spec.arm, float(t0), float(t1), start_ev, end_ev, trimmed)
        cursor[spec.arm] = float(t1)
    chunks: dict[str, list[ChunkSection]] = {}
    for a in template.arms:
        seq = template.arm_sequence(a)
        out, t = [], float(demo[a].time[0])
        for spec in seq:
            p = prims[spec.id]
            out.append(ChunkSection(a, t, p.t_start, spec.id))
            t = p.t_end
        out.append(ChunkSection(a, t, float(demo[a].time[-1]), None))
        chunks[a] = out
    dec = Decomposition(prims, chunks, skipped)
    dec.check_non_overlapping()
    return dec


def _earlier(events: Sequence[Event], t0: float, at: str) -> str:
    """``; the last one was at t=... s, before that (out of order)`` when one came too early."""
    early = [e for e in events if e.anchor(at) < t0]
    if not early:
        return ""
    return f"; the last one came earlier, at t={early[-1].anchor(at):.2f} s (out of order)"


def _summary(events: Sequence[Event], after: float, limit: int = 6) -> str:
    later = [e for e in events if e.time >= after]
    if not later:
        return "none"
    s = ", ".join(f"{e.type}@{e.time:.2f}s" for e in later[:limit])
    return s + (f", ... ({len(later) - limit} more)" if len(later) > limit else "")


def primitive_recording(demo: Demonstration, prim: Primitive, T_frame_world: np.ndarray | None = None) -> ArmRecording:
    """The slice of the (smoothed) demonstration that forms ``prim``, optionally expressed in an
    anchoring frame (``T_frame_world`` maps world points into that frame; forces are rotated)."""
    rec = demo[prim.arm].sliced(prim.t_start, prim.t_end)
    if T_frame_world is None:
        return rec
    from dataclasses import replace

    R, p = T_frame_world[:3, :3], T_frame_world[:3, 3]
    pos = rec.position if rec.dim == 3 else np.column_stack([rec.position, np.zeros(rec.n_samples)])
    kw: dict[str, Any] = {"position": pos @ R.T + p}
    if rec.force is not None:
        kw["force"] = rec.force @ R.T
    if rec.torque is not None:
        kw["torque"] = rec.torque @ R.T
    if rec.orientation is not None:
        kw["orientation"] = np.einsum("ij,njk->nik", R, rec.orientation)
    return replace(rec, **kw)


def chunk_durations(dec: Decomposition) -> Mapping[str, float]:
    """Duration [s] of the chunk section before each tasklet."""
    out = {}
    for chunks in dec.chunks.values():
        for c in chunks:
            if c.before is not None:
                out[c.before] = c.duration
    return out
