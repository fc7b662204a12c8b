"""The native FMUs' model descriptions (FMI 2.0 and 3.0, Co-Simulation), written from the
variables' specs (:mod:`lbsc_fmi.export.interface`) with the units, ranges and start values
the PythonFMU export states for them (:class:`~lbsc_fmi.export.build.VariableInfo`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from lxml import etree

from lbsc_fmi._version import __version__
from lbsc_fmi.export.build import VariableInfo, base_unit
from lbsc_fmi.export.interface import VariableSpec

__all__ = ["NativeDescription", "build_description", "model_description"]

_TYPES_3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@dataclass(frozen=True)
class NativeDescription:
    """What a native FMU's modelDescription.xml says besides its variables."""

    identifier: str
    token: str
    description: str
    step_size: float
    platform: str
    c_files: tuple[str, ...]


def _start(value: object, kind: str) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(value))  # type: ignore[call-overload]
    return repr(float(value))  # type: ignore[arg-type]


def _typed(spec: VariableSpec, info: VariableInfo | None) -> dict[str, str]:
    """The typed element's attributes: start, unit, min, max."""
    out: dict[str, str] = {}
    real = spec.kind == "Real"
    start = info.start if (real and info is not None and info.start is not None) else spec.start
    if spec.causality != "output" and start is not None:
        out["start"] = _start(start, spec.kind)
    if info is None or spec.kind == "Boolean":
        return out
    if info.unit and real:
        out["unit"] = info.unit
    for key, value in (("min", info.min), ("max", info.max)):
        if value is not None:
            out[key] = repr(float(value)) if real else str(int(value))
    return out


def _variability(spec: VariableSpec) -> str:
    if spec.causality == "parameter":
        return "fixed"
    return "continuous" if spec.kind == "Real" else "discrete"


def _units(root: etree._Element, infos: Mapping[str, VariableInfo]) -> None:
    units = sorted({i.unit for i in infos.values() if i.unit})
    if not units:
        return
    definitions = etree.SubElement(root, "UnitDefinitions")
    for unit in units:
        element = etree.SubElement(definitions, "Unit", name=unit)
        base = base_unit(unit)
        if base is not None:
            etree.SubElement(element, "BaseUnit", **base)


def _co_simulation(root: etree._Element, what: NativeDescription, three: bool) -> None:
    flags = {
        "modelIdentifier": what.identifier,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false",
    }
    if three:
        flags |= {
            "canGetAndSetFMUState": "false",
            "canSerializeFMUState": "false",
            "hasEventMode": "false",
            "providesIntermediateUpdate": "false",
        }
    else:
        flags |= {
            "canInterpolateInputs": "false",
            "canGetAndSetFMUstate": "false",
            "canSerializeFMUstate": "false",
        }
    cs = etree.SubElement(root, "CoSimulation", **flags)
    if not three:
        files = etree.SubElement(cs, "SourceFiles")
        for name in what.c_files:
            etree.SubElement(files, "File", name=name)


def model_description(
    specs: Sequence[VariableSpec],
    infos: Mapping[str, VariableInfo],
    what: NativeDescription,
    fmi_version: int,
) -> bytes:
    """modelDescription.xml of a native FMU: ``specs`` numbered in order (FMI 3.0: after
    ``time``)."""
    three = fmi_version == 3
    root = etree.Element(
        "fmiModelDescription",
        fmiVersion="3.0" if three else "2.0",
        modelName=what.identifier,
        **({"instantiationToken": what.token} if three else {"guid": what.token}),
        description=what.description,
        author="lbsc-fmi",
        generationTool=f"lbsc-fmi {__version__}",
        variableNamingConvention="structured",
    )
    _co_simulation(root, what, three)
    _units(root, infos)
    categories = etree.SubElement(root, "LogCategories")
    for name, text in (
        ("logEvents", "the life cycle (with debug logging on)"),
        ("logStatusWarning", "warnings"),
        ("logStatusError", "errors: a bad value, step or configuration"),
    ):
        etree.SubElement(categories, "Category", name=name, description=text)
    etree.SubElement(root, "DefaultExperiment", startTime="0.0", stepSize=repr(what.step_size))
    if not three:
        tool = etree.SubElement(
            etree.SubElement(root, "VendorAnnotations"), "Tool", name="lbsc-fmi"
        )
        etree.SubElement(tool, "Native", needs="libm", platforms=what.platform)
    variables = etree.SubElement(root, "ModelVariables")
    if three:
        etree.SubElement(
            variables,
            "Float64",
            name="time",
            valueReference="0",
            causality="independent",
            variability="continuous",
        )
    outputs: list[int] = []
    for vr, spec in enumerate(specs, start=1 if three else 0):
        variability = _variability(spec)
        common = {
            "name": spec.name,
            "valueReference": str(vr),
            "description": spec.description,
            "causality": spec.causality,
            "variability": variability,
        }
        typed = _typed(spec, infos.get(spec.name))
        if three:
            etree.SubElement(variables, _TYPES_3[spec.kind], **common, **typed)
        else:
            etree.SubElement(
                etree.SubElement(variables, "ScalarVariable", **common), spec.kind, **typed
            )
        if spec.causality == "output":
            outputs.append(vr)
    structure = etree.SubElement(root, "ModelStructure")
    if three:
        for tag in ("Output", "InitialUnknown"):
            for vr in outputs:
                etree.SubElement(structure, tag, valueReference=str(vr))
        annotation = etree.SubElement(
            etree.SubElement(root, "Annotations"), "Annotation", type="lbsc-fmi"
        )
        etree.SubElement(annotation, "Native", needs="libm", platforms=what.platform)
    else:
        for tag in ("Outputs", "InitialUnknowns"):
            group = etree.SubElement(structure, tag)
            for vr in outputs:
                etree.SubElement(group, "Unknown", index=str(vr + 1))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def build_description(identifier: str, c_files: Sequence[str]) -> bytes:
    """FMI 3.0's sources/buildDescription.xml: the C99 files and libm."""
    root = etree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = etree.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = etree.SubElement(configuration, "SourceFileSet", language="C99")
    for name in c_files:
        etree.SubElement(files, "SourceFile", name=name)
    etree.SubElement(configuration, "Library", name="m")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
