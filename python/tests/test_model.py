"""Model.predict / height / infer_new / reconstruct, against the CLI's project and reconstruct."""

import numpy as np
import pytest

import posemap
from conftest import RTOL, SAMPLE_FILES


def test_predict_has_gpys_shapes(model):
    X = model.latent[:7]
    mean, var = model.predict(X)
    assert mean.shape == (7, model.features) and var.shape == (7, 1)
    assert (var > 0).all()
    # A single point as a 1-D array is one row.
    m1, v1 = model.predict(X[0])
    np.testing.assert_allclose(m1[0], mean[0], rtol=1e-12, atol=1e-12)  # GEMV against GEMM: last bits
    with pytest.raises(posemap.Error, match="2 column"):
        model.predict(np.zeros((3, 5)))


def test_height_is_highest_near_the_data(model):
    h_data = model.height(model.latent)
    far = model.latent.max(axis=0) + 10 * np.ptp(model.latent, axis=0)
    assert h_data.shape == (model.rows,)
    assert h_data.min() > model.height(far[None, :])[0]


def test_reconstruct_is_a_clip_near_the_training_frames(model, clips):
    rec = model.reconstruct(model.latent[:20], name="rec")
    assert isinstance(rec, posemap.Clip) and rec.name == "rec"
    assert rec.frames.shape == (20, clips[0].skeleton.channel_count)
    # f(x_i) is close to the captured pose i: joint positions within a few cm
    # (the root's horizontal travel aside: pelvis at the origin).
    p_rec, p_cap = rec.positions(), clips[0].positions()[:20]
    p_rec -= p_rec[:, :1]
    p_cap -= p_cap[:, :1]
    assert np.abs(p_rec - p_cap).mean() < 3.0


def test_reconstruct_equals_the_cli(cli, model_file, tmp_path):
    path, m = model_file
    x = m.latent[10]
    out = tmp_path / "r.bvh"
    cli("reconstruct", path, "--at", f"{x[0]!r},{x[1]!r}", "-o", out)
    np.testing.assert_allclose(posemap.read_bvh(str(out)).frames, m.reconstruct(x).frames, rtol=RTOL, atol=1e-9)


def test_infer_new_of_training_frames_lands_near_them(model, clips):
    X, var = model.infer_new(clips[0])
    assert X.shape == (len(clips[0]), 2) and var.shape == (len(clips[0]), 1)
    d = np.linalg.norm(X - model.latent[: len(clips[0])], axis=1)
    assert np.median(d) < 0.1 * np.ptp(model.latent, axis=0).max()
    # Frames (every row kept) give the same points as the clip.
    X2, _ = model.infer_new(clips[0].frames)
    np.testing.assert_allclose(X2, X, atol=1e-6)


def test_infer_new_equals_the_cli_project(cli, model_file):
    path, m = model_file
    out = cli("project", path, SAMPLE_FILES[1], "--json", json_out=True)
    X, var = m.infer_new(posemap.read_bvh(str(SAMPLE_FILES[1])))
    np.testing.assert_allclose(np.array([f["latent"] for f in out["frames"]]), X, rtol=RTOL, atol=1e-6)
    np.testing.assert_allclose(np.array([f["variance"] for f in out["frames"]]), var[:, 0], rtol=1e-5)  # at points within RTOL


def test_infer_new_refuses_another_width(model):
    with pytest.raises(posemap.Error, match="57 column"):
        model.infer_new(np.zeros((4, 10)))


def test_a_binary_model_is_a_numpy_archive(model, tmp_path):
    # Model.save("*.npz") writes the binary form: numpy reads its arrays as
    # they are, and posemap loads it back to the same model.
    path = tmp_path / "model.npz"
    model.save(str(path))
    with np.load(path) as z:
        names = set(z.files)
        assert "model.json" in names
        latent = [z[n] for n in names if n != "model.json" and z[n].shape == model.latent.shape]
    assert any(np.array_equal(a, model.latent) for a in latent)
    again = posemap.Model.load(str(path))
    np.testing.assert_array_equal(again.latent, model.latent)
