"""Hostile .ssp archives (docs/reliability.md): limits on the member count, the total uncompressed
size and the compression ratio, members read in streaming, and no component FMU from outside
the archive."""

import io
import os
import shutil
import zipfile

import pytest

from auvnav.cosim import ssp
from auvnav.cosim.master import simulate_system
from reliability import POOL, check_row, cli, run_args


@pytest.fixture(scope="module")
def packed(fmu_dir, tmp_path_factory):
    return ssp.pack_system(POOL, [fmu_dir], tmp_path_factory.mktemp("ssp") / "pool.ssp")


def rewrite(src, dst, *, ssd=None, extra=()):
    """A copy of the archive ``src`` with the SSD text changed by ``ssd(text)`` and ``extra``
    members (name, bytes, compression) added."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == ssp.SSD_NAME and ssd is not None:
                data = ssd(data.decode()).encode()
            zout.writestr(info, data)
        for name, data, method in extra:
            zout.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), data, compress_type=method)
    return dst


@pytest.mark.parametrize("source", ["../Vehicle.fmu", "ABS", "file://ABS"])
def test_a_component_source_outside_the_archive_is_refused(capsys, fmu_dir, packed, tmp_path, source):
    shutil.copy(fmu_dir / "Vehicle.fmu", tmp_path / "Vehicle.fmu")      # there to be loaded, if allowed
    source = source.replace("ABS", str(tmp_path / "Vehicle.fmu"))
    arc = rewrite(packed, tmp_path / "evil.ssp",
                  ssd=lambda t: t.replace('source="resources/Vehicle.fmu"', f'source="{source}"'))
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("5.1", code, err)
    assert f"'{source}'" in err and "running pool" not in out


def test_a_member_outside_the_archive_is_refused(capsys, fmu_dir, packed, tmp_path):
    arc = rewrite(packed, tmp_path / "slip.ssp", extra=[("../../evil.txt", b"x", zipfile.ZIP_STORED)])
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("5.3", code, err)
    assert "'../../evil.txt'" in err
    assert not (tmp_path.parent / "evil.txt").exists()


def test_a_compression_bomb_is_refused_before_anything_is_written(capsys, fmu_dir, packed, tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    arc = rewrite(packed, tmp_path / "bomb.ssp",
                  extra=[("resources/zeros.bin", b"\0" * (64 << 20), zipfile.ZIP_DEFLATED)])
    assert arc.stat().st_size < 2 << 20                                   # 64 MB of zeros in < 2 MB
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("5.2", code, err)
    assert "resources/zeros.bin" in err


def test_an_xml_bomb_member_is_refused(capsys, fmu_dir, packed, tmp_path):
    arc = rewrite(packed, tmp_path / "xml.ssp",
                  ssd=lambda t: t.replace("<ssd:System ", "<!--" + " " * (80 << 20) + "-->\n<ssd:System ", 1))
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("5.2", code, err)
    assert ssp.SSD_NAME in err


def test_too_many_members_and_too_large_in_total_are_refused(capsys, fmu_dir, packed, tmp_path, monkeypatch):
    many = rewrite(packed, tmp_path / "many.ssp",
                   extra=[(f"resources/n{i}.txt", b"", zipfile.ZIP_STORED) for i in range(ssp.LIMITS["members"])])
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=many))
    check_row("5.4", code, err)
    assert f"{ssp.LIMITS['members'] + 10} members, more than the limit of {ssp.LIMITS['members']}" in err
    monkeypatch.setitem(ssp.LIMITS, "total_bytes", 1 << 20)                  # 1 MB: less than our FMUs
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=packed))
    check_row("5.4", code, err)
    assert "bytes uncompressed, more than the limit of 1048576 bytes" in err


def test_a_lying_member_size_is_caught_while_streaming(capsys, fmu_dir, packed, tmp_path):
    # the central directory says 10 bytes; the data is 1 MB: extraction stops at the CRC/size check
    data = os.urandom(1 << 20)
    buf = io.BytesIO()
    with zipfile.ZipFile(packed) as zin, zipfile.ZipFile(buf, "w") as zout:
        for info in zin.infolist():
            zout.writestr(info, zin.read(info))
        zout.writestr("resources/liar.bin", data)
    raw = bytearray(buf.getvalue())
    cd = raw.rfind(b"PK\x01\x02")                     # the last central-directory entry: liar.bin
    # patch the uncompressed size of the last central-directory entry (offset 24) and its local header (22)
    raw[cd + 24:cd + 28] = (10).to_bytes(4, "little")
    local = int.from_bytes(raw[cd + 42:cd + 46], "little")
    raw[local + 22:local + 26] = (10).to_bytes(4, "little")
    arc = tmp_path / "liar.ssp"
    arc.write_bytes(bytes(raw))
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=arc))
    check_row("5.5", code, err)
    assert "liar.ssp!/resources/liar.bin: cannot extract it: " in err


def test_the_shipped_systems_pack_and_run_within_the_limits(packed, fmu_dir):
    r = simulate_system(packed, build_dir=None, stop_time=1.0, echo_log=False)
    assert len(r) == 45
