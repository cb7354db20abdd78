import json
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared"


#: a suite of 16 circle tasks on 64 px renders: seconds to run, for the runner's own tests
TINY = """
name = "tiny"
[render]
size = 64
spp = 4
[circle]
scenes = ["room", "darkroom", "corridor", "lines"]
lenses = ["equidistant", "stereographic"]
methods = ["tangent", "robust"]
"""



def harness(args, tmp_path, faults=None, env=None, **kw):
    """``python -m harness ARGS`` in a subprocess with the test faults loaded (tests/faults.py; every task
    ``ok`` unless ``faults`` says otherwise) and a task cache of the test's own."""
    e = dict(os.environ, HARNESS_TASK_MODULES="tests.faults", HARNESS_CACHE_DIR=str(tmp_path / "cache"),
             HARNESS_FAULTS=json.dumps(faults or {"default": "ok"}), **(env or {}))
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=ROOT, env=e, capture_output=True,
                          text=True, timeout=300, **kw)


def run_tiny(tmp_path):
    """The :data:`TINY` suite run into ``tmp_path/out`` (asserted to succeed); returns that folder."""
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = str(tmp_path / "out")
    assert harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures"],
                   tmp_path).returncode == 0
    return out

@pytest.fixture
def shared_real():
    """../shared/data/real, or skip when the checkout has no shared/ beside it."""
    p = SHARED / "data" / "real"
    if not p.is_dir():
        pytest.skip("../shared/data/real is not present")
    return p


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: large renders / sweeps, not run in CI (make test-slow)")
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
