"""`auvnav export` with the native FMUs: fmus/native/<Model>.fmu, systems/native/<system>.ssp and
IMPORTING.md saying which FMUs need Python and which do not; the exported native pool runs
outside the repository and equals the pythonfmu one bit for bit."""

import zipfile

import pytest

from auvnav.cosim import ssp
from auvnav.cosim.export import export
from auvnav.cosim.master import simulate_system
from auvnav.cosim.native import GENERATION_TOOL, native_models

from native_helpers import NATIVE_MODELS, same

# left out of the quick loop (builds beyond the session's FMUs, C compiles, other processes):
# the full suite runs it
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def exported(fmu_dir, native_fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("export-native") / "auvnav-export"
    written = export(out, build_dir=fmu_dir, ensure=False)
    return out, written


def test_export_holds_the_native_fmus_and_systems(exported):
    out, written = exported
    for model in NATIVE_MODELS:
        fmu = out / "fmus" / "native" / f"{model}.fmu"
        assert fmu in written["native"]
        with zipfile.ZipFile(fmu) as z:
            assert GENERATION_TOOL.encode() in z.read("modelDescription.xml")
            assert "sources/fmu.c" in z.namelist()
    pool = ssp.read_system(out / "systems" / "native" / "pool.ssp")
    ekf = ssp.read_system(out / "systems" / "native" / "pool-ekf.ssp")
    for system in (pool, ekf):
        for comp in system.components:
            assert ssp.resolve_fmu(system, comp).is_file()


def test_importing_guide_says_which_fmus_need_python(exported):
    guide = (exported[0] / "IMPORTING.md").read_text()
    assert "## Which FMUs need Python" in guide
    for model in NATIVE_MODELS:
        assert f"| `fmus/native/{model}.fmu` | C99 | **no Python**" in guide
        assert f"| `fmus/{model}.fmu` | pythonfmu | **needs Python**" in guide
    # every exported model has a C twin now (the Guidance's was the last): none is pythonfmu only
    exported_models = {p.stem for p in (exported[0] / "fmus").glob("*.fmu")}
    assert exported_models and not exported_models - set(native_models())
    for model in exported_models:
        assert (exported[0] / "fmus" / "native" / f"{model}.fmu").is_file()
    assert "no `LD_PRELOAD`" in guide and "systems/native/pool.ssp" in guide


def test_exported_native_pool_equals_the_pythonfmu_pool(exported):
    out, _ = exported
    a = simulate_system(out / "systems" / "native" / "pool.ssp", echo_log=False)
    b = simulate_system(out / "systems" / "pool.ssp", echo_log=False)
    assert a.meta["step_loop"] == "c" and list(a.columns) == list(b.columns)
    assert all(same(a[c], b[c]) for c in b.columns)
