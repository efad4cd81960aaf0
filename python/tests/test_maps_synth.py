"""maps / query / synth / metrics, against `posemap maps`, `query --json`, `synth --json` and `metrics --json`."""

import json

import numpy as np
import pytest

import posemap
from conftest import RTOL, SAMPLE_FILES, assert_same

GRID = 24  # small: the maps' numbers, not their pictures
KEYS = ["frame:walk:0", "frame:jump_down:40"]


@pytest.fixture(scope="module")
def pose_maps(model):
    return posemap.maps(model, grid=GRID)


def test_maps_shapes(pose_maps, model):
    m = pose_maps
    assert m["parts"] == ["right_leg", "left_leg", "right_arm", "left_arm", "body"]
    for k in ("d", "b", "level"):
        assert m[k].shape == (5, GRID, GRID)
    assert m["height"].shape == (GRID, GRID)
    assert m["captured_level"].shape == (model.rows, 5)
    assert m["level"].min() >= 1 and m["level"].max() <= 5
    assert 0 <= m["b"].min() and m["b"].max() <= 255
    x0, x1, y0, y1 = m["box"]
    assert (x0, x1) == (model.latent[:, 0].min(), model.latent[:, 0].max())
    # The height grid is h(x) at the cells (row iy, column ix).
    assert m["height"][2, 5] == pytest.approx(
        model.height([x0 + 5 * (x1 - x0) / (GRID - 1), y0 + 2 * (y1 - y0) / (GRID - 1)])[0], rel=1e-9)


def test_maps_equal_the_cli_files(cli, model_file, pose_maps, tmp_path):
    path, _ = model_file
    cli("maps", path, "--base", "mean", "--grid", GRID, "--size", 64, "-o", tmp_path / "maps")
    j = json.loads((tmp_path / "maps" / "maps.json").read_text())
    np.testing.assert_allclose(np.array(j["height"]), pose_maps["height"].ravel(), rtol=RTOL)
    for p, part in enumerate(pose_maps["parts"]):
        for k in ("d", "b"):
            np.testing.assert_allclose(np.array(j["maps"][part][k]), pose_maps[k][p].ravel(), rtol=RTOL, atol=1e-9,
                                       err_msg=f"{part}.{k}")
        np.testing.assert_array_equal(np.array(j["maps"][part]["level"]), pose_maps["level"][p].ravel())
    assert j["box"] == dict(zip(("x0", "x1", "y0", "y1"), pose_maps["box"]))


def test_query_answers(model):
    a = posemap.query(model, [0, 0, 0, 0, 2], grid=GRID, threshold="none")
    assert a["candidates"], a
    c = a["candidates"][0]
    assert c["level"]["body"] == 2
    b = posemap.query(model, "L0,L0,L0,L0,L2", grid=GRID, threshold="none")
    assert a == b
    with pytest.raises(posemap.Error, match="label"):
        posemap.query(model, "L1,L2", grid=GRID)


def test_query_equals_the_cli(cli, model_file):
    path, m = model_file
    for labels in ("L5,L5,L1,L1,L5", "L0,L0,L0,L0,L3"):
        out = cli("query", path, "--labels", labels, "--grid", GRID, "--json", json_out=True)
        ours = posemap.query(m, labels, grid=GRID)
        # Captured poses of equal h (the samples' repeated gait cycles) come
        # in either order as the last bits of h fall.
        for a in (ours, out):
            a["captured"].sort(key=lambda p: (-round(p["height"], 6), p["clip"], p["index"]))
        assert_same(ours, out)


def test_synth_clip_and_report(model, tmp_path):
    clip, report = posemap.synth(model, KEYS, name="walk_to_jump")
    assert clip.name == "walk_to_jump" and clip.frames.shape[1] == 57 and len(clip) > 10
    assert report["frames"] == len(clip)
    assert np.isfinite(clip.frames).all()
    with pytest.raises(posemap.Error, match="at least two keys"):
        posemap.synth(model, KEYS[:1])
    with pytest.raises(posemap.Error, match="far outside the latent box"):
        posemap.synth(model, ["x:1e6,0", KEYS[0]])


def test_synth_equals_the_cli(cli, model_file, tmp_path):
    path, m = model_file
    for source in ("captured", "model"):
        out = tmp_path / f"s_{source}.bvh"
        j = cli("synth", path, "--key", KEYS[0], "--key", KEYS[1], "--source", source, "-o", out, "--json",
                json_out=True)
        clip, report = posemap.synth(m, KEYS, source=source, name=out.stem)
        from_cli = posemap.read_bvh(str(out))
        assert from_cli.frames.shape == clip.frames.shape
        np.testing.assert_allclose(from_cli.frames, clip.frames, rtol=RTOL, atol=1e-6)
        j.pop("output")
        assert_same(report, j)


def test_metrics(model):
    clip, _ = posemap.synth(model, KEYS)
    refs = [posemap.read_bvh(str(f)) for f in SAMPLE_FILES[:2]]
    r = posemap.metrics(clip, refs)
    assert isinstance(r, dict) and r
    alone = posemap.metrics(refs[0])
    assert alone != r


def test_metrics_equal_the_cli(cli, model, tmp_path):
    clip, _ = posemap.synth(model, KEYS, name="s")
    posemap.write_bvh(clip, str(tmp_path / "s.bvh"))
    j = cli("metrics", tmp_path / "s.bvh", "--reference", SAMPLE_FILES[0], "--json", json_out=True)
    j.pop("clip"), j.pop("references")
    assert_same(posemap.metrics(clip, [posemap.read_bvh(str(SAMPLE_FILES[0]))]), j)
