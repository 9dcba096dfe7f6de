"""Learning a task from demonstrations: the first three steps of the paper end to end.

1. smoothing and event detection, 2. decomposition against the task template, 3. feature
extraction by the tasklets; several demonstrations of one task are merged in the knowledge base.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..demonstration import Demonstration
from ..errors import InvalidInputError, PluginError, SkillTransferError
from ..plugins import Tasklet, get_registry
from ._decomposition import (
    Decomposition,
    DemonstrationRejected,
    chunk_durations,
    decompose,
    primitive_recording,
)
from ._events import Event, detect_events
from ._knowledge import KnowledgeBase
from ._smoothing import SmoothingConfig, smooth_demonstration
from ._template import TaskTemplate, pose_to_matrix

__all__ = [
    "DemoOutcome",
    "LearnResult",
    "demo_frames",
    "demo_name",
    "learn_task",
    "make_tasklet",
    "process_demonstration",
]


@dataclass
class DemoOutcome:
    """What happened to one demonstration.

    ``accepted`` demonstrations carry their ``features`` (tasklet id -> features); rejected ones
    name the ``tasklet`` that found no instance (None if the whole recording was unusable) and
    the ``reason``.
    """

    name: str
    accepted: bool
    events: list[Event] = field(default_factory=list)
    decomposition: Decomposition | None = None
    features: dict[str, dict[str, Any]] = field(default_factory=dict)
    tasklet: str | None = None
    reason: str = ""
    smoothed: Demonstration | None = None
    seconds: float = 0.0

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "accepted": self.accepted,
                               "n_events": len(self.events)}
        if not self.accepted:
            out.update(tasklet=self.tasklet, reason=self.reason)
        return out


@dataclass
class LearnResult:
    """A knowledge base plus the outcome of every demonstration."""

    knowledge_base: KnowledgeBase | None
    outcomes: list[DemoOutcome]

    @property
    def accepted(self) -> list[DemoOutcome]:
        return [o for o in self.outcomes if o.accepted]

    @property
    def rejected(self) -> list[DemoOutcome]:
        return [o for o in self.outcomes if not o.accepted]


def make_tasklet(template: TaskTemplate, tasklet_id: str) -> Tasklet:
    """The tasklet plugin of ``tasklet_id`` constructed with the template's params."""
    spec = template[tasklet_id]
    reg = get_registry()
    try:
        return reg.create("tasklets", spec.type, **dict(spec.params))
    except TypeError as exc:
        raise InvalidInputError(f"tasklet {spec.id!r}: bad params for type {spec.type!r} ({exc})") from None


def demo_name(demo: Demonstration, index: int) -> str:
    m = demo.metadata
    for key in ("name", "trial"):
        if m.get(key) not in (None, ""):
            return str(m[key])
    return f"demo_{index:03d}"


def demo_frames(template: TaskTemplate, demo: Demonstration) -> dict[str, np.ndarray]:
    """World poses (4x4) of the template's frames during ``demo``: the demonstration's named
    frames (``demo.frames``) where given, else the template's. Files written before frames were
    first-class carried them in ``metadata["frames"]`` (``{name: [x, y, z(, rx, ry, rz)]}`` or a
    4x4 nested list); those are still read, below the named frames."""
    out = {name: f.T_world_frame for name, f in template.frames.items()}
    out.update(_legacy_metadata_frames(demo))
    out.update(demo.frames)
    return out


def _legacy_metadata_frames(demo: Demonstration) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    given = demo.metadata.get("frames") or {}
    if not isinstance(given, Mapping):
        raise InvalidInputError("metadata.frames: expected a mapping of frame name to pose")
    for name, pose in given.items():
        arr = np.asarray(pose, dtype=float)
        if arr.shape == (4, 4):
            out[name] = arr
        else:
            out[name] = pose_to_matrix(arr.ravel())
    return out


def process_demonstration(template: TaskTemplate, demo: Demonstration, *, name: str = "demo",
                          smoothing: SmoothingConfig | None = None,
                          tasklets: Mapping[str, Tasklet] | None = None) -> DemoOutcome:
    """Detect events, smooth, decompose and extract features of one demonstration.

    Never raises for a demonstration that is no instance of the template: the outcome is then
    rejected with the tasklet and the reason. Programming errors inside plugins are reported as
    rejections too (with the exception type), so one odd recording cannot stop a batch.
    """
    t0 = _time.perf_counter()
    out = DemoOutcome(name=name, accepted=False)
    try:
        if not isinstance(demo, Demonstration):
            raise DemonstrationRejected(None, f"expected a Demonstration, got {type(demo).__name__}")
        if smoothing is None:
            smoothing = SmoothingConfig(**dict(template.smoothing)) if template.smoothing else SmoothingConfig()
        out.events = detect_events(demo, template.events)
        smoothed = smooth_demonstration(demo, out.events, smoothing)
        out.smoothed = smoothed
        dec = decompose(template, smoothed, out.events)
        out.decomposition = dec
        frames = demo_frames(template, demo)
        tls = dict(tasklets) if tasklets else {t.id: make_tasklet(template, t.id) for t in template.tasklets}
        recs: dict[str, Any] = {}
        feats: dict[str, dict[str, Any]] = {}
        for spec in template.dependency_order():
            T_frame_world = np.linalg.inv(frames[spec.frame])
            rec = primitive_recording(smoothed, dec.primitives[spec.id], T_frame_world)
            recs[spec.id] = rec
            ref = None
            if spec.follows:
                ref = {**feats[spec.follows], "recording": recs[spec.follows]}
            try:
                feats[spec.id] = tls[spec.id].extract_features(rec, reference=ref)
            except SkillTransferError as exc:
                raise DemonstrationRejected(spec.id, str(exc)) from None
        out.features = feats
        out.accepted = True
    except DemonstrationRejected as exc:
        out.tasklet, out.reason = exc.tasklet, exc.reason
    except PluginError:
        raise  # a broken installation is not the demonstration's fault
    except SkillTransferError as exc:
        out.reason = str(exc)
    except Exception as exc:  # noqa: BLE001 - an odd recording must be rejected, not crash a batch
        out.reason = f"internal error while processing ({type(exc).__name__}: {exc})"
    out.seconds = _time.perf_counter() - t0
    return out


def _mean_std(values: Sequence[float]) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return (float(a.mean()), float(a.std())) if a.size else (0.0, 0.0)


def learn_task(template: TaskTemplate, demos: Sequence[Demonstration], *,
               smoothing: SmoothingConfig | None = None,
               names: Sequence[str] | None = None,
               progress: Callable[[int, int, DemoOutcome], None] | None = None) -> LearnResult:
    """Learn ``template`` from ``demos``: accepted demonstrations are merged into a knowledge base.

    Parameters
    ----------
    template : TaskTemplate
    demos : sequence of Demonstration
    smoothing : SmoothingConfig, optional
    names : sequence of str, optional
        Names used in the report (default: metadata ``trial``/``name`` or ``demo_###``).
    progress : callable, optional
        Called as ``progress(i, n, outcome)`` after each demonstration.

    Returns
    -------
    LearnResult
        ``knowledge_base`` is None when no demonstration was accepted.
    """
    tasklets = {t.id: make_tasklet(template, t.id) for t in template.tasklets}
    outcomes = []
    for i, demo in enumerate(demos):
        nm = names[i] if names is not None else (demo_name(demo, i) if isinstance(demo, Demonstration) else f"demo_{i:03d}")
        o = process_demonstration(template, demo, name=nm, smoothing=smoothing, tasklets=tasklets)
        outcomes.append(o)
        if progress is not None:
            progress(i, len(demos), o)
    accepted = [o for o in outcomes if o.accepted]
    if not accepted:
        return LearnResult(None, outcomes)
    features: dict[str, dict[str, Any]] = {}
    demo_features: dict[str, list[dict[str, Any]]] = {}
    timing: dict[str, dict[str, float]] = {}
    for spec in template.tasklets:
        per_demo = [o.features[spec.id] for o in accepted]
        demo_features[spec.id] = per_demo
        features[spec.id] = tasklets[spec.id].merge_features(per_demo)
        durs = [o.decomposition.primitives[spec.id].duration for o in accepted]  # type: ignore[union-attr]
        chunks = [chunk_durations(o.decomposition)[spec.id] for o in accepted]  # type: ignore[arg-type]
        d, ds = _mean_std(durs)
        c, cs = _mean_std(chunks)
        timing[spec.id] = {"duration_s": d, "duration_s_std": ds, "chunk_before_s": c, "chunk_before_s_std": cs}
    reg = get_registry()
    general = {}
    for spec in template.tasklets:
        cls = type(tasklets[spec.id])
        gen = getattr(tasklets[spec.id], "generator_used", None)
        general.setdefault(spec.type, {"class": f"{cls.__module__}.{cls.__qualname__}",
                                       "distribution": reg.distribution_of("tasklets", spec.type),
                                       "generator": gen or {"linear": "minimum-jerk line",
                                                            "force": "minimum-jerk line + force limit",
                                                            "synchronized": "similarity transform of the reference"}
                                       .get(spec.type, cls.__name__)})
    from .. import __version__

    kb = KnowledgeBase(template=template, features=features, demo_features=demo_features, timing=timing,
                       demonstrations=[o.summary() for o in outcomes], general=general,
                       info={"skilltransfer_version": __version__,
                             "created_utc": _time.strftime("%Y-%m-%dT%H:%M:%SZ", _time.gmtime()),
                             "n_demonstrations": len(outcomes), "n_accepted": len(accepted)})
    return LearnResult(kb, outcomes)
