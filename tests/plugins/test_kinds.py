"""Open plugin kinds, abstract-method checks, the segmenter and guidance contracts."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pytest

from skilltransfer import ArmRecording, Demonstration
from skilltransfer.errors import PluginError
from skilltransfer.plugins import KINDS, GuidanceLaw, Registry, Segment, Segmenter, SetpointSet, plugin_kind


def test_a_new_kind_is_declared_next_to_its_base_class():
    @plugin_kind("test_widgets", group="skilltransfer.test_widgets")
    class Widget(ABC):
        @abstractmethod
        def run(self) -> int: ...

    class Good(Widget):
        def run(self) -> int:
            return 1

    class Incomplete(Widget):
        pass

    try:
        reg = Registry()
        assert "test_widgets" in reg.kinds()
        reg.register("test_widgets", "good", Good)
        assert reg.create("test_widgets", "good").run() == 1
        with pytest.raises(PluginError, match=r"does not implement run of Widget"):
            reg.register("test_widgets", "bad", Incomplete)
        with pytest.raises(PluginError, match="already declared"):
            plugin_kind("test_widgets")(type("Other", (ABC,), {}))
    finally:
        KINDS.pop("test_widgets")


def test_incomplete_entry_point_plugin_is_reported_broken(tmp_path, monkeypatch):
    import importlib.metadata as md

    class FakeDist:
        metadata = {"Name": "half-done"}
        entry_points = [md.EntryPoint("half", "tests_half_tasklet:Half", "skilltransfer.tasklets")]

    (tmp_path / "tests_half_tasklet.py").write_text(
        "from skilltransfer.plugins import Tasklet\n"
        "class Half(Tasklet):\n"
        "    name = 'half'\n"
        "    def extract_features(self, primitive, reference=None):\n"
        "        return {}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(md, "distributions", lambda: [FakeDist()])
    reg = Registry()
    with pytest.raises(PluginError, match=r"incomplete: does not implement instantiate of Tasklet"):
        reg.get("tasklets", "half")
    ok, failed = reg.load_all("tasklets")
    assert not ok and failed[0].name == "half" and "instantiate" in failed[0].error


class _Halves(Segmenter):
    """Learns a split time from demonstrations: the mean mid-time."""

    name = "halves"

    def fit(self, demonstrations):
        self.t_split_ = float(np.mean([d.duration / 2 for d in demonstrations]))
        return self

    def segment(self, arm):
        k = int(np.searchsorted(arm.time, self.t_split_))
        return [Segment(0, k, float(arm.time[0]), float(arm.time[k - 1]), "first"),
                Segment(k, arm.n_samples, float(arm.time[k]), float(arm.time[-1]), "second")]


def test_segmenter_fit_multi_arm_and_label_track():
    t = np.arange(0.0, 2.0, 0.1)
    arm = ArmRecording(time=t, position=np.zeros((len(t), 3)))
    demo = Demonstration({"left": arm, "right": arm})
    seg = _Halves().fit([demo])
    assert seg.t_split_ == pytest.approx(0.95)
    per_arm = seg.segment_demonstration(demo)
    assert set(per_arm) == {"left", "right"}
    track = seg.to_label_track(per_arm["left"], arm)
    assert track.name == "halves" and track.labels == ("first", "second")
    assert track.end[0] == track.start[1] == pytest.approx(1.0)  # consecutive segments touch
    labelled = demo.with_labels(halves=track)
    assert labelled.labels["halves"].at(1.5) == "second"


def test_guidance_batch_force_is_derived_from_tick():
    class Spring(GuidanceLaw):
        name = "spring"
        max_force_n = 1.0

        def tick(self, t_s, position, velocity, setpoints):
            from skilltransfer.plugins import saturate

            return saturate(10.0 * (setpoints.positions[0] - position), self.max_force_n)

    f = Spring().force(np.array([[0.05, 0, 0], [0.5, 0, 0]]), SetpointSet([[0.0, 0, 0]]))
    np.testing.assert_allclose(f, [[-0.5, 0, 0], [-1.0, 0, 0]], atol=1e-15)
    with pytest.raises(AttributeError, match="immutable"):
        SetpointSet([[0.0, 0, 0]]).positions = np.zeros((1, 3))


def test_old_instantiate_signature_is_reported_broken_at_load(tmp_path, monkeypatch):
    """A tasklet written against 0.1 (no conditions=/reference= keywords) is listed as broken by
    the registry, not discovered only when a template uses it."""
    import importlib.metadata as md

    class FakeDist:
        metadata = {"Name": "old-style"}
        entry_points = [md.EntryPoint("old", "tests_old_tasklet:Old", "skilltransfer.tasklets")]

    (tmp_path / "tests_old_tasklet.py").write_text(
        "from skilltransfer.plugins import Tasklet\n"
        "class Old(Tasklet):\n"
        "    name = 'old'\n"
        "    def extract_features(self, primitive, reference=None):\n"
        "        return {}\n"
        "    def instantiate(self, features, T_world_task, rate_hz):\n"
        "        raise NotImplementedError\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(md, "distributions", lambda: [FakeDist()])
    ok, failed = Registry().load_all("tasklets")
    assert not ok and failed[0].name == "old"
    assert "conditions=None, reference=None" in failed[0].error
