"""What the README tells a C master to do with an exported controller FMU, done by a C master.

``tests/data/c_master/master.c`` (a minimal FMI 2.0 co-simulation master, compiled here with the
system C compiler) runs the exported controller on its start values, and its outputs are the
ones fmpy gets from the same FMU. The native FMU needs nothing: no environment variable at
all. The PythonFMU one does: without libpython loaded globally its binary cannot be loaded;
with ``LD_PRELOAD`` of libpython and the Python environment named (``PYTHONHOME``,
``PYTHONPATH``) it runs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from lbsc_fmi.export.controller import export_controller

pytest.importorskip("pythonfmu")

HERE = Path(__file__).parent
HEADERS = HERE.parent / "fmus" / "third_party" / "fmi"
STEPS = 40


def _libpython() -> Path | None:
    name = sysconfig.get_config_var("LDLIBRARY") or ""
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and name.endswith(".so") and (Path(folder) / f"{name}.1.0").exists():
            return Path(folder) / f"{name}.1.0"
        if folder and (Path(folder) / name).exists() and name.endswith((".so", ".so.1.0")):
            return Path(folder) / name
    return None


def _site_packages() -> list[str]:
    import site

    return [p for p in site.getsitepackages() if Path(p).is_dir()]


@pytest.fixture(scope="module")
def master(tmp_path_factory: pytest.TempPathFactory) -> Path:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("c-master") / "master"
    subprocess.run(
        [
            compiler,
            "-O1",
            "-I",
            str(HEADERS),
            str(HERE / "data" / "c_master" / "master.c"),
            "-o",
            str(out),
            "-ldl",
        ],
        check=True,
    )
    return out


def _from_fmpy(fmu: Path, unzipped: str) -> list[float]:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="controller",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    out = []
    for k in range(STEPS):
        slave.doStep(k * 0.02, 0.02)
        out.append(slave.getReal([vr["u4"]])[0])
    slave.terminate()
    slave.freeInstance()
    return out


def test_a_c_master_runs_the_native_controller_with_no_environment(
    master: Path, tmp_path: Path
) -> None:
    fmu = export_controller("ccc", "lbsc", tmp_path / "controller.fmu", runtime="native")
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu), str(tmp_path / "unzipped"))
    args = [str(master), str(unzipped), md.coSimulation.modelIdentifier, md.guid]
    args += [str(vr["u4"]), str(STEPS), "0.02"]
    run = subprocess.run(args, env={}, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    from_c = [float(line) for line in run.stdout.split()]
    assert len(from_c) == STEPS and from_c == _from_fmpy(fmu, unzipped)
    assert from_c[0] != 0.0


def test_a_c_master_runs_the_exported_controller_as_documented(
    master: Path, tmp_path: Path
) -> None:
    libpython = _libpython()
    if libpython is None:
        pytest.skip("this Python has no shared libpython to preload")
    fmu = export_controller("ccc", "cbf-clf-qp", tmp_path / "controller.fmu", runtime="python")
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu), str(tmp_path / "unzipped"))
    args = [
        str(master),
        str(unzipped),
        md.coSimulation.modelIdentifier,
        md.guid,
        str(vr["u4"]),
        str(STEPS),
        "0.02",
    ]
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}

    bare = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)
    assert bare.returncode != 0 and "undefined symbol" in bare.stderr  # why the README says so

    env.update(
        LD_PRELOAD=str(libpython),
        PYTHONHOME=sys.base_prefix,
        # the environment's packages; an editable install's finder hook is no path entry, so
        # its source tree too
        PYTHONPATH=os.pathsep.join([*_site_packages(), str(HERE.parent)]),
    )
    run = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    from_c = np.array([float(line) for line in run.stdout.split()])
    from_python = _from_fmpy(fmu, unzipped)
    assert len(from_c) == STEPS
    np.testing.assert_array_equal(from_c, from_python)
    assert from_c[0] != 0.0  # a decision (constant: the start values are held, no plant)
