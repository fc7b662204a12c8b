"""lbsc_fmi.plant.build: cached, concurrent-safe, source-keyed compilation of the plant FMUs
(every built-in model, FMI 2.0 and 3.0)."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import lbsc_fmi.plant.build as build
import lbsc_fmi.plant.fmu_sources as fmu_sources
from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.errors import BuildError, ConfigError
from lbsc_fmi.problems.acc.plant import AccPlantParameters
from lbsc_fmi.problems.ccc.plant import PlantParameters


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv("LBSC_FMI_CACHE", str(root))
    return root


@pytest.fixture
def sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private copy of fmus/ that the build reads instead of the real one."""
    copy = Path(shutil.copytree(fmu_sources_dir(), tmp_path / "fmus"))
    monkeypatch.setattr(fmu_sources, "fmu_sources_dir", lambda: copy)
    return copy


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_rejects_unknown_fmi_versions_and_models() -> None:
    for bad in (1, 4, True, "2"):
        with pytest.raises(ConfigError, match="fmi_version"):
            build.fmu_path(bad)  # type: ignore[arg-type]
    for model in ("NoSuchPlant", "common", "../fmus", "", "third_party"):
        with pytest.raises(ConfigError, match="model"):
            build.fmu_path(2, model)
    with pytest.raises(ConfigError, match="CCCPlant"):  # the error lists the models there are
        build.build_fmus(model="NoSuchPlant")


def test_cache_location(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("LBSC_FMI_CACHE", str(tmp_path / "explicit"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert build.cache_dir() == tmp_path / "explicit"
    monkeypatch.delenv("LBSC_FMI_CACHE")
    assert build.cache_dir() == tmp_path / "xdg" / "lbsc-fmi"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert build.cache_dir() == tmp_path / "home" / ".cache" / "lbsc-fmi"


# SHA-256 of headers/ in github.com/modelica/fmi-standard at tag v2.0.1 (CRLF stored as LF) and
# v3.0.1: the bundled headers are the standard's, unmodified (FMIN_FUNCTION_PREFIX included).
OFFICIAL_FMI_HEADERS = {
    "fmi2Functions.h": "5315e320046c976b3977bc14eb7e2cb58711fa296e4bdf88ddd2c9c82e2a9958",
    "fmi2FunctionTypes.h": "756da446057a5a6dec47a5938e099ba3a9b1882326672b393c6f7dd8571e3456",
    "fmi2TypesPlatform.h": "50a180641623f47f2e48fc445707549ce4ec2e27358e2451a2dad5b6dfc55287",
    "fmi3Functions.h": "6367e9f7895848ed8d06c8a9b7f77e72d9f3eae102f64c313d51c10049b720ee",
    "fmi3FunctionTypes.h": "77bb086dbf9b9123f75edc2a90a0f27fb5c32f913ab3f9b69fe2e2cbc2448b24",
    "fmi3PlatformTypes.h": "19ea19ae07cdab582931fc1a545d9aeef3d5066da131ee96a7e393e72164fa30",
}


def test_bundled_fmi_headers_are_the_official_ones() -> None:
    headers = fmu_sources_dir() / "third_party" / "fmi"
    assert {p.name: _sha256(p) for p in headers.glob("*.h")} == OFFICIAL_FMI_HEADERS


def test_platform_names_match_fmpy() -> None:
    import fmpy

    assert build.binary_platform(2) == fmpy.platform
    assert build.binary_platform(3) == fmpy.platform_tuple


def test_builds_every_model_and_version_into_the_cache(cache: Path) -> None:
    paths = build.build_fmus()
    assert build.BUILTIN_MODELS == ("CCCPlant", "ACCPlant")
    assert sorted(paths) == sorted((m, v) for m in build.BUILTIN_MODELS for v in (2, 3))
    for (model, version), path in paths.items():
        assert path.is_file() and cache in path.parents
        assert path.name == f"{model}.fmu" and path.parent.name.startswith(f"{model}-fmi{version}-")
        assert validate_fmu(str(path)) == []
        assert read_model_description(str(path)).guid == build.instantiation_token(model)
        assert build.fmu_path(version, model) == path
        assert build.build_fmus(model=model)[version] == path
    assert build.fmu_path(3) == paths["CCCPlant", 3]  # the default model
    assert len({build.instantiation_token(m) for m in build.BUILTIN_MODELS}) == 2
    # Nothing half-built or temporary is left behind.
    leftovers = [p.name for p in cache.rglob("*") if p.name.startswith(".build-")]
    assert leftovers == []


@pytest.mark.parametrize("model", ["CCCPlant", "ACCPlant"])
def test_build_is_reproducible(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, model: str) -> None:
    monkeypatch.setenv("LBSC_FMI_CACHE", str(tmp_path / "one"))
    first = build.build_fmus(model=model)
    monkeypatch.setenv("LBSC_FMI_CACHE", str(tmp_path / "two"))
    second = build.build_fmus(model=model)
    for version in (2, 3):
        assert first[version] != second[version]
        assert _sha256(first[version]) == _sha256(second[version])


def test_force_rebuilds_atomically(cache: Path) -> None:
    path = build.fmu_path(2, "ACCPlant")
    inode = path.stat().st_ino
    again = build.build_fmus(force=True, model="ACCPlant")[2]
    assert again == path
    assert path.stat().st_ino != inode  # replaced by rename, not rewritten in place
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize(
    ("changed", "rebuilt"),
    [
        ("CCCPlant/sources/model.c", {"CCCPlant"}),
        ("ACCPlant/sources/model.c", {"ACCPlant"}),
        ("common/sources/fmu_core.c", {"CCCPlant", "ACCPlant"}),
    ],
)
def test_changed_sources_rebuild_with_a_new_token(
    cache: Path, sources: Path, changed: str, rebuilt: set[str]
) -> None:
    """Each model's token covers its own files and the shared ones, and only those."""
    models = build.BUILTIN_MODELS
    old_tokens = {m: build.instantiation_token(m) for m in models}
    old = build.build_fmus()
    source = sources / changed
    source.write_text(source.read_text() + "\n/* a harmless change */\n")
    new_tokens = {m: build.instantiation_token(m) for m in models}
    assert {m for m in models if new_tokens[m] != old_tokens[m]} == rebuilt
    new = build.build_fmus()
    for model in models:
        for version in (2, 3):
            key = (model, version)
            assert (new[key] != old[key]) == (model in rebuilt)
            if model not in rebuilt:
                continue
            md = read_model_description(str(new[key]))
            assert md.guid == new_tokens[model]
            with zipfile.ZipFile(new[key]) as zf:
                header = zf.read(f"sources/{model}_token.h").decode()
                assert f'"{new_tokens[model]}"' in header
                assert "a harmless change" in zf.read(f"sources/{Path(changed).name}").decode()
            assert validate_fmu(str(new[key])) == []
            # The old FMU is still intact in its own cache entry.
            assert read_model_description(str(old[key])).guid == old_tokens[model]


def test_missing_compiler_is_a_build_error(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CC", "/nonexistent/bin/cc-that-is-not-there")
    with pytest.raises(BuildError, match=r"no C compiler found.*cc-that-is-not-there"):
        build.fmu_path(2)


def test_compile_error_names_command_and_stderr(
    cache: Path, sources: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    model_c = sources / "CCCPlant" / "sources" / "model.c"
    model_c.write_text(model_c.read_text() + "\nthis is not C;\n")
    with pytest.raises(BuildError) as info:
        build.fmu_path(3)
    message = str(info.value)
    assert "-std=c99" in message and "model.c" in message  # the command
    assert "error" in message  # the compiler's stderr
    assert not list(cache.rglob("*.fmu"))  # no half-written FMU
    assert not [p for p in cache.iterdir() if p.is_dir()]  # nor an empty cache entry
    assert validate_fmu(str(build.fmu_path(3, "ACCPlant"))) == []  # another model builds


def test_incomplete_sources_are_a_build_error(cache: Path, sources: Path) -> None:
    (sources / "third_party" / "fmi" / "fmi3Functions.h").unlink()
    with pytest.raises(BuildError, match=r"fmi3Functions\.h"):
        build.build_fmus()
    (sources / "ACCPlant" / "buildDescription.xml").unlink()
    with pytest.raises(BuildError, match=r"ACCPlant FMU sources are incomplete.*buildDescription"):
        build.fmu_path(2, "ACCPlant")


def test_concurrent_builds_share_one_result(cache: Path) -> None:
    script = textwrap.dedent(
        """
        from lbsc_fmi.plant.build import build_fmus
        paths = build_fmus()
        print(*sorted(map(str, paths.values())))
        """
    )
    env = dict(os.environ, LBSC_FMI_CACHE=str(cache))
    procs = [
        subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    outputs = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert all(out == outputs[0] for out in outputs)
    for path in outputs[0]:
        assert validate_fmu(path) == []
    assert len(list(cache.rglob("*.fmu"))) == 4
    assert not [p for p in cache.rglob("*") if p.name.startswith(".build-")]


def test_variable_table(cache: Path) -> None:
    rows = {row.name: row for row in build.fmu_variables(fmi_version=3)}
    assert rows["M"].causality == "parameter" and rows["M"].variability == "fixed"
    assert rows["M"].unit == "kg" and rows["M"].start == PlantParameters().M
    assert rows["M"].description
    assert rows["u4"].causality == "input" and rows["u4"].unit == "N"
    assert rows["headway"].causality == "output" and rows["headway"].start is None
    assert rows["time"].causality == "independent"
    names2 = [row.name for row in build.fmu_variables(build.fmu_path(2))]
    assert "time" not in names2 and "der(v4)" in names2
    acc = {row.name: row for row in build.fmu_variables(fmi_version=2, model="ACCPlant")}
    assert acc["v_lead"].causality == "input" and acc["v_lead"].start == 13.89
    assert acc["m"].unit == "kg" and acc["m"].start == AccPlantParameters().m


def test_variable_table_of_a_non_fmu_is_an_fmu_file_error(tmp_path: Path) -> None:
    from lbsc_fmi.errors import FmuFileError

    junk = tmp_path / "junk.fmu"
    junk.write_text("not a zip")
    with pytest.raises(FmuFileError):
        build.fmu_variables(junk)
