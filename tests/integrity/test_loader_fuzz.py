"""Fuzz every loader with mutated real files: only ``SkillTransferError`` subclasses may escape.

Loaders: NPZ and CSV demonstrations (through :func:`skilltransfer.io.load_demonstration`; the
seeds carry every stream the platform stores: pose, orientation, force/torque, gripper angle and
state, joint and actuation streams, label tracks and frames), a
JIGSAWS trial in the dataset's layout (kinematics, transcription or meta file mutated), task
templates, and knowledge bases (the JSON mutated; or the array file mutated with the JSON's
checksum updated so the mutation reaches the array reader instead of stopping at the checksum).

Profiles: the CI profile runs ``FUZZ_CI_TOTAL`` (>= 2,000) cases split over the loaders,
derandomised so CI is reproducible. ``pytest tests/integrity --fuzz`` (or the environment variable
``SKILLTRANSFER_FUZZ=N``) runs N cases in total (100,000 with ``--fuzz``), randomised; set
``SKILLTRANSFER_FUZZ_REPORT=path.json`` to write the per-loader counts of cases and outcomes.
"""

from __future__ import annotations

import collections
import hashlib
import json
import os
import pathlib
import tempfile

import _mutate as mut
import _seeds
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skilltransfer.errors import SkillTransferError

FUZZ_CI_TOTAL = 2100
LOADERS = ("npz", "csv", "jigsaws", "template", "kb_json", "kb_npz")
TOTAL = int(os.environ.get("SKILLTRANSFER_FUZZ", "0") or 0) or FUZZ_CI_TOTAL
BY_HAND = TOTAL != FUZZ_CI_TOTAL
PER_LOADER = -(-TOTAL // len(LOADERS))
PROFILE = settings(max_examples=PER_LOADER, deadline=None, derandomize=not BY_HAND, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                          HealthCheck.filter_too_much, HealthCheck.large_base_example])

ROOT = pathlib.Path(__file__).resolve().parents[2]
TEMPLATES = [ROOT / "examples/templates/three_instrument_knot.toml",
             ROOT / "examples/templates/jigsaws_knot_tying.toml"]
COUNTS: dict[str, collections.Counter] = {k: collections.Counter() for k in LOADERS}


class Seeds:
    def __init__(self) -> None:
        from skilltransfer.io import save_demonstration, save_demonstration_csv

        self.dir = pathlib.Path(tempfile.mkdtemp(prefix="st-fuzz-"))
        self.jigsaws = _seeds.jigsaws_files()
        demo = _seeds.demonstration(self.jigsaws)
        self.npz = save_demonstration(demo, self.dir / "seed.npz").read_bytes()
        self.npz_members = mut.Seed("npz members", _seeds.npz_members(self.npz))
        self.csv_text = save_demonstration_csv(demo, self.dir / "seed.csv").read_text()
        self.csv = mut.Seed("csv", self.csv_text)
        self.templates = [mut.Seed(p.name, p.read_text()) for p in TEMPLATES]
        self.kb_doc, self.kb_npz = _seeds.knowledge_base(TEMPLATES[0], self.dir)
        self.kb_doc_seed = mut.Seed("kb json", self.kb_doc)
        self.kb_members = mut.Seed("kb arrays", _seeds.npz_members(self.kb_npz))
        self.jigsaws_seeds = {k: mut.Seed(k, v) for k, v in self.jigsaws.items()}


@pytest.fixture(scope="module")
def seeds():
    s = Seeds()
    yield s
    report = os.environ.get("SKILLTRANSFER_FUZZ_REPORT")
    summary = {k: dict(c) for k, c in COUNTS.items()}
    summary["_total_cases"] = sum(c["cases"] for c in COUNTS.values())
    summary["_seed_jigsaws"] = s.jigsaws["source"]
    print("\nloader fuzz:", json.dumps(summary))
    if report:
        pathlib.Path(report).write_text(json.dumps(summary, indent=1) + "\n")


def check_only_clean_errors(loader: str, fn, path: pathlib.Path) -> None:
    COUNTS[loader]["cases"] += 1
    try:
        fn(path)
    except SkillTransferError as exc:
        COUNTS[loader][type(exc).__name__] += 1
        msg = str(exc).strip()
        assert "\n" not in msg, f"one line, got {msg}"
        # It names the file (the one loaded or, for a JIGSAWS trial, its transcription/meta file).
        assert path.name in msg or (loader == "jigsaws" and _seeds.TRIAL in msg) \
            or "meta_file_" in msg or path.parent.name in msg, f"the message must name the file: {msg}"
    else:
        COUNTS[loader]["loaded"] += 1


def test_seeds_load(seeds):
    """The unmutated seeds load, so the fuzz explores around valid files."""
    from skilltransfer.io import load_demonstration
    from skilltransfer.scaffolding import KnowledgeBase

    for name, data in (("seed.npz", seeds.npz), ("seed.csv", seeds.csv_text.encode())):
        (seeds.dir / name).write_bytes(data)
        demo = load_demonstration(seeds.dir / name)
        assert demo.arm_names == ["left", "right"]
        # Every stream kind the platform stores is in the seeds, so the fuzz mutates it too.
        assert set(demo.labels) == {"gestures", "phases"} and set(demo.frames) == {"organ"}
        left = demo["left"]
        assert left.joints is not None and left.actuation is not None and left.force is not None
        assert left.gripper_closed is not None and left.orientation is not None
    kin = _seeds.write_jigsaws(seeds.dir / "jig", {k: seeds.jigsaws[k].encode()
                                                   for k in ("kinematics", "transcription", "meta")})
    assert load_demonstration(kin).duration > 2.9
    assert KnowledgeBase.load(seeds.dir / "kb").template.name == "three_instrument_knot"


@PROFILE
@given(data=st.data())
def test_fuzz_npz(seeds, data):
    from skilltransfer.io import load_demonstration

    blob = data.draw(mut.mutated_npz(seeds.npz_members)) if data.draw(st.integers(0, 4)) \
        else mut.Blob(mut._apply_bytes(seeds.npz, data.draw(mut.byte_ops)))
    path = seeds.dir / "fuzz.npz"
    path.write_bytes(blob)
    check_only_clean_errors("npz", load_demonstration, path)


@PROFILE
@given(data=st.data())
def test_fuzz_csv(seeds, data):
    from skilltransfer.io import load_demonstration

    path = seeds.dir / "fuzz.csv"
    path.write_bytes(data.draw(mut.mutated_csv(seeds.csv)))
    check_only_clean_errors("csv", load_demonstration, path)


@PROFILE
@given(data=st.data())
def test_fuzz_jigsaws(seeds, data):
    from skilltransfer.io import load_demonstration

    files = {k: seeds.jigsaws[k].encode() for k in ("kinematics", "transcription", "meta")}
    for key in data.draw(st.lists(st.sampled_from(sorted(files)), min_size=1, max_size=3, unique=True)):
        files[key] = data.draw(mut.mutated_text(seeds.jigsaws_seeds[key]))
    kin = _seeds.write_jigsaws(seeds.dir / "jigfuzz", files)
    check_only_clean_errors("jigsaws", load_demonstration, kin)


@PROFILE
@given(data=st.data())
def test_fuzz_template(seeds, data):
    from skilltransfer.scaffolding import load_template

    path = seeds.dir / "fuzz.toml"
    path.write_bytes(data.draw(mut.mutated_toml(data.draw(st.sampled_from(seeds.templates)))))
    check_only_clean_errors("template", load_template, path)


@PROFILE
@given(data=st.data())
def test_fuzz_knowledge_base_json(seeds, data):
    from skilltransfer.scaffolding import KnowledgeBase

    d = seeds.dir / "kbj"
    d.mkdir(exist_ok=True)
    (d / seeds.kb_doc["npz"]).write_bytes(seeds.kb_npz)
    (d / "kb.json").write_bytes(data.draw(mut.mutated_json_bytes(seeds.kb_doc_seed)))
    check_only_clean_errors("kb_json", KnowledgeBase.load, d / "kb.json")


@PROFILE
@given(data=st.data())
def test_fuzz_knowledge_base_arrays(seeds, data):
    from skilltransfer.scaffolding import KnowledgeBase

    d = seeds.dir / "kbn"
    d.mkdir(exist_ok=True)
    blob = data.draw(mut.mutated_npz(seeds.kb_members))
    (d / seeds.kb_doc["npz"]).write_bytes(blob)
    doc = dict(seeds.kb_doc, npz_sha256=hashlib.sha256(blob).hexdigest())
    (d / "kb.json").write_text(json.dumps(doc))
    check_only_clean_errors("kb_npz", KnowledgeBase.load, d / "kb.json")
