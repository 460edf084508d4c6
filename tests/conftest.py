"""Shared test fixtures: the optional real data beside the checkout (skipped when absent), and the
Hypothesis profiles of the fuzz harness (``tests/test_fuzz.py``): ``default`` runs in seconds (CI);
``long`` (``pytest --hypothesis-profile=long tests/test_fuzz.py``, or ``HYPOTHESIS_PROFILE=long``) is the
nightly run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

try:  # the dev extra installs hypothesis; without it test_fuzz.py skips
    from hypothesis import HealthCheck, settings
except ImportError:  # pragma: no cover
    pass
else:
    _FUZZ = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    settings.register_profile("default", _FUZZ, max_examples=25)
    # 6 fuzz tests: 120 000 cases; BELIEFSCENE_FUZZ_EXAMPLES sets another number per test
    settings.register_profile("long", _FUZZ, max_examples=int(os.environ.get("BELIEFSCENE_FUZZ_EXAMPLES", 20_000)))
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data``; tests using it skip cleanly when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not present")
    return SHARED_DATA


@pytest.fixture(autouse=True, scope="session")
def _private_cache_folder(tmp_path_factory: pytest.TempPathFactory):
    """Tests (and the processes they start) write caches, such as the open-vocabulary label cache,
    into a folder of the test session, never into the user's ``~/.cache``."""
    patch = pytest.MonkeyPatch()
    patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
    yield
    patch.undo()
