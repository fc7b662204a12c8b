"""Compiling a symbolic problem's generated C kernel into a shared library (cached like the
plant FMUs, by a hash of the generated sources and the toolchain) and loading it as the
compiled core's step kernel (:class:`lbsc_fmi.problems._loaded_kernel.LoadedKernel`).

The folder it is built in holds ``kernel.c`` and ``kernel.h`` next to the library: the sources
a native controller FMU of the problem compiles (:mod:`lbsc_fmi.export.native`).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lbsc_fmi.plant.toolchain import (
    cache_dir,
    compile_library,
    compiler,
    locked,
    shared_library_suffix,
    toolchain_identity,
)
from lbsc_fmi.symbolic.codegen import generate_kernel
from lbsc_fmi.symbolic.model import Derived

__all__ = ["kernel_folder", "load_kernel"]

_HERE = Path(__file__).resolve().parent.parent  # lbsc_fmi/
_SUPPORT = (
    _HERE / "problems" / "problem_kernel.h",
    _HERE / "native" / "detmath.h",
    _HERE / "native" / "detmath.c",
)
_LIBRARY = "kernel" + shared_library_suffix()


def kernel_folder(derived: Derived, error_map: np.ndarray) -> Path:
    """The folder of the problem's generated kernel (``kernel.c``, ``kernel.h``, the shared
    library), generated and compiled on first use (and looked up once per process)."""
    return _kernel_folder(
        derived.model.key(), tuple(error_map.reshape(-1).tolist()), error_map.shape
    )


@functools.lru_cache(maxsize=64)
def _kernel_folder(key: Any, flat: tuple[float, ...], shape: tuple[int, ...]) -> Path:
    derived = Derived.of(key.model)
    error_map = np.array(flat, dtype=float).reshape(shape)
    header, source = generate_kernel(derived, "sym", error_map)
    command = compiler()
    digest = hashlib.sha256((header + source + toolchain_identity(command)).encode())
    for path in _SUPPORT:
        digest.update(path.read_bytes())
    name = f"sym_{digest.hexdigest()[:16]}"
    folder = cache_dir() / "kernels" / name
    with locked(cache_dir() / "kernels" / f"{name}.lock"):
        if not (folder / _LIBRARY).is_file():
            header, source = generate_kernel(derived, name, error_map)
            folder.parent.mkdir(parents=True, exist_ok=True)
            work = Path(tempfile.mkdtemp(prefix=".build-", dir=folder.parent))
            try:
                (work / "kernel.h").write_text(header, encoding="utf-8")
                (work / "kernel.c").write_text(source, encoding="utf-8")
                for path in _SUPPORT:
                    shutil.copyfile(path, work / path.name)
                library = work / _LIBRARY
                compile_library(
                    [*command, "-DLBSC_KERNEL_LIBRARY"], ["kernel.c", "detmath.c"], work, library
                )
                if folder.exists():  # a half-built folder of an interrupted build
                    shutil.rmtree(folder)
                os.replace(work, folder)
            finally:
                shutil.rmtree(work, ignore_errors=True)
    return folder


def load_kernel(folder: Path, constants: list[float]) -> Any:
    """The compiled core's step kernel from the library in ``folder``."""
    from lbsc_fmi.problems._loaded_kernel import LoadedKernel

    return LoadedKernel(str(folder / _LIBRARY), constants)
