"""What a system is, for ``auvnav systems`` and ``auvnav show``: its title and what it
reproduces (its readme's first line and first paragraph, else the SSD's description), its
components with their FMUs, its connections and its parameters with the values of its .ssv files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from . import ssp
from .paths import SYSTEMS_DIR

__all__ = ["SystemCard", "system_folders", "card"]


@dataclass
class SystemCard:
    """One system as the commands print it."""

    id: str
    path: Path
    title: str
    about: str
    system: ssp.System
    #: component -> (source, description) as the SSD writes them
    components: dict[str, tuple[str, str]] = field(default_factory=dict)


def system_folders(systems_dir: Path | str | None = None) -> list[Path]:
    """The folders of ``systems_dir`` (default: the package's systems/) that hold a system."""
    root = Path(systems_dir) if systems_dir is not None else SYSTEMS_DIR
    return sorted(d for d in root.iterdir() if (d / ssp.SSD_NAME).is_file())


def _readme(path: Path) -> tuple[str, str]:
    """(title, first paragraph) of a system's README.md; empty strings when it has none. The title
    is the first line without its ``# <id>:`` prefix."""
    for name in ("README.md", "readme.md", "README"):
        data = ssp.system_file(path, name)
        if data is not None:
            break
    else:
        return "", ""
    lines = data.decode("utf-8", errors="replace").splitlines()
    title = lines[0].lstrip("#").strip() if lines else ""
    title = title.partition(":")[2].strip() if ":" in title else title
    para: list[str] = []
    for line in lines[1:]:
        if not line.strip():
            if para:
                break
            continue
        if line.lstrip().startswith(("#", "|", "```", "!")):
            if para:
                break
            continue
        para.append(line.strip())
    return title, " ".join(para)


def card(path) -> SystemCard:
    """The :class:`SystemCard` of a system folder, .ssd or .ssp (SspError when it cannot be read)."""
    path = Path(path)
    system = ssp.read_system(path)
    root = etree.fromstring(ssp.system_file(path, ssp.SSD_NAME) if not path.suffix.lower() == ".ssd"
                            else path.read_bytes(),
                            etree.XMLParser(resolve_entities=False, no_network=True))
    described = {}
    for el in root.iterfind("ssd:System/ssd:Elements/ssd:Component", ssp.NS):
        described[el.get("name")] = (el.get("source") or "", el.get("description") or "")
    title, about = _readme(path)
    if not title:
        title = root.get("description") or ""
    components = {name: described.get(name, (c.source, "")) for name, c in system.components.items()}
    return SystemCard(id=system.name, path=path, title=title, about=about, system=system, components=components)
