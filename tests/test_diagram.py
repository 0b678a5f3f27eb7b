"""``auvnav diagram``: block diagrams of the systems from their .ssd (auvnav.viz.diagram)."""

import re
import shutil

import numpy as np
import pytest
from lxml import etree

from auvnav.cli import main as cli_main
from auvnav.cosim import ssp
from auvnav.cosim.paths import SYSTEMS_DIR
from auvnav.viz.diagram import draw_system, layout

SYSTEMS = sorted(d.name for d in SYSTEMS_DIR.iterdir() if (d / "SystemStructure.ssd").is_file())
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _svg_texts(path):
    root = etree.parse(str(path)).getroot()
    return [t.xpath("string()").strip() for t in root.iter("{http://www.w3.org/2000/svg}text")]


def _check_png(path):
    import matplotlib.image as mpimg

    assert path.read_bytes()[:8] == PNG_SIGNATURE
    img = mpimg.imread(str(path))
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 400
    assert np.std(img[..., :3]) > 0.02          # not a blank canvas


def test_pool_diagram_from_the_cli(tmp_path):
    assert cli_main(["diagram", "pool", "--out", str(tmp_path)]) == 0
    svg, png = tmp_path / "pool_diagram.svg", tmp_path / "pool_diagram.png"
    texts = _svg_texts(svg)
    system = ssp.read_system(SYSTEMS_DIR / "pool")
    for name, comp in system.components.items():
        assert name in texts, name
        for conn in comp.connectors:
            assert conn in texts, f"{name}.{conn}"
    # one arrow per connection, tagged with its ends
    raw = svg.read_text()
    for c in system.connections:
        assert f'id="connection-{c.start_element}.{c.start_connector}-{c.end_element}.{c.end_connector}"' in raw
    _check_png(png)


def test_blocks_sit_at_their_element_geometry():
    system = ssp.read_system(SYSTEMS_DIR / "pool")
    blocks = {b.name: b for b in layout(system)}
    for name, comp in system.components.items():
        g = comp.geometry
        assert blocks[name].box == (min(g.x1, g.x2), min(g.y1, g.y2), max(g.x1, g.x2), max(g.y1, g.y2))
        assert blocks[name].from_ssd
    # vehicle.x at ConnectorGeometry (1, 0.875) of the box (0, 0)-(20, 40)
    assert blocks["vehicle"].ports["x"][:2] == (20.0, 35.0)
    assert blocks["sonar"].ports["theta"][:2] == (40.0, 25.0)


@pytest.mark.parametrize("name", SYSTEMS)
def test_every_system_draws(name, tmp_path):
    svg, png = draw_system(SYSTEMS_DIR / name, tmp_path)
    texts = set(_svg_texts(svg))
    system = ssp.read_system(SYSTEMS_DIR / name)
    missing = [f"{c}.{k}" for c, comp in system.components.items() for k in comp.connectors if k not in texts]
    missing += [c for c in system.components if c not in texts]
    assert not missing
    assert png.read_bytes()[:8] == PNG_SIGNATURE


def test_without_geometry_left_to_right_in_topological_order(tmp_path):
    sys_dir = tmp_path / "bare"
    shutil.copytree(SYSTEMS_DIR / "pool", sys_dir)
    ssd = sys_dir / "SystemStructure.ssd"
    text = re.sub(r"<ssd:(Element|Connector)Geometry[^>]*/>", "", ssd.read_text())
    assert "Geometry" not in text
    ssd.write_text(text)
    system = ssp.read_system(sys_dir)
    blocks = {b.name: b for b in layout(system)}
    assert not any(b.from_ssd for b in blocks.values())
    x = [blocks[n].box[0] for n in ssp.topological_order(system)]
    assert x == sorted(x) and len(set(x)) == len(x)          # vehicle, sonar, navigator, smoother
    for b in blocks.values():                                 # inputs left, outputs right
        for pname, (px, py, kind) in b.ports.items():
            assert px == (b.box[0] if kind == "input" else b.box[2]), (b.name, pname)
            assert b.box[1] < py < b.box[3]
    svg, png = draw_system(sys_dir, tmp_path / "out")
    texts = set(_svg_texts(svg))
    assert {"vehicle", "sonar", "navigator", "smoother", "speed_measured", "x_in"} <= texts
    _check_png(png)


def test_unknown_system_is_one_line_error(tmp_path, capsys):
    assert cli_main(["diagram", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "nope" in err and "\n" not in err
