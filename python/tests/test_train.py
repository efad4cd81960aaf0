"""posemap.train, the callback, Ctrl-C, Model.save / Model.load against the CLI's files."""

import json
import os
import signal

import numpy as np
import pytest

import posemap
from conftest import ITERATIONS, RTOL, SAMPLE_FILES


def test_trained_model(model, clips):
    rows = sum(len(c) for c in clips)
    assert model.latent.shape == (rows, 2) and model.latent.dtype == np.float64
    assert model.kind == "dense" and model.has_motion
    assert [s["name"] for s in model.segments] == ["walk", "jump_down", "climb_ladder"]
    t = model.training
    assert t["iterations"] == ITERATIONS and t["objective"] < t["initial_objective"]


def test_latent_is_a_view_not_a_copy(model):
    a, b = model.latent, model.latent
    assert np.shares_memory(a, b) and not a.flags.writeable


def test_callback_sees_progress_and_stops(clips):
    seen = []

    def progress(iteration, objective):
        seen.append((iteration, objective))
        return iteration < 5

    m = posemap.train(clips, iterations=50, callback=progress)
    assert [i for i, _ in seen] == [1, 2, 3, 4, 5]
    assert seen[-1][1] <= seen[0][1]
    assert m.training["iterations"] == 5 and m.training["stop_reason"] != "max_iterations"


def test_ctrl_c_raises_keyboard_interrupt_with_the_model(clips):
    def interrupt(iteration, objective):
        if iteration == 3:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C: Python's handler raises KeyboardInterrupt
        return True

    with pytest.raises(KeyboardInterrupt) as e:
        posemap.train(clips, iterations=50, callback=interrupt)
    kept = e.value.model
    assert isinstance(kept, posemap.Model)
    assert 3 <= kept.training["iterations"] <= 4  # stopped at the next check, not after 50
    assert np.isfinite(kept.latent).all()


def test_callback_exception_propagates(clips):
    def boom(iteration, objective):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        posemap.train(clips, iterations=5, callback=boom)


def test_bad_options_raise_error(clips):
    with pytest.raises(posemap.Error, match="latent_dim=0"):
        posemap.train(clips, latent_dim=0)
    with pytest.raises(posemap.Error, match="dynamics"):
        posemap.train(clips, model="sparse", dynamics="1", iterations=1)
    with pytest.raises(posemap.Error):
        posemap.train(clips, encoding="quaternions", iterations=1)


def test_matrix_model_and_sparse(tmp_path):
    rng = np.random.default_rng(1)
    t = np.linspace(0, 4 * np.pi, 150)
    Y = np.column_stack([np.sin(t), np.cos(t), np.sin(2 * t), t / 10]) + 0.01 * rng.standard_normal((150, 4))
    m = posemap.train(Y, iterations=30)
    assert not m.has_motion and m.latent.shape == (150, 2) and m.features == 4
    mean, var = m.predict(m.latent[:5])
    assert mean.shape == (5, 4) and var.shape == (5, 1)
    s = posemap.train(Y, model="sparse", inducing=20, iterations=20)
    assert s.kind == "sparse"
    s.save(str(tmp_path / "s.json"))
    np.testing.assert_array_equal(posemap.Model.load(str(tmp_path / "s.json")).latent, s.latent)
    rows, var = m.infer_new(Y[:10])
    assert rows.shape == (10, 2) and var.shape == (10, 1)


def test_save_load_round_trip(model_file, tmp_path):
    path, m = model_file
    again = posemap.Model.load(str(path))
    np.testing.assert_array_equal(again.latent, m.latent)
    assert again.training["from"] == "python"
    with pytest.raises(posemap.Error, match="missing.json"):
        posemap.Model.load(str(tmp_path / "missing.json"))


def test_python_model_equals_the_cli_model(cli, model, tmp_path):
    out = tmp_path / "cli.json"
    cli("train", *SAMPLE_FILES, "--iterations", ITERATIONS, "-o", out)
    from_cli = posemap.Model.load(str(out))
    np.testing.assert_array_equal(from_cli.latent, model.latent)
    assert (from_cli.alpha, from_cli.beta, from_cli.gamma) == (model.alpha, model.beta, model.gamma)


def test_cli_reads_the_python_model(cli, model_file, tmp_path):
    path, m = model_file
    values = tmp_path / "latent.json"
    cli("latent", path, "-o", tmp_path / "latent.png", "--grid", 20, "--values", values)
    field = json.loads(values.read_text())
    np.testing.assert_array_equal(np.array(field["points"]), m.latent)
    box = field["box"]
    xs = np.linspace(box["x0"], box["x1"], 20)
    ys = np.linspace(box["y0"], box["y1"], 20)
    gx, gy = np.meshgrid(xs, ys)  # cell iy * G + ix
    h = m.height(np.column_stack([gx.ravel(), gy.ravel()]))
    np.testing.assert_allclose(np.array(field["height"]), h, rtol=RTOL)
