import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared"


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
