"""Trajectories kept from the evaluation for the report's plots, so no episode is run twice.

A worker returns, with each outcome of the controller under verification, the columns the
report would draw of its run (:func:`trace_arrays`: float64, the values the run recorded, with
every signal an STL formula may read: the report draws an STL requirement's robustness). The
campaign keeps them only for the outcomes that may still be drawn (:class:`Keeper`: the worst
failing one, the smallest margin of each traced requirement and of each violated one so far,
ties kept), written compressed beside the result store (``traces/<key>.npz``, atomically: a killed campaign leaves
either the whole file or none). The report reads a kept file instead of re-running the
scenario; a scenario without one (a store from before, a resumed campaign) is re-run as
before, so keeping is an optimisation that never changes what is drawn.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.control.problem import ControlProblem
from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.master.truth import clf_values, true_barrier_columns
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.verification.requirements.catalogue import Catalogue
from lbsc_fmi.verification.requirements.monitors import MONITORS
from lbsc_fmi.verification.requirements.monitors.temporal import StlParams, signal_names
from lbsc_fmi.verification.requirements.stl import parse_formula, signals_of
from lbsc_fmi.verification.results.outcomes import (
    JUDGED,
    ScenarioOutcome,
    ScenarioStatus,
    ScenarioVerdict,
)

__all__ = [
    "KEPT_DIR",
    "Keeper",
    "kept_path",
    "prune_kept",
    "read_kept",
    "stl_signals",
    "trace_arrays",
    "trace_columns",
    "write_kept",
]

KEPT_DIR = "traces"  # beside results.sqlite, in the campaign's --out directory


def stl_signals(catalogue: Catalogue, binding: ProblemBinding) -> tuple[str, ...]:
    """The signals the STL requirements of ``catalogue`` read, in order of first use (a
    traced case's columns must hold them all)."""
    names = signal_names(binding)
    read: dict[str, None] = {}
    for req in catalogue.requirement:
        if isinstance(req.params, StlParams):
            read.update(dict.fromkeys(signals_of(parse_formula(req.params.formula, names))))
    return tuple(read)


def trace_columns(
    binding: ProblemBinding,
    problem: ControlProblem,
    extra: Sequence[str] = (),
    *,
    reference: bool = False,
) -> tuple[str, ...]:
    """The record columns a traced case keeps: what the report plots, and ``extra``: the
    signals the catalogue's STL formulas read (:func:`stl_signals`; the report draws their
    robustness from them); ``reference``: the scenario has a reference input, so also each
    input's ``u_ref_<input>`` and ``intervention_<input>`` (plotted and tabled beside it)."""
    learned = (f"{k}_{ch}" for ch in problem.channel_names for k in ("mu", "sigma", "error"))
    tracked = (binding.tracked.column,) if binding.tracked is not None else ()
    plotted = (
        "time",
        *(t.column for t in binding.safety_traces),
        *tracked,
        *problem.input_names,
        *(f"{k}_{u}" for u in problem.input_names for k in ("u_ref", "intervention") if reference),
        problem.clf.name,
        "slack_safety",
        "slack_stability",
        *learned,
    )
    return tuple(dict.fromkeys((*plotted, *extra)))


def trace_arrays(
    result: RunResult, scenario: ScenarioBase, binding: ProblemBinding, extra: Sequence[str] = ()
) -> dict[str, Any]:
    """The columns of ``result`` a report draws (:func:`trace_columns`, with ``extra``), as
    float64 arrays:
    the recorded ones, and the true barriers and CLF derived from the run (as the monitors
    derive them)."""
    problem = binding.control_problem(scenario)
    traj = result.trajectory
    derived = true_barrier_columns(binding, problem, traj)
    derived[f"true_{problem.clf.name}"] = (
        clf_values(binding, problem, traj) if traj.n else np.zeros(0)
    )
    arrays: dict[str, Any] = {}
    reference = scenario.reference_input is not None and scenario.reference_input.active
    for name in trace_columns(binding, problem, extra, reference=reference):
        if name in traj.index:
            arrays[name] = np.array(traj[name], dtype=np.float64)
        elif name in derived:
            arrays[name] = np.array(derived[name], dtype=np.float64)
    return arrays


def kept_path(directory: Path, key: str) -> Path:
    return directory / f"{key}.npz"


def write_kept(directory: Path, key: str, arrays: dict[str, Any]) -> Path:
    """Write ``arrays`` compressed to ``directory/key.npz`` atomically (a temporary file in
    the same directory, then renamed over): a reader sees the whole file or none."""
    directory.mkdir(parents=True, exist_ok=True)
    path = kept_path(directory, key)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{key}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        os.chmod(tmp, 0o666 & ~_umask())  # as an ordinary file (mkstemp makes it 0600)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_kept(directory: Path | None, key: str) -> dict[str, list[float]] | None:
    """The kept columns of ``key`` as lists (what a traced case holds); None when there is
    no (readable) kept file: the caller re-runs the scenario."""
    if directory is None:
        return None
    path = kept_path(directory, key)
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name].tolist() for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        return None


def prune_kept(directory: Path, keep: Iterable[str]) -> None:
    """Delete the kept files in ``directory`` but those of ``keep`` (the cases drawn)."""
    wanted = set(keep)
    if not directory.is_dir():
        return
    for path in directory.glob("*.npz"):
        if path.stem not in wanted:
            path.unlink(missing_ok=True)


def _failure_rank(outcome: ScenarioOutcome, ids: Sequence[str]) -> tuple[int, float] | None:
    """worst_first's key of a failing outcome (None: it fails nothing)."""
    for i, rid in enumerate(ids):
        if outcome.verdicts.get(rid) == ScenarioVerdict.FAIL:
            m = outcome.margins.get(rid)
            return i, m if m is not None else 0.0
    return None


class Keeper:
    """Keeps the kept file of every outcome that may still be drawn, and of no other.

    The roles mirror :func:`.tracing.traced_cases`: the worst failing outcome (worst_first's
    order), per traced requirement the smallest judged margin, and per other requirement the
    smallest margin among the outcomes that violate it. An outcome that ties or
    beats a role's holder is kept; one beaten in every role it held is deleted. Only files
    this keeper wrote are ever deleted (a resumed campaign's earlier files stay).
    ``every_failure`` (search mode, whose shrunk counterexamples are drawn however small
    their margin): every failing outcome is kept until :meth:`settle` names the ones drawn.
    """

    def __init__(
        self, directory: Path, catalogue: Catalogue, *, every_failure: bool = False
    ) -> None:
        self.directory = directory
        self._every_failure = every_failure
        self._ids = [r.id for r in catalogue.requirement]
        self._traced = [r.id for r in catalogue.requirement if MONITORS[r.monitor].traced]
        self._best: dict[str, tuple[Any, set[str]]] = {}
        self._roles: dict[str, set[str]] = {}  # key -> the roles it holds
        self.written = 0

    def _ranks(self, outcome: ScenarioOutcome) -> dict[str, Any]:
        ranks: dict[str, Any] = {}
        if outcome.status == ScenarioStatus.FAILED and (rank := _failure_rank(outcome, self._ids)):
            ranks["failing"] = rank
            if self._every_failure:
                ranks[f"failure:{outcome.key}"] = 0  # its own role: never beaten
        for rid in self._ids:
            m = outcome.margins.get(rid)
            verdict = outcome.verdicts.get(rid)
            if m is None or verdict not in JUDGED:
                continue
            if rid in self._traced:
                ranks[rid] = m
            elif verdict == ScenarioVerdict.FAIL:  # a violated requirement's worst is drawn
                ranks[f"violated:{rid}"] = m
        return ranks

    def offer(self, outcome: ScenarioOutcome, arrays: dict[str, Any] | None) -> bool:
        """Keep ``arrays`` (the run of ``outcome``) if it may be drawn; True if kept."""
        if arrays is None:
            return False
        won = []
        for role, rank in self._ranks(outcome).items():
            best = self._best.get(role)
            if best is None or rank < best[0]:
                for loser in best[1] if best else ():
                    self._drop(loser, role)
                self._best[role] = (rank, {outcome.key})
                won.append(role)
            elif rank == best[0]:
                best[1].add(outcome.key)
                won.append(role)
        if not won:
            return False
        self._roles.setdefault(outcome.key, set()).update(won)
        write_kept(self.directory, outcome.key, arrays)
        self.written += 1
        return True

    def settle(self, drawn: Iterable[str]) -> None:
        """Release the ``every_failure`` roles of the failing outcomes not in ``drawn``."""
        keep = set(drawn)
        for key, roles in list(self._roles.items()):
            if key not in keep:
                for role in [r for r in roles if r.startswith("failure:")]:
                    self._drop(key, role)

    def _drop(self, key: str, role: str) -> None:
        roles = self._roles.get(key)
        if roles is None:
            return
        roles.discard(role)
        if not roles:
            del self._roles[key]
            kept_path(self.directory, key).unlink(missing_ok=True)
