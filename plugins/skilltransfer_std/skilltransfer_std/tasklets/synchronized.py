"""Synchronised movement tasklet (knot-tying paper, "Feature extraction": synchronized movement).

While the right gripper moves to the loose end, the left must imitate it so the thread is not
damaged. The points of the reference arm's 2-D primitive are mapped onto this arm's points by a
similarity transform A = [[f R, t], [0, 1]] (eq. 7) found from the SVD of their
cross-covariance (eqs. 8–12, Umeyama), including the reflection case. Both primitives are
resampled to the same number of points at uniform time, so point i of one corresponds to point
i of the other. Instantiation applies the transform to the reference's instantiated trajectory,
sample by sample, so the two arms move in lockstep.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from skilltransfer import ArmRecording
from skilltransfer.errors import InvalidInputError
from skilltransfer.plugins import Conditions, Tasklet
from skilltransfer.plugins.tasklet import feature_array, feature_scalar
from skilltransfer.scaffolding import (
    project_to_rotation,
    resample_uniform_time,
    similarity_transform,
)
from skilltransfer.validation import check_array, check_positive


class SynchronizedTasklet(Tasklet):
    """Follows another arm's primitive through a learned similarity transform.

    Parameters
    ----------
    n_points : int
        Points per primitive used for the correspondence.
    max_rms_m : float
        Largest accepted residual of the similarity fit [m]; a larger one means this arm did not
        imitate the reference and the demonstration is rejected.

    Features (task frame): ``scale`` f, ``rotation`` (3, 3) R, ``translation`` (3,) t [m],
    ``rms_m`` and ``reflection_fixed`` (1.0 when det C < 0 needed the sign flip).
    """

    name = "synchronized"
    needs_reference = True
    generator = "similarity transform of the reference"

    def __init__(self, n_points: int = 64, max_rms_m: float = 0.004) -> None:
        if int(n_points) < 3:
            raise InvalidInputError(f"n_points: need at least 3, got {n_points!r}")
        self.n_points = int(n_points)
        self.max_rms_m = check_positive(max_rms_m, "max_rms_m")

    def extract_features(self, primitive: ArmRecording,
                         reference: Mapping[str, Any] | None = None) -> dict[str, Any]:
        if reference is None:
            raise InvalidInputError("synchronized tasklet: needs the reference primitive it follows")
        if primitive.n_samples < 3:
            raise InvalidInputError("synchronized tasklet: primitive needs at least 3 samples")
        rec = reference.get("recording")
        if isinstance(rec, ArmRecording):
            q_src = rec.position if rec.dim == 3 else np.column_stack([rec.position, np.zeros(rec.n_samples)])
            _, q = resample_uniform_time(rec.time, q_src, self.n_points)
        elif "points" in reference:
            q0 = check_array(reference["points"], "reference.points", ndim=2)
            idx = np.linspace(0, len(q0) - 1, self.n_points)
            q = np.stack([np.interp(idx, np.arange(len(q0)), q0[:, j]) for j in range(3)], axis=1)
        else:
            raise InvalidInputError("synchronized tasklet: reference has neither a recording nor points")
        p_src = primitive.position if primitive.dim == 3 else np.column_stack(
            [primitive.position, np.zeros(primitive.n_samples)])
        _, p = resample_uniform_time(primitive.time, p_src, self.n_points)
        try:
            sim = similarity_transform(p, q)
        except InvalidInputError as exc:
            raise InvalidInputError(f"synchronized tasklet: {exc}") from None
        if sim.rms_m > self.max_rms_m:
            raise InvalidInputError(
                f"synchronized tasklet: this arm does not imitate its reference; similarity fit "
                f"residual {sim.rms_m * 1e3:.2f} mm rms exceeds max_rms_m = {self.max_rms_m * 1e3:.2f} mm")
        return {"scale": sim.scale, "rotation": sim.rotation, "translation": sim.translation,
                "rms_m": sim.rms_m, "reflection_fixed": float(sim.reflection_fixed),
                "duration_s": primitive.duration}

    def merge_features(self, features: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        out = super().merge_features(features)
        # The mean of rotation matrices is no rotation; project it back onto SO(3).
        out["rotation"] = project_to_rotation(out["rotation"])
        return out

    def instantiate(self, features: Mapping[str, Any], T_world_task: np.ndarray, rate_hz: float, *,
                    conditions: Conditions | None = None, reference: ArmRecording | None = None) -> ArmRecording:
        if reference is None:
            raise InvalidInputError("synchronized tasklet: instantiate needs the reference's trajectory")
        f = feature_scalar(features, "scale", positive=True)
        R = feature_array(features, "rotation", shape=(3, 3))
        t = feature_array(features, "translation", shape=(3,))
        T = check_array(T_world_task, "T_world_task", shape=(4, 4))
        check_positive(rate_hz, "rate_hz")
        # Reference (world) -> task frame -> similarity -> world.
        Rw, pw = T[:3, :3], T[:3, 3]
        q_task = (reference.position - pw) @ Rw
        p_task = f * q_task @ R.T + t
        return ArmRecording(time=reference.time.copy(), position=p_task @ Rw.T + pw)
