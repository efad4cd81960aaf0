"""read_bvh / write_bvh / Clip on the samples and the shared clips."""

import pathlib

import numpy as np
import pytest

import posemap
from conftest import MOCAP, SAMPLE_FILES


def test_read_sample_walk():
    c = posemap.read_bvh(str(SAMPLE_FILES[0]))
    assert c.name == "walk"
    assert c.frames.dtype == np.float64
    assert c.frames.shape == (99, 57)
    assert c.skeleton.channel_count == 57
    assert c.frame_time == pytest.approx(1 / 30)
    s = c.skeleton
    assert s.parents[0] == -1 and all(s.parents[1:] < np.arange(1, len(s)))  # parents come first
    assert s.offsets.shape == (len(s), 3)
    assert s.channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    assert s.rotation_orders[0] == "ZXY"
    assert sum(len(ch) for ch in s.channels) == 57
    assert s.find(s.names[3]) == 3


def test_samples_equal_the_generated_ones():
    generated = posemap.sample_clips()
    assert [c.name for c in generated] == ["walk", "jump_down", "climb_ladder"]
    for f, g in zip(SAMPLE_FILES, generated):
        np.testing.assert_array_equal(posemap.read_bvh(str(f)).frames, g.frames)


def test_positions_are_forward_kinematics():
    c = posemap.read_bvh(str(SAMPLE_FILES[0]))
    p = c.positions()
    assert p.shape == (99, len(c.skeleton), 3)
    # The root's world position is its position channels (plus its OFFSET).
    np.testing.assert_allclose(p[:, 0, :], c.frames[:, :3] + c.skeleton.offsets[0], atol=1e-9)
    # Bone lengths do not change from frame to frame.
    child = 1
    bone = np.linalg.norm(p[:, child] - p[:, c.skeleton.parents[child]], axis=1)
    np.testing.assert_allclose(bone, np.linalg.norm(c.skeleton.offsets[child]), rtol=1e-9)


def test_write_reads_back_the_same_bytes(tmp_path):
    out = tmp_path / "walk.bvh"
    c = posemap.read_bvh(str(SAMPLE_FILES[0]))
    posemap.write_bvh(c, str(out))
    assert out.read_bytes() == SAMPLE_FILES[0].read_bytes()
    assert posemap.format_bvh(c) == SAMPLE_FILES[0].read_text()


def test_frames_view_writes_through_and_keeps_its_shape(tmp_path):
    c = posemap.read_bvh(str(SAMPLE_FILES[1]))
    view = c.frames
    view[0, 1] += 10.0
    assert c.frames[0, 1] == view[0, 1]
    c.frames = np.zeros(view.shape)
    assert not view.any()  # copied in place: the old view sees it
    with pytest.raises(posemap.Error, match="with_frames"):
        c.frames = np.zeros((3, 57))
    short = c.with_frames(np.ones((3, 57)))
    assert short.frames.shape == (3, 57) and len(c) == 97
    posemap.write_bvh(short, str(tmp_path / "short.bvh"))
    np.testing.assert_array_equal(posemap.read_bvh(str(tmp_path / "short.bvh")).frames, np.ones((3, 57)))


def test_malformed_bvh_raises_error_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n")
    with pytest.raises(posemap.Error) as e:
        posemap.read_bvh(str(bad))
    assert isinstance(e.value, RuntimeError) and isinstance(e.value, ValueError)
    assert "bad.bvh:4" in str(e.value), str(e.value)
    with pytest.raises(posemap.Error, match="nothing.bvh"):
        posemap.read_bvh(str(tmp_path / "nothing.bvh"))


def test_cli_samples_equal_python_samples(cli, tmp_path):
    cli("samples", "-o", tmp_path)
    for g in posemap.sample_clips():
        assert (tmp_path / f"{g.name}.bvh").read_text() == posemap.format_bvh(g)


SHARED = sorted(MOCAP.glob("*/*.bvh")) if MOCAP.is_dir() else []


@pytest.mark.skipif(not SHARED, reason=f"no shared clips in {MOCAP}")
@pytest.mark.parametrize("path", SHARED[:6], ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shared_clip_round_trip(path, tmp_path):
    c = posemap.read_bvh(str(path))
    assert c.frames.shape == (c.frame_count, c.skeleton.channel_count)
    p = c.positions()
    assert p.shape == (c.frame_count, len(c.skeleton), 3) and np.isfinite(p).all()
    out = tmp_path / path.name
    posemap.write_bvh(c, str(out))
    again = posemap.read_bvh(str(out))
    np.testing.assert_array_equal(again.frames, c.frames)
    assert again.skeleton.names == c.skeleton.names
