"""The task library (CHMM paper, Section II-D, eqs. 6-7): tasks as ordered primitive CHMMs.

``lambda_Task,k = (lambda_PM,k1, ..., lambda_PM,kM)``; every primitive movement is tied to the
arm (instrument) that performs it and carries what guidance needs: its 4-D CHMM (position and
pseudo-time), the GMR setpoint trajectory with covariances, and the likelihood thresholds of
eqs. (9) and (11) learned from its training segments.

Storage: ``LIB.json`` (versioned, human-readable) + one NPZ of arrays, atomic, checked on load
(the project's stored-model format, :mod:`skilltransfer.storage`).
"""

from __future__ import annotations

import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..storage import load_model, model_paths, save_model
from ..errors import DataFormatError, InvalidInputError
from ._chmm import GaussianCHMM
from ._features import check_features, n_extra
from ._layout import LayoutStats

__all__ = ["PrimitiveModel", "TaskModel", "TaskLibrary", "TaskLibraryError",
           "LIBRARY_FORMAT", "LIBRARY_VERSION", "FRAMES"]

LIBRARY_FORMAT = "skilltransfer.task_library"
LIBRARY_VERSION = 1
#: How segment positions are expressed: as recorded (the paper: one fixed workcell), relative
#: to the segment's first point, or relative to the arm's first position in the recording
#: ("trial": keeps the task's layout, removes a set-up translation).
FRAMES = ("absolute", "relative", "trial", "past_mean", "inter")


class TaskLibraryError(DataFormatError):
    """A task-library file is missing, corrupt, truncated or from a newer version."""


@dataclass(frozen=True, eq=False)
class PrimitiveModel:
    """One primitive movement: its CHMM, arm, setpoints and thresholds.

    Attributes
    ----------
    arm : str
        The instrument that performs it.
    chmm : GaussianCHMM
        4-D model (x, y, z [m], pseudo-time).
    setpoints : ndarray, shape (m, 3)
        GMR mean trajectory over the pseudo-time [m].
    setpoint_covariances : ndarray, shape (m, 3, 3)
        GMR covariance at each setpoint [m^2].
    full_threshold : float
        Eq. (9): minimum mean log-likelihood per point of a whole resampled segment.
    window_threshold : float
        Eq. (11): minimum of the eq. (10) average of windowed log-likelihoods.
    length_m : float
        Mean path length of the training segments [m].
    weight : float
        Share of the task's training segments that this primitive explains (1/M for ordered
        tasks; the cluster share for clustered ones).
    position_noise_m : float
        Per-axis standard deviation [m] of the live positions' error about the demonstrated
        movements that evaluation tolerates (0: none): the position marginals used live
        (:attr:`position_chmm`, :attr:`observation_chmm`) and the thresholds are those of the
        CHMM convolved with isotropic noise of this size (``GaussianCHMM.with_observation_noise``).
    """

    arm: str
    chmm: GaussianCHMM
    setpoints: np.ndarray
    setpoint_covariances: np.ndarray
    full_threshold: float
    window_threshold: float
    length_m: float
    weight: float = 1.0
    position_noise_m: float = 0.0
    _position: list = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        s = float(self.position_noise_m)
        if not (s >= 0.0 and math.isfinite(s)):
            raise InvalidInputError(
                f"position_noise_m: expected a finite value >= 0, got {self.position_noise_m!r}")
        object.__setattr__(self, "position_noise_m", s)

    @property
    def position_chmm(self) -> GaussianCHMM:
        """The position marginal used for live evaluation (pseudo-time integrated out; with
        :attr:`position_noise_m`, convolved with that noise)."""
        if not self._position:
            pos = self.chmm.marginal((0, 1, 2))
            self._position.append(pos.with_observation_noise(self.position_noise_m))
        return self._position[0]

    @property
    def observation_chmm(self) -> GaussianCHMM:
        """Every observation dimension but the pseudo-time (position, then the task's extra
        ``features``); the position marginal when the task has none."""
        d = self.chmm.n_dims
        if d == 4:
            return self.position_chmm
        if len(self._position) < 2:
            self.position_chmm  # noqa: B018 - fills slot 0
            self._position.append(self.chmm.marginal(tuple(range(d - 1))).with_observation_noise(
                self.position_noise_m, 3))
        return self._position[1]


@dataclass(frozen=True)
class TaskModel:
    """A task: its ordered primitive movements (eq. 6) and how its segments were encoded.

    Attributes
    ----------
    name : str
    primitives : tuple of PrimitiveModel
        In task order (``ordered``) or by their typical time in the task (``clustered``).
    n_points : int
        Resampled points per segment (fixed so that fixed thresholds apply, Section II-E).
    radius_m : float
        Online equidistant spacing R for windowed evaluation [m].
    frame : {"absolute", "relative"}
    structure : {"ordered", "clustered"}
        ``ordered``: every demonstration had the same sequence of primitive movements (the
        paper's protocol). ``clustered``: free-form recordings whose velocity segments were
        grouped into primitive types per arm (recognition only; no fixed order).
    info : dict
        Provenance (demonstrations used, rejected ones and why).
    features : tuple of str
        Extra observation dimensions between the position and the pseudo-time (``gripper``,
        ``axis``); empty: the paper's position-only CHMMs.
    layout : LayoutStats, optional
        The instruments' layout over the demonstrations (:mod:`._layout`; clustered tasks of
        two-instrument recordings), for the layout evidence of :class:`TaskRecognizer`.
    """

    name: str
    primitives: tuple[PrimitiveModel, ...]
    n_points: int
    radius_m: float
    frame: str = "absolute"
    structure: str = "ordered"
    info: Mapping[str, Any] = field(default_factory=dict)
    features: tuple[str, ...] = ()
    layout: LayoutStats | None = None

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise InvalidInputError(f"name: expected a non-empty string, got {self.name!r}")
        if not self.primitives:
            raise InvalidInputError(f"task {self.name!r}: needs at least one primitive movement")
        if self.frame not in FRAMES:
            raise InvalidInputError(f"frame: expected one of {FRAMES}, got {self.frame!r}")
        if self.structure not in ("ordered", "clustered"):
            raise InvalidInputError(f"structure: expected 'ordered' or 'clustered', got {self.structure!r}")
        object.__setattr__(self, "features", check_features(self.features))
        d = 4 + n_extra(self.features)
        bad = [i for i, p in enumerate(self.primitives) if p.chmm.n_dims != d]
        if bad:
            raise InvalidInputError(f"task {self.name!r}: primitive {bad[0]} has "
                                    f"{self.primitives[bad[0]].chmm.n_dims}-D observations, expected {d} "
                                    f"(position, features {list(self.features)}, pseudo-time)")

    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(p.arm for p in self.primitives)


class TaskLibrary:
    """Stored tasks ``lambda_Task,K`` (eq. 7), keyed by name, in insertion order."""

    def __init__(self, tasks: Mapping[str, TaskModel] | None = None) -> None:
        self.tasks: dict[str, TaskModel] = dict(tasks or {})
        for k, t in self.tasks.items():
            if k != t.name:
                raise InvalidInputError(f"tasks: key {k!r} differs from the task's name {t.name!r}")

    def __len__(self) -> int:
        return len(self.tasks)

    def __iter__(self):
        return iter(self.tasks.values())

    def __getitem__(self, name: str) -> TaskModel:
        try:
            return self.tasks[name]
        except KeyError:
            raise InvalidInputError(f"task {name!r} is not in the library; it has {sorted(self.tasks)}") from None

    @property
    def names(self) -> list[str]:
        return list(self.tasks)

    def with_task(self, task: TaskModel) -> "TaskLibrary":
        """A new library with ``task`` added (or replacing the task of the same name)."""
        tasks = dict(self.tasks)
        tasks[task.name] = task
        return TaskLibrary(tasks)

    # -- storage -----------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> pathlib.Path:
        """Write ``LIB.json`` + its NPZ atomically (folder created); returns the JSON path."""
        tasks = []
        for t in self.tasks.values():
            prims = []
            for p in t.primitives:
                prims.append({"arm": p.arm, "chmm": p.chmm.arrays(), "setpoints": np.asarray(p.setpoints),
                              "setpoint_covariances": np.asarray(p.setpoint_covariances),
                              "full_threshold": float(p.full_threshold),
                              "window_threshold": float(p.window_threshold),
                              "length_m": float(p.length_m), "weight": float(p.weight),
                              "position_noise_m": float(p.position_noise_m)})
            tasks.append({"name": t.name, "n_points": int(t.n_points), "radius_m": float(t.radius_m),
                          "frame": t.frame, "structure": t.structure, "info": dict(t.info),
                          "features": list(t.features), "primitives": prims,
                          **({"layout": t.layout.arrays()} if t.layout is not None else {})})
        jpath, _ = model_paths(path)
        jpath.parent.mkdir(parents=True, exist_ok=True)
        return save_model(path, LIBRARY_FORMAT, LIBRARY_VERSION, {"tasks": tasks})

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "TaskLibrary":
        """Read a library written by :meth:`save`.

        Raises
        ------
        TaskLibraryError
            Missing, corrupt, truncated, mismatched or newer-version files, or a stored model
            that is not a valid CHMM (the message names the file, task and field).
        """
        try:
            body, _ = load_model(path, LIBRARY_FORMAT, LIBRARY_VERSION)
        except TaskLibraryError:
            raise
        except DataFormatError as exc:
            raise TaskLibraryError(str(exc)) from None
        tasks: dict[str, TaskModel] = {}
        where = str(path)
        try:
            for ti, t in enumerate(body["tasks"]):
                prims = []
                for pi, p in enumerate(t["primitives"]):
                    try:
                        chmm = GaussianCHMM.from_arrays(p["chmm"])
                    except InvalidInputError as exc:
                        raise TaskLibraryError(
                            f"{where}: task {t.get('name')!r} primitive {pi}: invalid CHMM ({exc})") from None
                    try:
                        prims.append(PrimitiveModel(
                            str(p["arm"]), chmm, np.asarray(p["setpoints"], float),
                            np.asarray(p["setpoint_covariances"], float),
                            float(p["full_threshold"]), float(p["window_threshold"]),
                            float(p["length_m"]), float(p.get("weight", 1.0)),
                            float(p.get("position_noise_m", 0.0))))
                    except InvalidInputError as exc:
                        raise TaskLibraryError(
                            f"{where}: task {t.get('name')!r} primitive {pi}: {exc}") from None
                try:
                    layout = LayoutStats.from_arrays(t["layout"]) if t.get("layout") is not None else None
                    task = TaskModel(str(t["name"]), tuple(prims), int(t["n_points"]), float(t["radius_m"]),
                                     str(t.get("frame", "absolute")), str(t.get("structure", "ordered")),
                                     dict(t.get("info", {})), tuple(t.get("features", ())), layout)
                except InvalidInputError as exc:
                    raise TaskLibraryError(f"{where}: {exc}") from None
                tasks[task.name] = task
        except TaskLibraryError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise TaskLibraryError(f"{where}: malformed task library ({type(exc).__name__}: {exc})") from None
        return cls(tasks)

    @classmethod
    def load_or_empty(cls, path: str | os.PathLike[str]) -> "TaskLibrary":
        """:meth:`load` if ``LIB.json`` exists, else an empty library."""
        jpath, _ = model_paths(path)
        return cls.load(path) if jpath.exists() else cls()
