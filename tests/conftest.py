"""Fixtures shared by the test modules."""

from __future__ import annotations

import matplotlib
import pytest

# Figures are drawn without a display and without pyplot's global state.
matplotlib.use("Agg")


@pytest.fixture(scope="session")
def build_cache(tmp_path_factory):
    """One build cache of the generated C library for the whole session."""
    return tmp_path_factory.mktemp("cpfkit-build-cache")
