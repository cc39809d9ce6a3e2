"""Shared fixtures of the Python tests: data directories and the seed's figures."""
import os
import pathlib

import pytest

HERE = pathlib.Path(__file__).resolve().parent
SOURCE_DIR = pathlib.Path(os.environ.get("MAGHEAD_SOURCE_DIR", HERE.parent.parent))
TEST_DATA = pathlib.Path(os.environ.get("MAGHEAD_TEST_DATA_DIR", SOURCE_DIR / "tests" / "data"))
SHARED = pathlib.Path(os.environ.get("MAGHEAD_SHARED_DIR", SOURCE_DIR.parent / "shared"))


@pytest.fixture
def examples_dir():
    return SOURCE_DIR / "examples" / "scenarios"


@pytest.fixture
def geomag_data():
    return TEST_DATA / "geomag"


def shared_file(*parts):
    """A file of ../shared, or skip the test when it is not there (the suite must pass without ../shared)."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"{p} not available")
    return p
