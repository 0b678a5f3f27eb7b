"""python -m auvnav: the auvnav command."""

from .cli import entry

entry()
