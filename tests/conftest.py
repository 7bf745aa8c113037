"""Shared test setup: make ``import factory`` work from any test module; a cache folder of
the session for compiled functions."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

_TESTS = str(Path(__file__).resolve().parent)
if _TESTS not in sys.path:
    sys.path.insert(0, _TESTS)


@pytest.fixture(autouse=True, scope="session")
def _compiled_functions_cache(tmp_path_factory):
    """The compiled PWB-NL functions of a test session go to a folder of its own, not to the
    user's cache (``HYBRIDPLAN_CACHE_DIR``, unless given)."""
    if "HYBRIDPLAN_CACHE_DIR" in os.environ:
        yield
        return
    os.environ["HYBRIDPLAN_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    yield
    os.environ.pop("HYBRIDPLAN_CACHE_DIR", None)
