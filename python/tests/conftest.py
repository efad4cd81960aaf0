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
    # As the CLI sees it: loaded from the file (its caches are recomputed
    # from the saved parameters, not kept from the last training step).
    return path, posemap.Model.load(str(path))


@pytest.fixture(scope="session")
def model(model_file):
    return model_file[1]


# The CLI's numbers against the module's: equal up to the last bits of a
# double (the program and the module are separate builds, and BLAS and the
# compiler may round them differently), so floats within RTOL, everything
# else (levels, counts, names, shapes) exactly.  The inverse mapping is an
# optimisation: its answer moves ~1e-7 with the last bits of its objective.
RTOL = 1e-6


def assert_same(a, b, path="", rtol=RTOL):
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{path}: keys {sorted(a)} != {sorted(b)}"
        # A ratio of two rounding errors (the bone drift of exact forward
        # kinematics is ~1e-14) is noise, not a figure.
        tiny = all(abs(d.get(k, 1)) < 1e-9 for d in (a, b) for k in ("value", "reference"))
        for k in a:
            if k == "ratio" and tiny:
                continue
            assert_same(a[k], b[k], f"{path}.{k}", rtol)
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), f"{path}: {len(a)} items != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]", rtol)
    elif isinstance(a, float) and not isinstance(b, bool) and isinstance(b, (int, float)):
        assert a == pytest.approx(b, rel=rtol, abs=rtol, nan_ok=True), f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"
