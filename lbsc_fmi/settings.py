"""How the episodes of a run are made: one frozen :class:`RunSettings`, built once (by the
command line or a caller) and carried whole from a campaign's options through its plan and
tasks to every :func:`~lbsc_fmi.master.cosim.run_episode`; and the :class:`Engine` records
every layer asks what an engine is.

What runs an episode is ``engine``: the native master (lbsc-fmi's own), or the exported loop
(plant, controller and scenario-source FMUs as one SSP archive) in libcosim or FMPy's SSP
runner (:mod:`lbsc_fmi.engines`). With the native master, ``emulation`` names an engine whose
run it reproduces: both engines are Jacobi (every FMU steps in parallel; the plant runs step k
with the decision of step k-1), and each has one more documented difference from a plain
Jacobi master, measured and pinned in tests/test_engines.py:

* libcosim keeps time on an integer nanosecond grid and hands each FMU ``t_k+1 - t_k`` as a
  double, a few ulp off h (``clock="nanoseconds"``);
* FMPy's SSP runner sets every connector to 0 before its loop, so the plant's first step runs
  with every input 0 (``zero_first_inputs``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, TypeVar

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = [
    "ENGINES",
    "ENGINE_NAMES",
    "FMPY_SSP",
    "LIBCOSIM",
    "NATIVE",
    "Engine",
    "RunSettings",
    "engine_named",
]

S = TypeVar("S", bound=ScenarioBase)


@dataclass(frozen=True)
class Engine:
    """A co-simulation engine episodes run in, and how the native master reproduces its run."""

    name: str
    jacobi: bool  # every FMU steps in parallel: the plant runs step k with decision k-1
    clock: str = "exact"  # "nanoseconds": an integer nanosecond clock (libcosim)
    zero_first_inputs: bool = False  # the plant's first step runs with every input 0 (FMPy)
    modules: tuple[tuple[str, str], ...] = ()  # (module, package) an exported run imports
    description: str = ""

    @property
    def exported(self) -> bool:
        """Runs the exported loop (not lbsc-fmi's own master)."""
        return self.name != "native"

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        # a registered engine unpickles (in a worker process) as the registered object itself
        return (engine_named, (self.name,))


NATIVE = Engine("native", jacobi=False, description="lbsc-fmi's own master")
LIBCOSIM = Engine(
    "libcosim",
    jacobi=True,
    clock="nanoseconds",
    modules=(("libcosimpy.CosimExecution", "libcosimpy"), ("pythonfmu", "pythonfmu")),
    description="libcosim (Jacobi, an integer-nanosecond clock)",
)
FMPY_SSP = Engine(
    "fmpy-ssp",
    jacobi=True,
    zero_first_inputs=True,
    modules=(("fmpy.ssp.simulation", "fmpy"), ("pythonfmu", "pythonfmu")),
    description="FMPy's SSP runner (Jacobi, every input 0 over the first step)",
)
#: Every engine, by name.
ENGINES: dict[str, Engine] = {e.name: e for e in (NATIVE, LIBCOSIM, FMPY_SSP)}
ENGINE_NAMES: tuple[str, ...] = tuple(ENGINES)


def engine_named(name: str, what: str = "engine") -> Engine:
    """The engine called ``name``; ConfigError (naming ``what``) for another name."""
    if name not in ENGINES:
        raise ConfigError(f"{what}: {name!r} is not one of {', '.join(ENGINES)}")
    return ENGINES[name]


@dataclass(frozen=True)
class RunSettings:
    """How every episode of a run is made (see the module docstring)."""

    problem: str = "ccc"  # the problem binding's reference (a name or a problem file)
    fmi_version: int = 2
    engine: Engine = NATIVE  # what runs the episodes
    emulation: Engine | None = None  # with the native master: the engine it reproduces
    core: str | None = None  # the controllers' per-step core (None: compiled when built)

    @classmethod
    def of(
        cls,
        problem: str = "ccc",
        *,
        fmi_version: int = 2,
        engine: str = "native",
        emulation: str | None = None,
        core: str | None = None,
    ) -> RunSettings:
        """Settings from names (a command line's), checked: ConfigError names every wrong
        one."""
        settings = cls(
            problem=problem,
            fmi_version=fmi_version,
            engine=engine_named(engine),
            emulation=None if emulation is None else engine_named(emulation, "engine emulation"),
            core=core,
        )
        found = settings.problems()
        if found:
            raise ConfigError("; ".join(found))
        return settings

    def problems(self) -> list[str]:
        from lbsc_fmi.control.core import CORES

        out = []
        if self.fmi_version not in (2, 3):
            out.append(f"fmi_version: {self.fmi_version!r} is not 2 or 3")
        if self.core is not None and self.core not in CORES:
            out.append(f"core: {self.core!r} is not one of {', '.join(CORES)}")
        if self.engine.exported and self.fmi_version != 2:
            out.append(
                f"fmi_version: {self.fmi_version} cannot be used with engine "
                f"{self.engine.name!r}: the exported loop is FMI 2.0 (libcosim and FMPy's "
                "SSP runner read FMI 2.0 only)"
            )
        if self.emulation is not None:
            if self.engine.exported:
                out.append(
                    f"engine emulation: cannot be used with engine {self.engine.name!r} (the "
                    "emulation is the native master reproducing an engine; choose one)"
                )
            elif not self.emulation.exported:
                out.append("engine emulation: the native master emulates an engine, not itself")
        return out

    def coupling_problem(self, coupling: str | None) -> str | None:
        """Why a coupling override ``coupling`` cannot be used with these settings (None: it
        can); an engine, run or emulated, is Jacobi."""
        if coupling is None or coupling == "jacobi" or not self.jacobi:
            return None
        return (
            f"coupling: {coupling!r} cannot be used with engine {self.named_engine!r}: the "
            "engine steps all FMUs in parallel (Jacobi); use coupling 'jacobi' or leave it out"
        )

    @property
    def jacobi(self) -> bool:
        """The episodes are Jacobi: run by an engine that is, or emulating one."""
        return self.engine.jacobi or (self.emulation is not None and self.emulation.jacobi)

    @property
    def named_engine(self) -> str:
        """The engine whose semantics the episodes have (what a replay file records)."""
        return (self.emulation or self.engine).name

    def resolved(self) -> RunSettings:
        """These settings with the core resolved (``compiled`` when built, else reference)."""
        from lbsc_fmi.control.core import resolve_core

        return dataclasses.replace(self, core=resolve_core(self.core))

    def for_scenario(self, scenario: S) -> S:
        """``scenario`` with the coupling these settings imply: Jacobi when an engine runs or
        is emulated, whatever the scenario says (the engine decides, as its run does; the
        controller then learns against the input the plant really ran with, as the exported
        controller does)."""
        if self.jacobi and scenario.coupling != "jacobi":
            return scenario.replace(coupling="jacobi")
        return scenario
