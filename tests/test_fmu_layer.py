"""The Python FMU layer: life cycle, value-reference ports, and one clear error per bad input."""

from __future__ import annotations

import glob
import multiprocessing
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from lbsc_fmi import (
    ConfigError,
    FmuError,
    FmuFileError,
    FmuStepError,
    FmuVariableError,
    LbscError,
    NonFiniteOutputError,
)
from lbsc_fmi.plant.build import fmu_path
from lbsc_fmi.plant.fmu import FmuSlave, open_fmu
from lbsc_fmi.problems.ccc.plant import INPUTS, OUTPUTS, PlantParameters


def _leftovers() -> set[str]:
    return set(glob.glob(os.path.join(tempfile.gettempdir(), "lbsc-fmi-*")))


@pytest.fixture
def clean_tmp(tmp_path, monkeypatch):
    """Every test here must leave no unpacked FMU directory and no child process behind. The
    temporary directory is the test's own, so other processes' FMUs do not count."""
    private = tmp_path / "tmp"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    before = _leftovers()
    yield
    assert _leftovers() == before
    assert multiprocessing.active_children() == []


def _rewrite(
    src: Path, dst: Path, *, drop: str | None = None, replace: dict[str, bytes] | None = None
) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if drop and item.filename.startswith(drop):
                continue
            data = (replace or {}).get(item.filename, zin.read(item.filename))
            zout.writestr(item, data)
    return dst


@pytest.mark.parametrize("version", [2, 3])
def test_ports_step_and_reset(version, clean_tmp):
    with FmuSlave(fmu_path(version)) as slave:
        u, y = slave.inputs(INPUTS), slave.outputs(OUTPUTS)
        slave.initialize({"v0_1": 20.0})
        first = y.read().copy()
        assert first[OUTPUTS.index("v1")] == 20.0
        u.values[:] = [1000.0, 0.5, 0.015, 0.0]
        u.write()
        for _ in range(50):
            slave.step(0.02)
        assert slave.time == pytest.approx(1.0, abs=0)  # anchor + n*h, exact here
        after = y.read().copy()
        assert after[OUTPUTS.index("v1")] == pytest.approx(20.5, abs=1e-9)
        slave.reset()
        slave.initialize({"v0_1": 20.0})
        assert np.array_equal(y.read(), first)


def test_not_a_zip(tmp_path, clean_tmp):
    bad = tmp_path / "plant.fmu"
    bad.write_text("this is not an FMU")
    with pytest.raises(FmuFileError, match=r"not a zip archive"):
        FmuSlave(bad)


def test_missing_file(tmp_path, clean_tmp):
    with pytest.raises(FmuFileError, match="no such FMU file"):
        open_fmu(tmp_path / "absent.fmu")


def test_zip_without_model_description(tmp_path, clean_tmp):
    bad = _rewrite(fmu_path(2), tmp_path / "nomd.fmu", drop="modelDescription.xml")
    with pytest.raises(FmuFileError, match=r"no\ modelDescription\.xml"):
        FmuSlave(bad)


def test_broken_model_description(tmp_path, clean_tmp):
    bad = _rewrite(
        fmu_path(2),
        tmp_path / "broken.fmu",
        replace={"modelDescription.xml": b"<fmiModelDescription"},
    )
    with pytest.raises(FmuFileError, match=r"modelDescription\.xml\ is\ broken"):
        FmuSlave(bad)


def test_invalid_model_description(tmp_path, clean_tmp):
    """Well-formed XML that violates the FMI schema is reported by fmpy's validation."""
    with zipfile.ZipFile(fmu_path(2)) as z:
        md = z.read("modelDescription.xml").replace(
            b"<ModelVariables>", b"<ModelVariables><Bogus/>", 1
        )
    bad = _rewrite(fmu_path(2), tmp_path / "invalid.fmu", replace={"modelDescription.xml": md})
    with pytest.raises(FmuFileError, match=r"modelDescription\.xml\ is\ broken"):
        FmuSlave(bad)


def test_no_binary_for_this_platform(tmp_path, clean_tmp):
    bad = _rewrite(fmu_path(2), tmp_path / "sources-only.fmu", drop="binaries/")
    with pytest.raises(FmuFileError, match="no binary for this platform"):
        FmuSlave(bad)


def test_unsupported_fmi_version(tmp_path, clean_tmp):
    with zipfile.ZipFile(fmu_path(2)) as z:
        md = z.read("modelDescription.xml").replace(b'fmiVersion="2.0"', b'fmiVersion="1.0"', 1)
    bad = _rewrite(fmu_path(2), tmp_path / "fmi1.fmu", replace={"modelDescription.xml": md})
    with pytest.raises(FmuFileError, match=r"FMI\ version\ '1\.0'\ is\ not\ supported"):
        FmuSlave(bad)


@pytest.mark.parametrize("version", [2, 3])
def test_missing_variables_are_named(version, clean_tmp):
    with FmuSlave(fmu_path(version)) as slave, pytest.raises(FmuVariableError, match="'u5', 'p9'"):
        slave.outputs(["p1", "u5", "p9"])


def test_output_is_not_settable(clean_tmp):
    with FmuSlave(fmu_path(2)) as slave, pytest.raises(FmuVariableError, match="causality output"):
        slave.inputs(["p1"])


@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_input_is_refused(version, clean_tmp):
    """A non-finite input is refused by the FMU: FmuStepError names the call and value."""
    with FmuSlave(fmu_path(version)) as slave:
        u = slave.inputs(["u4"])
        slave.initialize()
        slave.step(0.02)
        u.values[0] = np.nan
        with pytest.raises(
            FmuStepError, match=r"(SetReal|SetFloat64) returned Error \(setting u4=nan\).*FMU log"
        ):
            u.write()


@pytest.mark.parametrize("version", [2, 3])
def test_do_step_error_is_reported(version, clean_tmp):
    """doStep from the wrong communication point returns Error: FmuStepError names it."""
    with FmuSlave(fmu_path(version)) as slave:
        slave.initialize()
        slave.step(0.02)
        slave.time = 0.5  # the master's clock disagrees with the FMU's
        with pytest.raises(
            FmuStepError, match=r"DoStep returned Error \(doStep at t=0.5 s.*FMU log"
        ):
            slave.step(0.02)


@pytest.mark.parametrize("version", [2, 3])
def test_do_step_discard_is_reported(version, clean_tmp):
    """A step whose state overflows is discarded by the FMU: FmuStepError names the status and
    the FMU's reason, the clock stays, and the instance steps on once the input is sane."""
    with FmuSlave(fmu_path(version)) as slave:
        grade = slave.inputs(["g_dtheta"])
        slave.initialize()
        slave.step(0.02)
        grade.values[0] = 1e308
        grade.write()
        with pytest.raises(
            FmuStepError, match=r"DoStep returned Discard \(doStep at t=0.02 s.*became non-finite"
        ):
            slave.step(0.02)
        assert slave.time == 0.02
        grade.values[0] = 0.0
        grade.write()
        slave.step(0.02)
        assert slave.time == 0.04


@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_outputs_are_refused(version, clean_tmp):
    """An FMU whose fmiGetReal hands back NaN/inf (emulated by wrapping the real call):
    the port names the variables instead of passing the values on."""
    with FmuSlave(fmu_path(version)) as slave:
        y = slave.outputs(OUTPUTS)
        slave.initialize()
        real_get = slave._get_real

        def corrupt(refs, n, buf):
            real_get(refs, n, buf)
            buf[OUTPUTS.index("a5")] = float("nan")
            buf[OUTPUTS.index("F2")] = float("inf")

        slave._get_real = corrupt
        with pytest.raises(
            NonFiniteOutputError, match=r"non-finite output at t=0 s: a5=nan, F2=inf"
        ):
            y.read()


def test_fmu_refuses_overflowing_start_values(clean_tmp):
    """The plant itself never reports a non-finite state: it refuses it at initialization."""
    with FmuSlave(fmu_path(2)) as slave, pytest.raises(FmuStepError, match="Initialization"):
        slave.initialize({"v0_5": 1e200})


def test_errors_share_the_root_and_builtin():
    assert issubclass(FmuFileError, FmuError) and issubclass(FmuError, LbscError)
    assert issubclass(FmuVariableError, LookupError)
    assert issubclass(NonFiniteOutputError, ArithmeticError)


def test_close_is_idempotent_and_cleans_up(clean_tmp):
    slave = FmuSlave(fmu_path(2))
    unpacked = slave._unzipdir
    assert Path(unpacked).is_dir()
    slave.initialize()
    slave.close()
    slave.close()
    assert not Path(unpacked).exists()


def test_state_round_trip(clean_tmp):
    with FmuSlave(fmu_path(3)) as slave:
        u, y = slave.inputs(["u4"]), slave.outputs(OUTPUTS)
        slave.initialize(PlantParameters().start_values())
        u.values[0] = 800.0
        u.write()
        for _ in range(100):
            slave.step(0.02)
        saved = slave.get_state()
        for _ in range(100):
            slave.step(0.02)
        ahead = y.read().copy()
        slave.set_state(saved)
        for _ in range(100):
            slave.step(0.02)
        assert np.array_equal(y.read(), ahead)
        slave.free_state(saved)


def test_copy_of_fmu_is_independent(tmp_path, clean_tmp):
    """Two instances of the same file do not share state."""
    copy = tmp_path / "copy.fmu"
    shutil.copy(fmu_path(2), copy)
    with FmuSlave(fmu_path(2)) as a, FmuSlave(copy) as b:
        ua, ya = a.inputs(["u4"]), a.outputs(["v4"])
        yb = b.outputs(["v4"])
        a.initialize()
        b.initialize()
        ua.values[0] = 3000.0
        ua.write()
        a.step(1.0)
        b.step(1.0)
        assert ya.read()[0] > yb.read()[0]


@pytest.mark.parametrize("version", [2, 3])
def test_directional_derivative_refusals_are_named(version, clean_tmp):
    """What getDirectionalDerivative refuses reaches the caller as one clear error each."""
    with FmuSlave(fmu_path(version)) as slave:
        with pytest.raises(FmuStepError, match="must not be called in Instantiated"):
            slave.jacobian(["a4"], ["u4"])
        slave.initialize()
        jac = slave.jacobian(["F4", "a4", "p4"], ["u4"])
        np.testing.assert_array_equal(jac, [[1.0], [1.0 / PlantParameters().M], [0.0]])
        with pytest.raises(ConfigError, match="one seed value per known"):
            slave.directional_derivative(["a4"], ["u4", "v4"], [1.0])
        with pytest.raises(FmuVariableError, match="'u9'"):
            slave.jacobian(["a4"], ["u9"])
        with pytest.raises(FmuStepError, match=r"known M .*not a continuous state"):
            slave.jacobian(["a4"], ["M"])
        with pytest.raises(FmuStepError, match=r"unknown u4 .*not a state, an output"):
            slave.jacobian(["u4"], ["v4"])
        with pytest.raises(FmuStepError, match="non-finite seed"):
            slave.directional_derivative(["a4"], ["u4"], [np.nan])
        assert slave.jacobian([], ["u4"]).shape == (0, 1)


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_without_directional_derivatives(version, tmp_path, clean_tmp):
    """The capability flag is honoured: no FMI call when the FMU does not declare it."""
    with zipfile.ZipFile(fmu_path(version)) as z:
        md = re.sub(
            rb'providesDirectionalDerivatives?="true"',
            lambda match: match.group(0).replace(b"true", b"false"),
            z.read("modelDescription.xml"),
        )
    bad = _rewrite(fmu_path(version), tmp_path / "no-dd.fmu", replace={"modelDescription.xml": md})
    with FmuSlave(bad) as slave:
        slave.initialize()
        with pytest.raises(FmuError, match="does not provide directional derivatives"):
            slave.jacobian(["a4"], ["u4"])


def test_an_fmu_file_is_read_once(tmp_path, monkeypatch, clean_tmp):
    """Every part that needs the model description gets it from the one reader, which reads a
    file once (and again when the file changes)."""
    import fmpy

    from lbsc_fmi.binding import binding_problems, load_problem
    from lbsc_fmi.export.bake import bakeable_variables
    from lbsc_fmi.export.ssp_model import connectors_of
    from lbsc_fmi.plant.build import fmu_variables

    reads: list[object] = []
    real = fmpy.read_model_description
    monkeypatch.setattr(
        fmpy, "read_model_description", lambda *a, **k: reads.append(a[0]) or real(*a, **k)
    )
    path = Path(shutil.copyfile(fmu_path(2), tmp_path / "plant.fmu"))
    assert binding_problems(load_problem("ccc"), path) == []
    with FmuSlave(path) as slave:
        assert slave.file is open_fmu(path)
    assert "M" in bakeable_variables(path) and "v4" in {v.name for v in fmu_variables(path)}
    assert connectors_of(path, ["u4"])[0].kind == "input"
    assert reads == [path]
    shutil.copyfile(fmu_path(3), path)  # another file under the same name
    assert open_fmu(path).fmi_version == "3.0" and len(reads) == 2


def test_the_plant_modules_import_no_cycle():
    """lbsc_fmi.plant's modules import each other without a cycle, at module level or in a
    function, and none imports another only for type checking."""
    import ast

    folder = Path(__file__).parents[1] / "lbsc_fmi" / "plant"
    graph: dict[str, set[str]] = {}
    for source in folder.glob("*.py"):
        tree = ast.parse(source.read_text(encoding="utf-8"))
        imported = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                "lbsc_fmi.plant"
            ):
                assert node.module is not None
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
                imported |= {n.rsplit(".", 1)[-1] for n in names if n.count(".") == 2}
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                assert "lbsc_fmi.plant" not in ast.unparse(node), source.name
        graph[source.stem] = imported - {source.stem}

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, " -> ".join((*path, module))
        for other in graph.get(module, ()):
            visit(other, (*path, module))

    for module in graph:
        visit(module, ())
