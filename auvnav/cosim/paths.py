"""Where the source checkout keeps FMU sources and systems."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FMUS_DIR = REPO / "fmus"
SYSTEMS_DIR = REPO / "systems"
CORE_DIR = REPO / "auvnav"
DEFAULT_BUILD_DIR = Path("build")
