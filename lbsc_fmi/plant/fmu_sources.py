"""The C sources of the plant FMUs in ``fmus/``: which files define a model, their digest, the
instantiation token, and staging them flat into an FMU's ``sources/`` folder.

Layout (see ``fmus/README.md``)::

    fmus/third_party/fmi/           official FMI 2.0 / 3.0 headers
    fmus/common/sources/            fmu_core.c, fmu_core.h, fmi2Functions.c, fmi3Functions.c
                                    (the model-independent core and the two FMI wrappers)
    fmus/<Model>/sources/           model.c, model.h (the model's equations and variables)
    fmus/<Model>/modelDescription_fmi2.xml.in, modelDescription_fmi3.xml.in
    fmus/<Model>/buildDescription.xml (FMI 3.0 sources/buildDescription.xml)

The instantiation token (FMI 2.0 ``guid``, FMI 3.0 ``instantiationToken``) is derived from the
SHA-256 of every file that defines the model, written into ``modelDescription.xml`` and into the
generated header ``<Model>_token.h`` that is packed with the sources, so any change of the
sources gives a new token, and a binary and a model description from different builds refuse
to work together.
"""

from __future__ import annotations

import hashlib
import re
import shutil
from pathlib import Path

from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.errors import BuildError, ConfigError

__all__ = [
    "BUILTIN_MODELS",
    "FMI_VERSIONS",
    "MODEL_IDENTIFIER",
    "check_model",
    "check_version",
    "defining_files",
    "instantiation_token",
    "model_description",
    "source_digest",
    "sources_root",
    "stage_sources",
    "token_header_name",
]

#: The default model (the paper's connected-cruise-control benchmark).
MODEL_IDENTIFIER = "CCCPlant"
FMI_VERSIONS = (2, 3)

TOKEN_PLACEHOLDER = "@INSTANTIATION_TOKEN@"
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
_COMMON = "common/sources"
_CORE_SOURCES = ("fmu_core.c", "fmu_core.h")
_MODEL_SOURCES = ("model.c", "model.h")
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def check_version(fmi_version: int) -> int:
    if isinstance(fmi_version, bool) or fmi_version not in FMI_VERSIONS:
        raise ConfigError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    return int(fmi_version)


def check_model(model: str) -> str:
    """``model`` if it names a model under ``fmus/`` (a directory with ``sources/model.c``),
    else ConfigError listing the models there are."""
    if not isinstance(model, str) or not _IDENTIFIER.match(model):
        raise ConfigError(f"model must be a model identifier such as 'CCCPlant', got {model!r}")
    root = fmu_sources_dir()
    if not (root / model / "sources" / "model.c").is_file():
        available = sorted(p.parent.parent.name for p in root.glob("*/sources/model.c"))
        raise ConfigError(
            f"unknown model {model!r}: no {root / model / 'sources' / 'model.c'} (models "
            f"here: {', '.join(available) or 'none'})"
        )
    return model


def _builtin_models() -> tuple[str, ...]:
    """Every model under ``fmus/`` (a directory with ``sources/model.c``), the default first:
    a new plant is a new directory, not a new entry in a list."""
    found = sorted(p.parent.parent.name for p in fmu_sources_dir().glob("*/sources/model.c"))
    return tuple(sorted(found, key=lambda model: model != MODEL_IDENTIFIER))


#: The models ``build_fmus()`` builds (the CCC benchmark and the adaptive cruise control
#: plant today), found in ``fmus/``.
BUILTIN_MODELS = _builtin_models()


def defining_files(model: str = MODEL_IDENTIFIER) -> tuple[str, ...]:
    """Paths relative to ``fmus/`` of every file that defines ``model``'s FMUs, in the fixed
    order in which the token hashes them."""
    return (
        *(f"third_party/fmi/{name}" for version in FMI_VERSIONS for name in FMI_HEADERS[version]),
        *(f"{_COMMON}/{name}" for name in _CORE_SOURCES),
        *(f"{_COMMON}/fmi{version}Functions.c" for version in FMI_VERSIONS),
        *(f"{model}/sources/{name}" for name in _MODEL_SOURCES),
        *(f"{model}/modelDescription_fmi{version}.xml.in" for version in FMI_VERSIONS),
        f"{model}/buildDescription.xml",
    )


def sources_root(model: str = MODEL_IDENTIFIER) -> Path:
    """``fmus/``, checked to hold every defining file of ``model`` (BuildError names those
    missing)."""
    root = fmu_sources_dir()
    missing = [name for name in defining_files(check_model(model)) if not (root / name).is_file()]
    if missing:
        raise BuildError(f"the {model} FMU sources are incomplete in {root}: missing {missing}")
    return root


def source_digest(model: str = MODEL_IDENTIFIER) -> str:
    """SHA-256 (hex) of every file that defines ``model``'s FMUs: C sources, FMI headers,
    templates (each hashed as ``path NUL length NUL bytes``)."""
    root = sources_root(model)
    digest = hashlib.sha256()
    for name in defining_files(model):
        data = (root / name).read_bytes()
        digest.update(name.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return digest.hexdigest()


def instantiation_token(model: str = MODEL_IDENTIFIER) -> str:
    """The GUID / instantiation token of ``model``'s sources, ``{8-4-4-4-12}`` hex digits."""
    h = source_digest(model)[:32]
    return f"{{{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}}}"


def token_header_name(model: str = MODEL_IDENTIFIER) -> str:
    return f"{model}_token.h"


def _token_header(model: str, token: str) -> str:
    guard = f"{model.upper()}_TOKEN_H"
    return (
        "/* Generated by lbsc_fmi.plant.build: the instantiation token of these sources\n"
        f" * (first 128 bits of the SHA-256 of the {model} sources, FMI headers and model-\n"
        " * description templates). It must equal the guid / instantiationToken in\n"
        " * modelDescription.xml. Do not edit. */\n"
        f"#ifndef {guard}\n"
        f"#define {guard}\n"
        f'#define MODEL_INSTANTIATION_TOKEN "{token}"\n'
        "#endif\n"
    )


def stage_sources(root: Path, model: str, fmi_version: int, token: str, sources: Path) -> list[str]:
    """Copy ``model``'s sources for one FMI version (flat) into ``sources``, with the token
    header and (FMI 3.0) ``buildDescription.xml``; return the names of the .c files."""
    sources.mkdir(parents=True)
    wrapper = f"fmi{fmi_version}Functions.c"
    for name in _MODEL_SOURCES:
        shutil.copyfile(root / model / "sources" / name, sources / name)
    for name in (*_CORE_SOURCES, wrapper):
        shutil.copyfile(root / _COMMON / name, sources / name)
    for name in FMI_HEADERS[fmi_version]:
        shutil.copyfile(root / "third_party" / "fmi" / name, sources / name)
    (sources / token_header_name(model)).write_text(_token_header(model, token), encoding="utf-8")
    if fmi_version == 3:
        shutil.copyfile(root / model / "buildDescription.xml", sources / "buildDescription.xml")
    return ["model.c", "fmu_core.c", wrapper]


def model_description(root: Path, model: str, fmi_version: int, token: str) -> str:
    """``modelDescription.xml`` of ``model`` for ``fmi_version``, with the token filled in."""
    template = root / model / f"modelDescription_fmi{fmi_version}.xml.in"
    text = template.read_text(encoding="utf-8")
    if TOKEN_PLACEHOLDER not in text:
        raise BuildError(f"{template} has no {TOKEN_PLACEHOLDER} placeholder")
    return text.replace(TOKEN_PLACEHOLDER, token)
