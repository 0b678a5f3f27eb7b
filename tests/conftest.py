"""Shared fixtures: the real FMUs, built once per test session with pythonfmu (in a subprocess)."""

from pathlib import Path

import pytest

from auvnav.cosim.build import build_fmus

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    """A build folder with every FMU of fmus/, built from the working tree."""
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out
