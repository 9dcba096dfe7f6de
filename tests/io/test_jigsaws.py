"""JIGSAWS loaders on files generated in the dataset's format."""

import numpy as np
import pytest

from skilltransfer import io
from skilltransfer.errors import DataFormatError


def test_format_constants_are_the_published_layout():
    # Gao et al. 2014: 76 columns at 30 Hz, four 19-column blocks (master left, master right,
    # slave left, slave right). The literals here and below are the oracle; code and fixtures
    # use the constants of skilltransfer.io.
    assert io.JIGSAWS_RATE_HZ == 30.0
    assert io.JIGSAWS_BLOCK_COLUMNS == 19 and io.JIGSAWS_COLUMNS == 76
    assert io.JIGSAWS_ARMS == {"master_left": 0, "master_right": 19, "left": 38, "right": 57}
    assert list(io.JIGSAWS_ARMS) == ["master_left", "master_right", "left", "right"]


def test_trial_with_transcription_and_meta(jigsaws, tmp_path):
    kin = jigsaws.write_trial(tmp_path)
    demo = io.load_demonstration(kin)
    assert demo.arm_names == ["left", "right"]
    rows = jigsaws.kinematics_rows()
    left = demo["left"]
    np.testing.assert_allclose(left.position, rows[:, 38:41], rtol=1e-6)  # slave-left block (6 digits in the file)
    np.testing.assert_allclose(demo["right"].gripper_angle, rows[:, 57 + 18], rtol=1e-6)
    np.testing.assert_allclose(left.orientation.reshape(-1, 9), rows[:, 41:50], atol=1e-6)
    assert left.sample_rate == pytest.approx(30.0)
    g = demo.labels["gestures"]  # frames 1..30 cover [0, 1) s at 30 Hz; gestures touch
    assert g.labels == ("G1", "G12", "G13") and "gestures" not in demo.metadata
    np.testing.assert_allclose(g.start, [0.0, 1.0, 2.0], atol=1e-15)
    np.testing.assert_allclose(g.end, [1.0, 2.0, 3.0], atol=1e-15)
    assert demo.metadata["skill_level"] == "E" and demo.metadata["grs_total"] == 25
    assert demo.metadata["grs_elements"] == [4, 5, 4, 4, 4, 4]
    assert demo.metadata["task"] == "Knot_Tying"


def test_master_arms_and_rotation_rounding(jigsaws, tmp_path):
    kin = jigsaws.write_trial(tmp_path, noise=1e-3)
    demo = io.load_jigsaws_kinematics(kin, include_master=True)
    assert demo.arm_names == ["master_left", "master_right", "left", "right"]
    R = demo["left"].orientation
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    assert 0 < demo.metadata["rotation_correction_max"] < 0.01


def test_kinematics_alone_outside_dataset_layout(jigsaws, tmp_path):
    p = tmp_path / "trial.txt"
    np.savetxt(p, jigsaws.kinematics_rows(10))
    demo = io.load_demonstration(p)
    assert not demo.labels and "gestures" not in demo.metadata
    assert demo["left"].n_samples == 10


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda lines: lines[:2] + [" ".join(lines[2].split()[:75])] + lines[3:], r"line 3: expected 76 columns, got 75"),
        (lambda lines: lines[:4] + [lines[4].replace(lines[4].split()[5], "abc", 1)] + lines[5:], r"line 5: not a number: 'abc'"),
        (lambda lines: [], r"empty file"),
        (lambda lines: lines[:1], r"needs at least 2 frames"),
    ],
)
def test_malformed_kinematics(jigsaws, tmp_path, mutate, message):
    p = tmp_path / "bad.txt"
    np.savetxt(p, jigsaws.kinematics_rows(10))
    p.write_text("\n".join(mutate(p.read_text().splitlines())) + "\n")
    with pytest.raises(DataFormatError, match=message) as info:
        io.load_demonstration(p)
    assert "bad.txt" in str(info.value)


def test_rotation_far_from_orthonormal_is_refused(jigsaws, tmp_path):
    rows = jigsaws.kinematics_rows(10)
    rows[3, 41:50] = np.arange(9)
    p = tmp_path / "rot.txt"
    np.savetxt(p, rows)
    with pytest.raises(DataFormatError, match=r"line 4: arm 'left' rotation matrix is not a rotation"):
        io.load_demonstration(p)


@pytest.mark.parametrize(
    "text, message",
    [("1 30 G1\n31 x G2\n", "line 2: frame numbers must be integers"),
     ("1 30 Gx\n", "line 1: expected 'start_frame end_frame G<k>'"),
     ("30 1 G1\n", "bad frame range"), ("", "empty transcription")],
)
def test_malformed_transcription(jigsaws, tmp_path, text, message):
    p = tmp_path / "t.txt"
    p.write_text(text)
    with pytest.raises(DataFormatError, match=message):
        io.load_jigsaws_transcription(p)


@pytest.mark.parametrize(
    "text, message",
    [("T1\tX\t10\t1\t1\t1\t1\t1\t1\n", "skill level must be one of"),
     ("T1\tE\t10\t1\t1\n", "expected 9 fields"), ("T1\tE\tten\t1\t1\t1\t1\t1\t1\n", "must be integers")],
)
def test_malformed_meta(jigsaws, tmp_path, text, message):
    p = tmp_path / "meta_file_X.txt"
    p.write_text(text)
    with pytest.raises(DataFormatError, match=message):
        io.load_jigsaws_meta(p)
