import os
import pathlib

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
