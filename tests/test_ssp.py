"""SSP 1.0 layer (auvnav.cosim.ssp) and the shipped systems."""

import dataclasses
import os
import shutil
import zipfile
from pathlib import Path

import pytest

from auvnav.cosim import ssp
from auvnav.cosim.ssp import SspError

SYSTEMS = Path(__file__).resolve().parents[1] / "systems"
POOL = SYSTEMS / "pool"
SSD_FILES = sorted(SYSTEMS.glob("*/SystemStructure.ssd"))
SSV_FILES = sorted(SYSTEMS.glob("*/*.ssv"))
FMU_FILES = ["Vehicle.fmu", "Sonar.fmu", "Navigator.fmu", "Smoother.fmu"]


# ---------------------------------------------------------------- helpers


@pytest.fixture
def pool(tmp_path):
    """A private copy of systems/pool (without any built resources)."""
    dst = tmp_path / "pool"
    shutil.copytree(POOL, dst, ignore=shutil.ignore_patterns("resources", "*.ssp"))
    return dst


@pytest.fixture
def fmu_dir(tmp_path):
    """Dummy files standing in for the four FMUs."""
    d = tmp_path / "fmus"
    d.mkdir()
    for name in FMU_FILES:
        (d / name).write_bytes(b"dummy FMU " + name.encode())
    return d


def edit(path, old, new, count=1):
    text = path.read_text()
    assert text.count(old) >= count, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, count))


def line_of(path, needle):
    """1-based line number of the first line containing needle."""
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if needle in line:
            return i
    raise AssertionError(f"{needle!r} not in {path}")


def content(system):
    return (system.name, system.components, system.connections, system.parameters,
            system.default_experiment)


def raises(fn, *args):
    with pytest.raises(SspError) as info:
        fn(*args)
    return str(info.value)


# ---------------------------------------------------------------- schema validity of shipped files


@pytest.mark.parametrize("path", SSD_FILES + SSV_FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_files_validate(path):
    ssp.validate(path)


@pytest.mark.parametrize("path", SSD_FILES, ids=lambda p: p.parent.name)
def test_shipped_systems_read(path):
    system = ssp.read_system(path.parent)
    assert system.components
    assert set(ssp.topological_order(system)) == set(system.components)


def test_pool_is_among_the_validated_systems():
    assert POOL / "SystemStructure.ssd" in SSD_FILES
    assert {p.name for p in SSV_FILES if p.parent == POOL} == {
        "vehicle.ssv", "sonar.ssv", "navigator.ssv", "smoother.ssv"}


# ---------------------------------------------------------------- the pool system


def test_pool_structure():
    s = ssp.read_system(POOL)
    assert s.name == "pool"
    assert s.source == POOL
    assert list(s.components) == ["vehicle", "sonar", "navigator", "smoother"]
    assert {n: c.source for n, c in s.components.items()} == {
        "vehicle": "resources/Vehicle.fmu", "sonar": "resources/Sonar.fmu",
        "navigator": "resources/Navigator.fmu", "smoother": "resources/Smoother.fmu"}
    assert len(s.connections) == 9
    assert [str(c) for c in s.connections] == [
        "vehicle.x -> sonar.x", "vehicle.y -> sonar.y", "vehicle.theta -> sonar.theta",
        "sonar.range -> navigator.range", "sonar.bearing -> navigator.bearing",
        "vehicle.speed_measured -> navigator.speed", "vehicle.heading_measured -> navigator.heading",
        "navigator.x -> smoother.x_in", "navigator.y -> smoother.y_in"]
    assert s.default_experiment == (0.0, 72.0, 0.0225)


def test_pool_connectors_typed_and_recorded_outputs_present():
    s = ssp.read_system(POOL)
    for comp in s.components.values():
        for c in comp.connectors.values():
            assert c.type == "Real" and c.unit in {"ft", "ft/s", "deg", "deg/s", "1", "s"}, (comp.name, c)
    recorded = {"vehicle": {"v": "ft/s", "theta": "deg", "r": "deg/s"},
                "navigator": {"border_x": "ft", "border_y": "ft", "correction": "ft/s"},
                "sonar": {"head": "deg", "clearance": "ft", "clearance_surface": "1"}, "smoother": {"x": "ft", "y": "ft", "t_ref": "s"}}
    for comp, outs in recorded.items():
        for name, unit in outs.items():
            assert s.components[comp].connectors[name] == ssp.Connector(name, "output", "Real", unit)
    assert s.components["sonar"].connectors["theta"] == ssp.Connector("theta", "input", "Real", "deg")
    xs = [s.components[n].geometry.x1 for n in ("vehicle", "sonar", "navigator", "smoother")]
    assert xs == sorted(xs) and len(set(xs)) == 4  # laid out left to right


def test_pool_parameters():
    p = ssp.read_system(POOL).parameters
    assert p["vehicle"] == {
        "x0": ("Real", 3.0), "y0": ("Real", 3.0), "theta0": ("Real", 0.0), "v0": ("Real", 0.328),
        "use_schedule": ("Boolean", True), "rpm": ("Real", 100.0),
        "turn1_start": ("Real", 12.0), "turn1_stop": ("Real", 36.0), "turn1_rudder": ("Real", 7.5),
        "turn2_start": ("Real", 48.0), "turn2_stop": ("Real", 72.0), "turn2_rudder": ("Real", 7.5),
        "seed": ("Integer", 1)}
    assert p["sonar"] == {
        "world[1].kind": ("Integer", 4), "world[1].a": ("Real", 0.0), "world[1].b": ("Real", 0.0),
        "world[1].c": ("Real", 12.0), "world[1].d": ("Real", 12.0), "seed": ("Integer", 1)}
    assert p["navigator"] == {
        "map[1].kind": ("Integer", 4), "map[1].a": ("Real", 0.0), "map[1].b": ("Real", 0.0),
        "map[1].c": ("Real", 12.0), "map[1].d": ("Real", 12.0), "lambda": ("Real", 50.0),
        "mu": ("Real", 5.0), "weighting": ("Integer", 1), "x0": ("Real", 3.5), "y0": ("Real", 2.5)}
    assert p["smoother"] == {"window": ("Integer", 400)}
    # python types, not only the SSP type names
    assert type(p["vehicle"]["seed"][1]) is int and type(p["vehicle"]["x0"][1]) is float
    assert p["vehicle"]["use_schedule"][1] is True


def test_read_system_accepts_the_ssd_file_itself():
    assert content(ssp.read_system(POOL / "SystemStructure.ssd")) == content(ssp.read_system(POOL))


def test_topological_order_pool():
    assert ssp.topological_order(ssp.read_system(POOL)) == ["vehicle", "sonar", "navigator", "smoother"]


def test_topological_order_cycles_and_ties():
    comps = {n: ssp.Component(n, f"resources/{n}.fmu") for n in ["a", "b", "c", "d"]}

    def system(*edges):
        conns = [ssp.Connection(x, "y", z, "u") for x, z in edges]
        return ssp.System("t", Path("t"), dict(comps), conns)

    # c and d are independent: document order; b -> a puts b first
    assert ssp.topological_order(system(("b", "a"))) == ["b", "a", "c", "d"]
    # feedback loop a -> b -> c -> a, d feeds b: broken at a (first in document order)
    assert ssp.topological_order(system(("a", "b"), ("b", "c"), ("c", "a"), ("d", "b"))) == \
        ["d", "a", "b", "c"]
    # a self-loop is ignored; the b <-> c cycle is broken only once a and d (acyclic) are out
    assert ssp.topological_order(system(("b", "c"), ("c", "b"), ("a", "a"))) == ["a", "d", "b", "c"]


# ---------------------------------------------------------------- errors


def test_malformed_xml_names_file_and_line(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, '<ssd:Connection startElement="sonar" startConnector="range"',
         '<ssd:Connection startElement="sonar" <<startConnector="range"')
    line = line_of(ssd, "<<startConnector")
    for fn in (ssp.validate, ssp.read_system):
        msg = raises(fn, ssd if fn is ssp.validate else pool)
        assert msg.startswith(f"{ssd}:{line}: not well-formed XML: "), msg


def test_malformed_xml_after_a_schema_error_names_its_own_line(pool, tmp_path):
    """lxml's global error log keeps the schema errors of earlier files: in a process that read a
    schema-invalid file before (the test session, a Dask worker), a malformed file still gets its
    own line and message."""
    from lxml import etree

    etree.clear_error_log()                   # the same start whatever ran before in this process
    invalid = tmp_path / "invalid"
    shutil.copytree(pool, invalid)
    edit(invalid / "SystemStructure.ssd", 'endElement="navigator" endConnector="bearing"', 'endElement="navigator"')
    assert "'endConnector' is required but missing" in raises(ssp.read_system, invalid)
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, '<ssd:Connection startElement="sonar" startConnector="range"',
         '<ssd:Connection startElement="sonar" <<startConnector="range"')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssd}:{line_of(ssd, '<<startConnector')}: not well-formed XML: "), msg
    assert "endConnector" not in msg, msg


def test_malformed_ssv_names_file_and_line(pool):
    ssv = pool / "navigator.ssv"
    edit(ssv, '<ssv:Parameter name="lambda"><ssv:Real value="50"/></ssv:Parameter>',
         '<ssv:Parameter name="lambda"><ssv:Real value="50"/>')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssv}:") and "not well-formed XML" in msg, msg
    assert int(msg.split(":")[1]) > line_of(ssv, 'name="lambda"')


def test_schema_invalid_ssd_names_file_and_line(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'startElement="sonar" startConnector="bearing" endElement="navigator" endConnector="bearing"',
         'startElement="sonar" startConnector="bearing" endElement="navigator"')
    line = line_of(ssd, 'startConnector="bearing" endElement="navigator"/>')
    for msg in (raises(ssp.validate, ssd), raises(ssp.read_system, pool)):
        assert msg.startswith(f"{ssd}:{line}: "), msg
        assert "SystemStructureDescription.xsd" in msg
        assert "ssd:Connection" in msg and "'endConnector' is required but missing" in msg
        assert "more schema error" not in msg


def test_schema_error_counts_the_others(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'endConnector="x"/>', 'endConnector="x" bogus="1"/>')
    edit(ssd, 'kind="output"><ssc:Real unit="ft/s"/>', 'kind="sideways"><ssc:Real unit="ft/s"/>')
    msg = raises(ssp.validate, ssd)
    # the first error in document order is reported, the other one counted
    assert msg.startswith(f"{ssd}:{line_of(ssd, 'sideways')}: "), msg
    assert "'sideways' is not an element of the set" in msg and msg.endswith("(and 1 more schema error)")
    assert "bogus" not in msg


def test_schema_invalid_ssv_names_file_and_line(pool):
    ssv = pool / "smoother.ssv"
    edit(ssv, '<ssv:Integer value="400"/>', '<ssv:Integer value="400.5"/>')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssv}:{line_of(ssv, '400.5')}: "), msg
    assert "SystemStructureParameterValues.xsd" in msg and "'400.5'" in msg and "xs:int" in msg


def test_element_order_is_enforced(pool):
    # ElementGeometry must come after Connectors (xs:sequence)
    ssd = pool / "SystemStructure.ssd"
    text = ssd.read_text()
    geom = '        <ssd:ElementGeometry x1="0" y1="0" x2="20" y2="40"/>\n'
    text = text.replace(geom, "").replace(
        '<ssd:Connectors>\n          <ssd:Connector name="x" kind="output">',
        geom.strip() + '\n<ssd:Connectors>\n          <ssd:Connector name="x" kind="output">', 1)
    ssd.write_text(text)
    msg = raises(ssp.validate, ssd)
    assert msg.startswith(f"{ssd}:") and "ssd:Connectors" in msg and "This element is not expected" in msg


def test_unknown_component_in_connection(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'startConnector="theta" endElement="sonar"', 'startConnector="theta" endElement="sonr"')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssd}:{line_of(ssd, 'sonr')}: ")
    assert "connection vehicle.theta -> sonr.theta" in msg
    assert "endElement 'sonr' is not a component" in msg
    assert "(components: vehicle, sonar, navigator, smoother)" in msg


def test_unknown_connector_in_connection(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'endElement="sonar" endConnector="theta"', 'endElement="sonar" endConnector="thetta"')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssd}:{line_of(ssd, 'thetta')}: ")
    assert "connection vehicle.theta -> sonar.thetta" in msg
    assert "component 'sonar' has no connector 'thetta'" in msg
    assert "(its connectors: x, y, theta, range, bearing, head, clearance, clearance_surface)" in msg


def test_input_fed_twice(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'startConnector="y" endElement="sonar" endConnector="y"',
         'startConnector="y" endElement="sonar" endConnector="x"')
    msg = raises(ssp.read_system, pool)
    line = line_of(ssd, 'startConnector="y" endElement="sonar"')
    assert msg.startswith(f"{ssd}:{line}: ")
    assert "input sonar.x is fed by two connections" in msg
    line = line_of(ssd, 'startConnector="x" endElement="sonar"')
    assert f"vehicle.x -> sonar.x (line {line})" in msg
    assert "vehicle.y -> sonar.x" in msg


def test_connection_direction_and_type_checked(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'startElement="navigator" startConnector="x"', 'startElement="navigator" startConnector="range"')
    msg = raises(ssp.read_system, pool)
    assert "navigator.range -> smoother.x_in: start connector 'range' is an input; expected an output" in msg


def test_missing_ssv(pool):
    (pool / "sonar.ssv").unlink()
    ssd = pool / "SystemStructure.ssd"
    msg = raises(ssp.read_system, pool)
    line = line_of(ssd, 'source="sonar.ssv"')
    assert msg.startswith(f"{ssd}:{line}: "), msg
    assert "component 'sonar'" in msg and "parameter file 'sonar.ssv' not found" in msg
    assert str(pool / "sonar.ssv") in msg


def test_missing_system_and_ssd(tmp_path):
    msg = raises(ssp.read_system, tmp_path)
    assert msg.startswith(f"{tmp_path}: no SystemStructure.ssd in this folder")
    msg = raises(ssp.read_system, tmp_path / "nope")
    assert msg.startswith(f"{tmp_path / 'nope'}: no such file or folder")


def test_nested_system_rejected(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, "    </ssd:Elements>", '      <ssd:System name="inner"/>\n    </ssd:Elements>')
    ssp.validate(ssd)  # valid SSP, but not flat
    msg = raises(ssp.read_system, pool)
    line = line_of(ssd, 'name="inner"')
    assert msg.startswith(f"{ssd}:{line}: ")
    assert "element 'inner' is an ssd:System; only flat systems" in msg


def test_untyped_connector_and_unknown_unit(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, '<ssd:Connector name="head" kind="output"><ssc:Real unit="deg"/>',
         '<ssd:Connector name="head" kind="output">')
    msg = raises(ssp.read_system, pool)
    line = line_of(ssd, 'name="head"')
    assert msg.startswith(f"{ssd}:{line}: ")
    assert "component 'sonar', connector 'head': has no type; expected one of ssc:Real" in msg
    edit(ssd, '<ssd:Connector name="head" kind="output">',
         '<ssd:Connector name="head" kind="output"><ssc:Real unit="furlong"/>')
    msg = raises(ssp.read_system, pool)
    assert "connector 'head': unit 'furlong' is not defined in ssd:Units" in msg


def test_undefined_unit_in_ssv(pool):
    ssv = pool / "navigator.ssv"
    edit(ssv, '<ssc:Unit name="1/s"><ssc:BaseUnit s="-1"/></ssc:Unit>', "")
    msg = raises(ssp.read_system, pool)
    line = line_of(ssv, 'name="mu"')
    assert msg.startswith(f"{ssv}:{line}: ")
    assert "parameter 'mu' uses unit '1/s'" in msg


def test_bad_step_size(pool):
    ssd = pool / "SystemStructure.ssd"
    edit(ssd, 'baseStepSize="0.0225"', 'baseStepSize="fast"')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssd}:{line_of(ssd, 'baseStepSize')}: ")
    assert "osp:FixedStepAlgorithm baseStepSize: expected a number, got 'fast'" in msg


def test_inline_values_prefix_and_system_bindings(pool):
    ssd = pool / "SystemStructure.ssd"
    ns = ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
    # inline set on the smoother, with a prefix prepended to its names (SSP 1.0 semantics)
    edit(ssd, '<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="smoother.ssv"/>',
         '<ssd:ParameterBinding type="application/x-ssp-parameter-set" source="smoother.ssv"/>\n'
         '<ssd:ParameterBinding prefix="p."><ssd:ParameterValues>'
         '<ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>'
         '<ssv:Parameter name="q"><ssv:String value="hello"/></ssv:Parameter>'
         '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>')
    # system-level binding: 'component.variable' names, overriding the component's own set
    (pool / "system.ssv").write_text(
        f'<ssv:ParameterSet version="1.0" name="sys"{ns}><ssv:Parameters>'
        '<ssv:Parameter name="window"><ssv:Integer value="200"/></ssv:Parameter>'
        '</ssv:Parameters></ssv:ParameterSet>')
    edit(ssd, '<ssd:System name="pool" description="vehicle -> sonar -> navigator -> smoother (thesis Fig. 1.2)">',
         '<ssd:System name="pool">\n<ssd:ParameterBindings>'
         '<ssd:ParameterBinding source="system.ssv" prefix="smoother."/>'
         '</ssd:ParameterBindings>')
    s = ssp.read_system(pool)
    assert s.parameters["smoother"] == {"window": ("Integer", 200), "p.q": ("String", "hello")}

    # inline content is checked against the SSV schema too (the SSD schema only checks it laxly)
    edit(ssd, '<ssv:String value="hello"/>', '<ssv:String valeu="hello"/>')
    msg = raises(ssp.read_system, pool)
    assert msg.startswith(f"{ssd}:{line_of(ssd, 'valeu')}: ")
    assert "SystemStructureParameterValues.xsd" in msg and "'valeu' is not allowed" in msg

    edit(ssd, '<ssv:String valeu="hello"/>', '<ssv:String value="hello"/>')
    edit(ssd, 'prefix="smoother."', 'prefix="smoothie."')
    msg = raises(ssp.read_system, pool)
    assert "system-level parameter 'smoothie.window': expected 'component.variable'" in msg


# ---------------------------------------------------------------- FMU resolution


def test_resolve_fmu_missing_names_everything(pool, tmp_path):
    s = ssp.read_system(pool)
    build = tmp_path / "build"
    msg = raises(ssp.resolve_fmu, s, "navigator", [build])
    assert "component 'navigator': FMU for source 'resources/Navigator.fmu' not found" in msg
    assert f"tried {pool / 'resources' / 'Navigator.fmu'}, {build / 'Navigator.fmu'}." in msg
    assert "`auvnav build`" in msg
    assert "no component 'nav'" in raises(ssp.resolve_fmu, s, "nav")


def test_resolve_fmu_folder_then_search_dirs(pool, fmu_dir):
    s = ssp.read_system(pool)
    assert ssp.resolve_fmu(s, "sonar", [fmu_dir]) == fmu_dir / "Sonar.fmu"
    (pool / "resources").mkdir()
    shutil.copy(fmu_dir / "Sonar.fmu", pool / "resources" / "Sonar.fmu")
    assert ssp.resolve_fmu(s, "sonar", [fmu_dir]) == pool / "resources" / "Sonar.fmu"


# ---------------------------------------------------------------- packing


def test_pack_then_read_gives_same_system(pool, fmu_dir, tmp_path):
    out = ssp.pack_system(pool, [fmu_dir], tmp_path / "out" / "pool.ssp")
    assert out == tmp_path / "out" / "pool.ssp"
    with zipfile.ZipFile(out) as zf:
        names = zf.namelist()
    assert names == sorted(names)
    assert set(names) == {"README.md", "SystemStructure.ssd", "navigator.ssv", "smoother.ssv",
                          "sonar.ssv", "vehicle.ssv"} | {f"resources/{f}" for f in FMU_FILES}
    packed = ssp.read_system(out)
    assert packed.source == out
    assert content(packed) == content(ssp.read_system(pool))
    fmu = ssp.resolve_fmu(packed, "vehicle")
    assert fmu.read_bytes() == b"dummy FMU Vehicle.fmu"
    assert ssp.resolve_fmu(packed, "smoother").parent == fmu.parent  # extracted once


def test_pack_is_deterministic(pool, fmu_dir, tmp_path):
    a = ssp.pack_system(pool, [fmu_dir], tmp_path / "a.ssp").read_bytes()
    for f in list(pool.iterdir()) + list(fmu_dir.iterdir()):
        os.utime(f, (1_000_000_000, 1_000_000_000))  # timestamps must not leak into the archive
    b = ssp.pack_system(pool, fmu_dir, tmp_path / "b.ssp").read_bytes()
    assert a == b


def test_pack_without_fmus_fails_clearly(pool, tmp_path):
    msg = raises(ssp.pack_system, pool, [tmp_path / "empty"], tmp_path / "x.ssp")
    assert "component 'vehicle': FMU for source 'resources/Vehicle.fmu' not found" in msg
    assert not (tmp_path / "x.ssp").exists()


def test_archive_errors(tmp_path):
    bad = tmp_path / "bad.ssp"
    bad.write_bytes(b"not a zip")
    assert raises(ssp.read_system, bad).startswith(f"{bad}: not a readable .ssp (zip) archive")
    empty = tmp_path / "empty.ssp"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "x")
    msg = raises(ssp.read_system, empty)
    assert msg == f"{empty}: archive has no SystemStructure.ssd at its root (entries: readme.txt)"


def test_errors_in_archive_name_the_member(pool, fmu_dir, tmp_path):
    edit(pool / "vehicle.ssv", '<ssv:Integer value="1"/>', '<ssv:Integer value="one"/>')
    out = tmp_path / "p.ssp"
    with zipfile.ZipFile(out, "w") as zf:
        for f in pool.iterdir():
            zf.write(f, f.name)
    msg = raises(ssp.read_system, out)
    line = line_of(pool / 'vehicle.ssv', 'value="one"')
    assert msg.startswith(f"{out}!/vehicle.ssv:{line}: ")


def test_system_dataclass_equality_ignores_location(pool):
    a, b = ssp.read_system(pool), ssp.read_system(pool / "SystemStructure.ssd")
    assert dataclasses.replace(a, source=b.source) == b
