"""The build's derived parts (the rest is pyproject.toml): every package under ``lbsc_fmi/``
(found, not listed), the data packages, and the C extension modules, each built-in problem's
step kernel found by its file (``lbsc_fmi/problems/<name>/_ckernel.c``), so a new problem adds
no line here.

The compiled per-step core (:mod:`lbsc_fmi.control.core`) is plain C against the CPython API
(no NumPy headers, no other libraries); the NumPy / pure-Python implementation stays as the
reference it is tested against. Every C file on the path that decides a trajectory is compiled
with ``-ffp-contract=off`` and uses no BLAS and no platform libm for exp/log
(``lbsc_fmi/native/detmath.c``), so its results are the same bits on every CPU (README,
"Reproducibility"). ``LBSC_FMI_STRICT_C=1`` (CI) adds ``-Wall -Wextra -Werror``.
"""

from __future__ import annotations

import os
from pathlib import Path

from setuptools import Extension, find_packages, setup

NATIVE = "lbsc_fmi/native"
STRICT = ["-Wall", "-Wextra", "-Werror"] if os.environ.get("LBSC_FMI_STRICT_C") == "1" else []


def extension(
    name: str,
    sources: list[str],
    *,
    optimize: str = "-O2",
    native: tuple[str, ...] = (),
    depends: tuple[str, ...] = (),
    include: tuple[str, ...] = (),
    libraries: tuple[str, ...] = ("m",),
) -> Extension:
    """A C extension module; ``native``: the lbsc_fmi/native sources it links (their headers
    are its dependencies); ``libraries``: the system libraries it links."""
    return Extension(
        name,
        sources=[*sources, *(f"{NATIVE}/{n}.c" for n in native)],
        include_dirs=[*([NATIVE] if native else []), *include],
        depends=[*depends, *(f"{NATIVE}/{n}.h" for n in native)],
        extra_compile_args=[optimize, "-ffp-contract=off", *STRICT],
        libraries=[*libraries],
    )


CORE = [
    extension("lbsc_fmi._cdetmath", ["lbsc_fmi/_cdetmath.c"], native=("detmath",)),
    # -O3: the GP's vectorized updates; the same bits as -O2 (no contraction either way)
    extension(
        "lbsc_fmi.control.gp._cwindow",
        ["lbsc_fmi/control/gp/_cwindow.c"],
        optimize="-O3",
        native=("gp_window", "gp_refit", "lbfgsb", "detmath"),
        depends=("lbsc_fmi/control/gp/window_codes.h", f"{NATIVE}/clocks.h"),
        include=("lbsc_fmi/control/gp",),
    ),
    extension(
        "lbsc_fmi.control.qp._cscalar",
        ["lbsc_fmi/control/qp/_cscalar.c"],
        native=("scalar_qp", "detmath"),
    ),
    extension(
        "lbsc_fmi.plant._cstep",
        ["lbsc_fmi/plant/_cstep.c"],
        depends=("lbsc_fmi/plant/step_errors.h",),
    ),
    # a problem's kernel compiled at run time into a shared library (dlopen: -ldl)
    extension(
        "lbsc_fmi.problems._loaded_kernel",
        ["lbsc_fmi/problems/_loaded_kernel.c"],
        depends=("lbsc_fmi/problems/_kernel_common.h", "lbsc_fmi/problems/problem_kernel.h"),
        include=("lbsc_fmi/problems",),
        libraries=("m", "dl"),
    ),
]


def problem_kernel(source: Path) -> Extension:
    """A problem's step kernel: its Python wrapper (``_ckernel.c``) and its plain C kernel
    (``kernel.c``, ``kernel.h``: lbsc_fmi/problems/problem_kernel.h's contract). kernel.h
    includes problem_kernel.h by name (the native controller FMU's build copies the three
    into one folder), so lbsc_fmi/problems is on the include path."""
    kernel = extension(
        f"lbsc_fmi.problems.{source.parent.name}._ckernel",
        [source.as_posix(), source.with_name("kernel.c").as_posix()],
        depends=(
            "lbsc_fmi/problems/_kernel_common.h",
            "lbsc_fmi/problems/problem_kernel.h",
            "lbsc_fmi/problems/kernel_checks.h",
            source.with_name("kernel.h").as_posix(),
        ),
    )
    kernel.include_dirs.append("lbsc_fmi/problems")
    return kernel


KERNELS = [problem_kernel(s) for s in sorted(Path("lbsc_fmi/problems").glob("*/_ckernel.c"))]

setup(
    packages=[
        *find_packages(include=["lbsc_fmi", "lbsc_fmi.*"]),
        "lbsc_fmi.data.fmus",
        "lbsc_fmi.data.verification",
    ],
    ext_modules=[*CORE, *KERNELS],
)
