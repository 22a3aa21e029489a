"""Shared test options and fixtures."""
import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

sys.path.insert(0, str(Path(__file__).parent))

# a longer fuzzing campaign: HYPOTHESIS_PROFILE=long pytest ...
settings.register_profile("default", deadline=None)
settings.register_profile("long", deadline=None, max_examples=5000)
# CI: the same examples on every run, so that a red build is the change's and can be rerun
# (local runs and the long campaign keep drawing new ones)
settings.register_profile("ci", deadline=None, derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

# the suite renders as the render command does: tuned for many frames (the process-wide
# settings that importing vrender leaves alone; tests/test_quiet_library.py checks that)
import vrender  # noqa: E402

vrender.tune_process()

ROOT = Path(__file__).resolve().parents[1]
SHARED_MODELS = ROOT.parent / "shared" / "models"


def pytest_addoption(parser):
    parser.addoption("--golden-update", action="store_true",
                     help="rewrite the golden images from the current renderer")


@pytest.fixture(scope="session")
def models() -> Path:
    """The third-party test models (shared/models beside the checkout)."""
    if not SHARED_MODELS.is_dir():
        pytest.fail(f"third-party models not found at {SHARED_MODELS}")
    return SHARED_MODELS


#: third-party models kept with the tests (two glTF samples that shared/models lacks)
OWN_MODELS = Path(__file__).resolve().parent / "models"


@pytest.fixture(scope="session")
def own_models() -> Path:
    """tests/models: third-party models copied here with their licences."""
    return OWN_MODELS
