"""Malformed and hostile system files that were already refused well (docs/reliability.md, rows 0.x),
kept as cases of the table: malformed XML, schema-invalid SSDs, unknown connectors, bad .ssv
values, external entities (XXE), entity expansion (billion laughs), malformed ping logs.
In-process CLI runs."""

import re
import shutil

import pytest

from reliability import POOL, REPO, check_row, cli, run_args


@pytest.fixture
def pool(tmp_path):
    dst = tmp_path / "pool"
    shutil.copytree(POOL, dst)
    return dst


def _edit(path, old, new):
    text = path.read_text()
    assert old in text, (old, path)
    path.write_text(text.replace(old, new, 1))


def test_malformed_xml(capsys, fmu_dir, pool, tmp_path):
    _edit(pool / "navigator.ssv", "<ssv:Parameters>", "<ssv:Parameters>\n<ssv:Parameter name='broken'")
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.1", code, err)
    assert "navigator.ssv:" in err


def test_schema_invalid_ssd(capsys, fmu_dir, pool, tmp_path):
    ssd = pool / "SystemStructure.ssd"
    text = ssd.read_text()
    m = re.search(r' endConnector="[^"]+"', text)
    ssd.write_text(text[:m.start()] + text[m.end():])
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.2", code, err)
    assert f"SystemStructure.ssd:{text[:m.start()].count(chr(10)) + 1}:" in err


def test_unknown_connector(capsys, fmu_dir, pool, tmp_path):
    _edit(pool / "SystemStructure.ssd", 'name="correction"', 'name="corection"')
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.3", code, err)
    assert "corection" in err and "did you mean correction" in err


def test_bad_parameter_value(capsys, fmu_dir, pool, tmp_path):
    _edit(pool / "navigator.ssv", '<ssv:Real value="5" unit="1/s"/>', '<ssv:Real value="fast" unit="1/s"/>')
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.4", code, err)
    assert "navigator.ssv:" in err and "'fast'" in err


def test_external_entity(capsys, fmu_dir, pool, tmp_path):
    ssd = pool / "SystemStructure.ssd"
    _edit(ssd, "<ssd:SystemStructureDescription",
          '<!DOCTYPE ssd:SystemStructureDescription [<!ENTITY xxe SYSTEM "file:///etc/hostname">]>\n'
          "<ssd:SystemStructureDescription")
    _edit(ssd, 'description="AUV navigating', 'description="&xxe; AUV navigating')
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.5", code, err)
    secret = open("/etc/hostname").read().strip()
    assert not secret or secret not in err + out


def test_entity_expansion(capsys, fmu_dir, pool, tmp_path):
    lol = '<!DOCTYPE lolz [<!ENTITY lol0 "lol">' + "".join(
        f'<!ENTITY lol{i} "{("&lol%d;" % (i - 1)) * 10}">' for i in range(1, 10)) + "]>\n"
    ssd = pool / "SystemStructure.ssd"
    _edit(ssd, "<ssd:SystemStructureDescription", lol + "<ssd:SystemStructureDescription")
    _edit(ssd, 'description="AUV navigating', 'description="&lol9; AUV navigating')
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=pool))
    check_row("0.6", code, err)


def test_malformed_ping_log(capsys, fmu_dir, tmp_path):
    src = REPO / "fmus" / "Playback" / "resources" / "pool_data_pings.csv"
    lines = src.read_text().splitlines()
    lines[19] = "0.495,20.34"
    log = tmp_path / "pings.csv"
    log.write_text("\n".join(lines) + "\n")
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", f"playback.log_path={log}",
                                           system=REPO / "systems" / "pool-data"))
    check_row("0.7", code, err)
    assert f"{log}:20:" in err


def test_each_malformed_document_gets_its_own_line(capsys, fmu_dir, pool, tmp_path):
    first = tmp_path / "first"
    shutil.copytree(pool, first)
    _edit(first / "navigator.ssv", "<ssv:Parameters>", "<ssv:Parameters>\n<ssv:Parameter name='broken'")
    ssd = pool / "SystemStructure.ssd"
    _edit(ssd, '<ssd:Connection startElement="sonar" startConnector="range"',
          '<ssd:Connection startElement="sonar" <<startConnector="range"')
    line = next(i for i, s in enumerate(ssd.read_text().splitlines(), 1) if "<<startConnector" in s)
    for system, where in ((first, "navigator.ssv:"), (pool, f"SystemStructure.ssd:{line}: ")):
        code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=system))
        check_row("0.8", code, err)
        assert where in err, err
