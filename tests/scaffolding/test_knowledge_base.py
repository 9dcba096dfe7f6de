"""Knowledge-base storage: round trip, and clear errors for damaged files."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from _knot_fixture import make_demo
from skilltransfer.scaffolding import (
    FORMAT_VERSION,
    KnowledgeBase,
    KnowledgeBaseError,
    learn_task,
    load_template,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kb():
    tpl = load_template(ROOT / "examples/templates/three_instrument_knot.toml")
    res = learn_task(tpl, [make_demo(s) for s in range(3)] + [make_demo(9, variant="helix")])
    assert res.knowledge_base is not None
    return res.knowledge_base


def _equal(a, b):
    if isinstance(a, dict):
        assert set(a) == set(b)
        for k in a:
            _equal(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _equal(x, y)
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    else:
        assert a == b


def test_round_trip(kb, tmp_path):
    jpath, npath = kb.save(tmp_path / "knot")
    assert jpath.name == "knot.json" and npath.name.startswith("knot.") and npath.suffix == ".npz"  # content-addressed
    back = KnowledgeBase.load(tmp_path / "knot.json")
    _equal(kb.features, back.features)
    _equal(kb.demo_features, back.demo_features)
    _equal(kb.timing, back.timing)
    assert back.demonstrations == kb.demonstrations
    assert back.template.source == kb.template.source
    assert back.general == kb.general
    assert back.n_accepted == 3
    doc = json.loads(jpath.read_text())
    assert doc["format_version"] == FORMAT_VERSION
    assert "general" in doc["document"] and "features" in doc["document"]  # general and task-specific parts


def test_general_part_names_the_generators(kb):
    assert set(kb.general) == {"linear", "planar", "synchronized", "force"}
    assert kb.general["planar"]["generator"] in ("fluid", "spline")
    assert kb.general["linear"]["distribution"] == "skilltransfer-std"


def test_truncated_json(kb, tmp_path):
    jpath, _ = kb.save(tmp_path / "kb")
    jpath.write_bytes(jpath.read_bytes()[: len(jpath.read_bytes()) // 2])
    with pytest.raises(KnowledgeBaseError, match="corrupt or truncated"):
        KnowledgeBase.load(jpath)


def test_truncated_npz(kb, tmp_path):
    jpath, npath = kb.save(tmp_path / "kb")
    npath.write_bytes(npath.read_bytes()[:100])
    with pytest.raises(KnowledgeBaseError, match="does not match"):
        KnowledgeBase.load(jpath)


def test_corrupt_npz_with_matching_checksum(kb, tmp_path):
    jpath, npath = kb.save(tmp_path / "kb")
    junk = b"not a zip file at all"
    npath.write_bytes(junk)
    import hashlib

    doc = json.loads(jpath.read_text())
    doc["npz_sha256"] = hashlib.sha256(junk).hexdigest()
    jpath.write_text(json.dumps(doc))
    with pytest.raises(KnowledgeBaseError, match="unreadable arrays"):
        KnowledgeBase.load(jpath)


def test_newer_version(kb, tmp_path):
    jpath, _ = kb.save(tmp_path / "kb")
    doc = json.loads(jpath.read_text())
    doc["format_version"] = FORMAT_VERSION + 1
    jpath.write_text(json.dumps(doc))
    with pytest.raises(KnowledgeBaseError, match="newer than this skilltransfer"):
        KnowledgeBase.load(jpath)


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d.pop("format"), "not a skilltransfer.knowledge_base file"),
    (lambda d: d["document"].pop("features"), "missing"),
    (lambda d: d.__setitem__("format_version", "1"), "format_version"),
    (lambda d: d["document"].__setitem__("template_source", "[task]\nname = 1\n"), "stored template is invalid"),
    (lambda d: d["document"]["features"].__setitem__("ghost", {}), "lacks"),
    (lambda d: d["document"]["features"].__setitem__("pull_needle", "oops"), "feature tables"),
    (lambda d: d["document"].__setitem__("features", [1, 2]), "'features' must be a JSON object"),
])
def test_inconsistent_documents(kb, tmp_path, mutate, match):
    jpath, _ = kb.save(tmp_path / "kb")
    doc = json.loads(jpath.read_text())
    mutate(doc)
    jpath.write_text(json.dumps(doc))
    with pytest.raises(KnowledgeBaseError, match=match):
        KnowledgeBase.load(jpath)


def test_missing_files(kb, tmp_path):
    with pytest.raises(KnowledgeBaseError, match="nothing.json: no such file"):
        KnowledgeBase.load(tmp_path / "nothing")
    jpath, npath = kb.save(tmp_path / "kb")
    npath.unlink()
    with pytest.raises(KnowledgeBaseError, match="is missing"):
        KnowledgeBase.load(jpath)


def test_failed_save_leaves_the_old_file(kb, tmp_path, monkeypatch):
    jpath, npath = kb.save(tmp_path / "kb")
    before = jpath.read_bytes(), npath.read_bytes()
    import skilltransfer.storage as S
    from skilltransfer.errors import DataFormatError

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(S, "atomic_write_text", boom)
    with pytest.raises(DataFormatError, match="cannot write"):
        kb.save(tmp_path / "kb")
    # The arrays go to a content-addressed file of their own; the old JSON and its arrays stand.
    # (tests/integrity/test_knowledge_base_storage.py changes the arrays between the saves.)
    assert jpath.read_bytes() == before[0]
    KnowledgeBase.load(jpath)
    assert not list(tmp_path.glob(".*.tmp"))
