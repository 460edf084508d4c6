"""Shared test fixtures: the optional real data beside the checkout (skipped when absent), and the
Hypothesis profiles of the fuzz harness (``tests/test_fuzz.py``): ``default`` runs in seconds (CI);
``long`` (``pytest --hypothesis-profile=long tests/test_fuzz.py``) is the nightly run."""

from __future__ import annotations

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
    settings.register_profile("long", _FUZZ, max_examples=20_000)  # 6 fuzz tests: 120 000 cases
    settings.load_profile("default")


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data``; tests using it skip cleanly when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("../shared/data is not present")
    return SHARED_DATA
