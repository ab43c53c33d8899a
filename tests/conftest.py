"""Shared fixtures: the authors' reference data (skipped with a reason when absent)."""
from pathlib import Path

import pytest

from hmmgait.util.reference import reference_dir


@pytest.fixture(scope="session")
def reference() -> Path:
    ref = reference_dir()
    if ref is None:
        pytest.skip("authors' reference data not found: set $HMMGAIT_REFERENCE or place it "
                    "at ../shared/reference (see DESIGN.md)")
    return ref


@pytest.fixture(scope="session")
def uav_h10(reference) -> Path:
    d = reference / "uav-circle-h10"
    if not (d / "c4").is_dir() or not (d / "frames").is_dir():
        pytest.skip(f"{d} lacks c4/ or frames/: the reference data is incomplete")
    return d
