"""Hostile and mistaken input to ``auvnav run`` (docs/reliability.md): stop times, seeds and integers
that do not fit an FMI Integer, unreadable files, an error printed once. In-process CLI runs."""

import json
import shutil

import pytest

from auvnav.cosim.master import CosimError, simulate_system
from auvnav.cosim.results import Result
from reliability import POOL, REPO, check_row, cli, run_args


def test_stop_time_inf_is_refused(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "inf"))
    check_row("7.1", code, err)
    assert not (tmp_path / "out" / "results.csv").exists()


def test_stop_time_below_one_step_is_refused(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "0.01"))
    check_row("7.2", code, err)
    # one step is enough
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--stop-time", "0.0225"))
    assert code == 0, err
    assert len(Result.read_csv(tmp_path / "out" / "results.csv")) == 2


def test_initialization_error_is_printed_once(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", "navigator.lambda=0"))
    check_row("7.3", code, err)
    assert err.count("lambda must be > 0") == 1, err


@pytest.mark.parametrize("seed", [2 ** 70, 2 ** 32 + 7, 2 ** 31])
def test_seed_outside_32_bits_is_refused_by_name(capsys, fmu_dir, tmp_path, seed):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--seed", seed))
    check_row("4.1", code, err)
    assert f"seed {seed}" in err
    with pytest.raises(CosimError, match=f"seed {seed} does not fit"):
        simulate_system(POOL, build_dir=fmu_dir, seed=seed, stop_time=0.1, echo_log=False)


@pytest.mark.parametrize("setting", ["sonar.seed=4294967303", "smoother.window=2147483648",
                                     "smoother.window=-2147483649", "sonar.seed=1e10"])
def test_integer_parameter_outside_32_bits_is_refused_by_name(capsys, fmu_dir, tmp_path, setting):
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", setting))
    check_row("4.2", code, err)
    assert setting.split("=")[0] + ":" in err


def test_integer_in_a_parameter_file_outside_32_bits_is_refused_by_name(fmu_dir, tmp_path):
    system = tmp_path / "pool"
    shutil.copytree(POOL, system)
    ssv = system / "sonar.ssv"
    text = ssv.read_text()
    assert '<ssv:Parameter name="seed"><ssv:Integer value="1"/>' in text
    ssv.write_text(text.replace('<ssv:Parameter name="seed"><ssv:Integer value="1"/>',
                                '<ssv:Parameter name="seed"><ssv:Integer value="4294967297"/>'))
    # the SSV schema types an Integer as xs:int (32-bit): refused with the file and line
    with pytest.raises(CosimError, match=r"sonar\.ssv:13: does not conform .* '4294967297' is not a valid "
                                         r"value of the atomic type 'xs:int'"):
        simulate_system(system, build_dir=fmu_dir, stop_time=0.1, echo_log=False)


def test_results_json_records_the_seeds_the_fmus_got(capsys, fmu_dir, tmp_path):
    top = 2 ** 31 - 1
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--seed", top, "--stop-time", "1"))
    assert code == 0, err
    meta = json.loads((tmp_path / "out" / "results.json").read_text())
    assert meta["seed"] == top
    assert meta["seeds"] == {"vehicle": top, "sonar": top}         # read back from the FMUs
    # without --seed: what the parameter files gave them
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out2", "--stop-time", "1"))
    meta = json.loads((tmp_path / "out2" / "results.json").read_text())
    assert meta["seed"] is None and meta["seeds"] == {"vehicle": 1, "sonar": 1}


def test_binary_ping_log_names_the_file(capsys, fmu_dir, tmp_path):
    log = tmp_path / "pings.bin"
    log.write_bytes(bytes(range(256)) * 4)
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", "--set", f"playback.log_path={log}",
                                           system=REPO / "systems" / "pool-data"))
    check_row("7.4", code, err)
    assert str(log) in err and err.count("cannot read it") == 1


@pytest.mark.parametrize("content", [b"not a zip at all", b"PK\x03\x04" + b"\0" * 100])
def test_corrupt_fmu_names_the_file(capsys, fmu_dir, tmp_path, content):
    system = tmp_path / "pool"
    shutil.copytree(POOL, system)
    (system / "resources").mkdir()
    (system / "resources" / "Sonar.fmu").write_bytes(content)
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=system))
    check_row("7.5", code, err)
    assert str(system / "resources" / "Sonar.fmu") in err


def test_fmu_without_model_description_names_the_file(capsys, fmu_dir, tmp_path):
    import zipfile

    system = tmp_path / "pool"
    shutil.copytree(POOL, system)
    (system / "resources").mkdir()
    with zipfile.ZipFile(system / "resources" / "Sonar.fmu", "w") as zf:
        zf.writestr("resources/readme.txt", "no model description here")
    code, out, err = cli(capsys, *run_args(fmu_dir, tmp_path / "out", system=system))
    check_row("7.6", code, err)
    assert str(system / "resources" / "Sonar.fmu") in err


def test_sweep_seeds_outside_32_bits_are_refused_before_the_sweep(capsys, fmu_dir, tmp_path):
    code, out, err = cli(capsys, "sweep", POOL, "--seeds", "3", "--seed-start", 2 ** 31 - 2, "--out", tmp_path,
                         "--build-dir", fmu_dir)
    check_row("4.3", code, err)
    assert "seeds 2147483646 to 2147483648" in err and "sweeping" not in out
