"""Shared fixtures: the samples, the CLI (POSEMAP_BINARY, set by ctest) and
one model trained by Python and one by the CLI on the same clips and options,
so that the Python results can be compared with the CLI's files."""

import json
import os
import pathlib
import subprocess

import pytest

import posemap

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "samples"
SAMPLE_FILES = [SAMPLES / n for n in ("walk.bvh", "jump_down.bvh", "climb_ladder.bvh")]
MOCAP = pathlib.Path(os.environ.get("POSEMAP_MOCAP_DIR", ROOT.parent / "shared" / "mocap"))
ITERATIONS = 40  # enough to leave PCA's start; the tests need a model, not a converged one


def cli_path():
    p = os.environ.get("POSEMAP_BINARY", "")
    return p if p and os.access(p, os.X_OK) else None


@pytest.fixture(scope="session")
def cli():
    """Runs `posemap ARGS...` and returns its stdout; skips without the program."""
    p = cli_path()
    if not p:
        pytest.skip("the posemap program is not built (POSEMAP_BINARY unset): no CLI files to compare with")

    def run(*args, json_out=False):
        r = subprocess.run([p, *map(str, args)], capture_output=True, text=True)
        assert r.returncode == 0, f"posemap {' '.join(map(str, args))}: {r.stderr}"
        return json.loads(r.stdout) if json_out else r.stdout

    return run


@pytest.fixture(scope="session")
def clips():
    return [posemap.read_bvh(str(f)) for f in SAMPLE_FILES]


@pytest.fixture(scope="session")
def model_file(tmp_path_factory, clips):
    """A model trained from Python and saved: (path, model)."""
    m = posemap.train(clips, iterations=ITERATIONS)
    path = tmp_path_factory.mktemp("model") / "py.json"
    m.save(str(path))
    return path, m


@pytest.fixture(scope="session")
def model(model_file):
    return model_file[1]
