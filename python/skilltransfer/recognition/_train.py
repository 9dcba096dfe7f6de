"""Encoding demonstrations into a task (CHMM paper, Sections II-A, II-B, II-D).

Each demonstration is cut into primitive movements by the velocity/path-length threshold
segmenter (per arm), the movements of both arms are put in time order, every movement is
resampled equidistantly to a fixed number of points with the pseudo-time appended (eq. 3), and
one three-state CHMM per primitive is trained by Baum-Welch on all demonstrations. GMR over
the pseudo-time gives the setpoints; the thresholds of eqs. (9) and (11) come from the
likelihoods of the training movements themselves.

Two structures:

- ``ordered`` (the paper's protocol): every demonstration shows the same sequence of
  primitive movements; demonstrations whose sequence of arms differs from the most common one
  are rejected (and listed in the task's ``info``).
- ``clustered``: free-form recordings (e.g. JIGSAWS trials) whose velocity segments do not
  repeat one sequence; the segments of each arm are grouped into ``n_clusters`` primitive
  types by k-means on their resampled shapes, ordered by their mean time in the trial.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..demonstration import ArmRecording, Demonstration
from ..errors import InvalidInputError
from ._chmm import GaussianCHMM, fit_chmm, with_pseudo_time
from ._features import arm_features, check_features, resample_with_features
from ._layout import layout_arms, layout_stats
from ._gmr import anchor_endpoints, gmr
from ._library import PrimitiveModel, TaskModel
from ._resample import resample_to_count

__all__ = ["MovementSegment", "movement_segments", "past_mean_reference", "partner_arm", "segment_features", "train_task",
           "default_segmenter", "window_scores"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MovementSegment:
    """One arm's velocity segment: samples ``[start, stop)``, its times and positions."""

    arm: str
    start: int
    stop: int
    t_start: float
    t_end: float
    points: np.ndarray  # (n, 3) raw positions [m]
    extras: np.ndarray | None = None  # (n, k) extra observations (``features``), or None

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


def default_segmenter(min_speed_m_s: float = 0.01, min_path_length_m: float = 0.01,
                      smoothing_samples: int = 1):
    """The built-in ``velocity_threshold`` segmenter through the plugin registry."""
    from ..plugins import get

    cls = get("segmenters", "velocity_threshold")
    return cls(min_speed_m_s=min_speed_m_s, min_path_length_m=min_path_length_m,
               min_samples=4, smoothing_samples=smoothing_samples)


def movement_segments(demo: Demonstration, segmenter=None, arms: Sequence[str] | None = None,
                      *, frame: str = "absolute", features: Sequence[str] = ()) -> list[MovementSegment]:
    """Velocity segments of every arm of ``demo``, sorted by start time.

    With ``frame="trial"`` the points are relative to the arm's first recorded position; with
    ``frame="past_mean"`` relative to :func:`past_mean_reference` at the movement's first sample
    (the mean of the arm's samples up to then: only the past, as online); with ``frame="inter"``
    the arm's position minus its partner's at the same samples (:func:`partner_arm`). With
    ``features`` each segment also carries those extra signals (:func:`arm_features`).
    """
    seg = segmenter if segmenter is not None else default_segmenter()
    names = list(arms) if arms is not None else demo.arm_names
    out: list[MovementSegment] = []
    for arm in names:
        rec: ArmRecording = demo[arm]
        ext = arm_features(rec, features) if features else None
        for s in seg.segment(rec):
            pts = np.asarray(rec.position[s.start:s.stop], float)
            if frame == "trial":
                pts = pts - rec.position[0]
            elif frame == "past_mean":
                pts = pts - past_mean_reference(rec, float(rec.time[s.start]))
            elif frame == "inter":
                other = demo[partner_arm(arm, names)]
                if len(other.time) != len(rec.time) or not np.allclose(other.time, rec.time):
                    raise InvalidInputError(f"inter frame: arms {arm!r} and {partner_arm(arm, names)!r} "
                                            "are not sampled at the same times")
                pts = pts - np.asarray(other.position[s.start:s.stop], float)
            out.append(MovementSegment(arm, s.start, s.stop, s.t_start, s.t_end, pts,
                                       None if ext is None else ext[s.start:s.stop]))
    out.sort(key=lambda m: (m.t_start, m.arm))
    return out


def rest_position(demo: Demonstration, segments: Sequence[MovementSegment], k: int) -> np.ndarray:
    """Where the arm of movement ``k`` came to rest after it, relative to the movement's last
    point [m]: its sample of lowest speed between the end of the velocity run and the start of
    its next run (or the end of the recording).

    A velocity run ends where the speed falls below the segmentation threshold, while the arm
    is still decelerating onto its goal (and the next run starts after the arm has begun to
    move again): the placement the demonstrator made is where the arm is stillest in between.
    An offset (not a position) so that it applies in any encoding frame.
    """
    m = segments[k]
    nxt = [s.start for s in segments[k + 1:] if s.arm == m.arm]
    pos = np.asarray(demo[m.arm].position, float)
    tail = pos[m.stop - 1:max(nxt[0] if nxt else len(pos), m.stop)]
    if len(tail) < 2:
        return np.zeros(3)
    i = int(np.argmin(np.linalg.norm(np.diff(tail, axis=0), axis=1)))
    return tail[i] - tail[0]


def partner_arm(arm: str, arms: Sequence[str]) -> str:
    """The ``inter`` frame's other instrument: ``arm`` with ``left`` and ``right`` swapped
    (``left`` <-> ``right``, ``master_left`` <-> ``master_right``), which must be in ``arms``.

    The inter-instrument vector does not depend on where the set-up or the camera puts the
    work, nor on the pose the surgeon starts in, and it is available at every tick.
    """
    if "left" in arm:
        other = arm.replace("left", "right")
    elif "right" in arm:
        other = arm.replace("right", "left")
    else:
        other = None
    if other is None or other not in arms:
        raise InvalidInputError(f"inter frame: arm {arm!r} has no left/right partner among {list(arms)}")
    return other


def past_mean_reference(rec: ArmRecording, t_s: float) -> np.ndarray:
    """Mean position of the arm's samples recorded at or before ``t_s`` (the ``past_mean``
    frame's origin for a movement of that arm starting at ``t_s``).

    Averaging over the whole past (not one start sample) makes the origin a robust estimate of
    where the arm works, whatever pose the surgeon starts in; per arm, because the arms of a
    recording need not share a coordinate frame (JIGSAWS: master and patient-side arms).
    Online (:class:`TaskRecognizer`) keeps running sums per arm and gets the same value from
    the samples seen before the movement started.
    """
    k = int(np.searchsorted(np.asarray(rec.time, float), t_s, side="right"))
    if k == 0:
        raise InvalidInputError(f"past_mean frame: no sample at or before t={t_s} s")
    return np.asarray(rec.position[:k], float).mean(axis=0)


def segment_features(points: np.ndarray, n_points: int, frame: str = "absolute",
                     extras: np.ndarray | None = None) -> np.ndarray:
    """Resampled observation of one movement: position (in ``frame``), the ``extras`` taken at
    the same points (:func:`resample_with_features`), pseudo-time; shape (n_points, 4 + k)."""
    if extras is not None and extras.shape[1] > 0:
        q, e = resample_with_features(points, extras, n_points)
    else:
        q, e = resample_to_count(points, n_points), None
    if frame == "relative":
        q = q - q[0]
    return with_pseudo_time(q if e is None else np.column_stack([q, e]))


def window_scores(model: GaussianCHMM, points: np.ndarray, window: int) -> float:
    """Eq. (10) on a whole resampled movement: mean windowed log-likelihood of ``points``."""
    n = len(points)
    if n < window:
        return float("-inf")
    vals = [model.loglik(points[i:i + window], start="occupancy") for i in range(n - window + 1)]
    return float(np.mean(vals))


def _primitive(arm: str, seqs: list[np.ndarray], raw_points: list[np.ndarray], n_states: int,
               n_setpoints: int, window: int, radius_m: float, frame: str, weight: float,
               threshold_margin: float, engage_fraction: float = 0.5,
               position_noise_m: float = 0.0,
               rest_points: list[np.ndarray] | None = None) -> PrimitiveModel:
    model, info = fit_chmm(seqs, n_states)
    # The thresholds belong to the model that evaluates live movements: with a position
    # noise, the marginal convolved with it (PrimitiveModel.position_chmm).
    pos = model.marginal((0, 1, 2)).with_observation_noise(position_noise_m)
    per_point = [pos.loglik(s[:, :3]) / len(s) for s in seqs]
    # Windowed scores on the live sampling: R-spaced points of each training movement.
    from ._resample import resample_equidistant

    # Eq. (11) is tested after the first ``engage_fraction`` of the movement, so the threshold
    # comes from the windows of that part of each training movement (R-spaced, as live).
    win = []
    for p in raw_points:
        q = resample_equidistant(p, radius_m)
        if frame == "relative":
            q = q - q[0]
        q = q[: max(window, int(round(engage_fraction * len(q))) + 1)]
        if len(q) >= window:
            win.append(window_scores(pos, q, window))
    if not win:
        win = [window_scores(pos, s[:, :3], window) for s in seqs]
    # A window has `window` points: the per-point margin for each, plus the spread.
    win_margin = window * threshold_margin + 3.0 * float(np.std(win))
    t = np.linspace(0.0, 1.0, n_setpoints)
    d = model.n_dims  # extra features: the setpoints regress the position only
    sp, spc = gmr(model if d == 4 else model.marginal((0, 1, 2, d - 1)), t)
    # The setpoints start where the demonstrated movements did (see anchor_endpoints): the mean
    # first point of the training segments, in the encoding frame (the raw samples, not the
    # resampled points, which miss the end where a wiggly path's count jumps). They end where
    # the demonstrator came to rest (``rest_points``, ordered tasks: rest_position), else on the
    # segments' mean last point.
    last = [p[-1] for p in raw_points] if rest_points is None else list(rest_points)
    ends = np.array([[p[0], q] for p, q in zip(raw_points, last)], dtype=float)
    if frame == "relative":
        ends = ends - ends[:, :1]
    end = ends[:, 1].mean(axis=0)
    sp = anchor_endpoints(sp, t, ends[:, 0].mean(axis=0), end)
    lengths = [float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) for p in raw_points]
    return PrimitiveModel(arm, model, sp, spc,
                          full_threshold=float(min(per_point) - threshold_margin),
                          window_threshold=float(min(win) - win_margin),
                          length_m=float(np.mean(lengths)), weight=weight,
                          position_noise_m=position_noise_m)


def train_task(name: str, demonstrations: Sequence[Demonstration], *, structure: str = "ordered",
               segmenter=None, arms: Sequence[str] | None = None, n_states: int = 3,
               n_points: int = 20, n_setpoints: int = 50, radius_m: float = 0.002,
               window: int = 2, frame: str = "absolute", n_clusters: int = 6,
               threshold_margin: float = 1.0, seed: int = 0, features: Sequence[str] = (),
               layout: bool = False, position_noise_m: float = 0.0) -> TaskModel:
    """Encode a task from demonstrations (see the module docstring).

    Parameters
    ----------
    name : str
        Task name.
    demonstrations : sequence of Demonstration
    structure : {"ordered", "clustered"}
    segmenter : Segmenter, optional
        Default: ``velocity_threshold`` with 1 cm/s and 1 cm.
    arms : sequence of str, optional
        Arms to encode (default: all arms of the first demonstration).
    n_states : int
        States per primitive CHMM (three in the paper).
    n_points : int
        Equidistant points per movement.
    n_setpoints : int
        GMR setpoints per primitive.
    radius_m : float
        Online resampling spacing R [m] used for the windowed thresholds.
    window : int
        Window length (resampled points) of eq. (10).
    frame : {"absolute", "relative"}
    n_clusters : int
        Primitive types per arm for ``clustered``.
    threshold_margin : float
        Subtracted from the lowest training log-likelihood (per point) to set eqs. (9), (11).
    seed : int
        k-means seed (``clustered``).
    features : sequence of str
        Extra observation dimensions of the CHMMs (``"gripper"``, ``"axis"``; see
        :data:`FEATURES`), between the position and the pseudo-time. They enter the evidence
        of finished movements (:func:`score_segment` with ``extras``); live guidance and the
        windowed evaluation use the position marginal as before. Default: position only.
    layout : bool
        ``clustered`` only: also store the instruments' layout statistics (:mod:`._layout`)
        when the recordings have a left/right instrument pair.
    position_noise_m : float
        Per-axis standard deviation [m] of how far live movements may lie from the
        demonstrated ones -- an operator's aiming bias and misjudged depth, which the
        demonstrations do not contain (:attr:`PrimitiveModel.position_noise_m`). Live
        evaluation and the thresholds of eqs. (9) and (11) then use each CHMM convolved with
        that noise; training and the GMR setpoints do not change. Default 0: the CHMMs as
        trained.

    Raises
    ------
    InvalidInputError
        No demonstrations, no movements, too few demonstrations with the common sequence.
    """
    if not demonstrations:
        raise InvalidInputError("demonstrations: need at least one")
    names = list(arms) if arms is not None else list(demonstrations[0].arm_names)
    features = check_features(features)
    segs = [movement_segments(d, segmenter, names, frame=frame, features=features) for d in demonstrations]
    demo_names = [str(d.metadata.get("trial", d.metadata.get("name", f"demo{i}")))
                  for i, d in enumerate(demonstrations)]
    if structure == "ordered":
        sigs = [tuple(m.arm for m in s) for s in segs]
        common, count = Counter(sigs).most_common(1)[0]
        if not common:
            raise InvalidInputError("demonstrations: no movement found by the segmenter")
        rejected = [{"name": n, "reason": f"movement sequence {list(sg)} differs from {list(common)}"}
                    for n, sg in zip(demo_names, sigs) if sg != common]
        used = [s for s, sg in zip(segs, sigs) if sg == common]
        if len(used) < 2:
            raise InvalidInputError(
                f"demonstrations: only {len(used)} share the movement sequence {list(common)}; need >= 2")
        prims = []
        used_demos = [d for d, sg in zip(demonstrations, sigs) if sg == common]
        for k, arm in enumerate(common):
            raw = [s[k].points for s in used]
            seqs = [segment_features(s[k].points, n_points, frame, s[k].extras) for s in used]
            rest = [s[k].points[-1] + rest_position(d, s, k) for d, s in zip(used_demos, used)]
            prims.append(_primitive(arm, seqs, raw, n_states, n_setpoints, window, radius_m, frame,
                                    1.0 / len(common), threshold_margin,
                                    position_noise_m=position_noise_m, rest_points=rest))
        info = {"demonstrations": [n for n, sg in zip(demo_names, sigs) if sg == common],
                "rejected": rejected, "sequence": list(common)}
        return TaskModel(name, tuple(prims), n_points, radius_m, frame, "ordered", info, features)
    if structure != "clustered":
        raise InvalidInputError(f"structure: expected 'ordered' or 'clustered', got {structure!r}")
    from scipy.cluster.vq import kmeans2

    prims_t: list[tuple[float, PrimitiveModel]] = []
    total = sum(len(s) for s in segs)
    if total == 0:
        raise InvalidInputError("demonstrations: no movement found by the segmenter")
    for arm in names:
        items = [(m, d.duration) for s, d in zip(segs, demonstrations) for m in s if m.arm == arm]
        if len(items) < n_states * 2:
            continue
        feats = [segment_features(m.points, n_points, frame, m.extras) for m, _ in items]
        F = np.array([f[:, :3].ravel() for f in feats])
        k = min(n_clusters, len(items) // 3)
        _, labels = kmeans2(F, k, minit="++", seed=seed)
        for c in range(k):
            idx = np.flatnonzero(labels == c)
            if len(idx) < 3:
                continue
            when = float(np.mean([items[i][0].t_start / max(items[i][1], 1e-9) for i in idx]))
            prim = _primitive(arm, [feats[i] for i in idx], [items[i][0].points for i in idx],
                              n_states, n_setpoints, window, radius_m, frame, len(idx) / total,
                              threshold_margin, position_noise_m=position_noise_m)
            prims_t.append((when, prim))
    if not prims_t:
        raise InvalidInputError("demonstrations: too few movements to form a primitive cluster")
    prims_t.sort(key=lambda x: x[0])
    info = {"demonstrations": demo_names, "rejected": [], "n_movements": total}
    stats = None
    pair = layout_arms(names) if layout else None
    if pair is not None:
        stats = layout_stats(demonstrations, pair)
    return TaskModel(name, tuple(p for _, p in prims_t), n_points, radius_m, frame, "clustered", info,
                     features, stats)
