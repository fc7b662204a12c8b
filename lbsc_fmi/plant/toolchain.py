"""The machine side of the FMU build: platform names, the C compiler, the cache and its keys,
the inter-process lock.

The compiler is ``$CC`` (default ``cc``), split like a shell would. The cache is
``$LBSC_FMI_CACHE``, else ``$XDG_CACHE_HOME/lbsc-fmi``, else ``~/.cache/lbsc-fmi``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import platform
import shlex
import shutil
import struct
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from lbsc_fmi.errors import BuildError
from lbsc_fmi.plant.fmu_sources import check_version, source_digest

__all__ = [
    "binary_platform",
    "cache_dir",
    "cache_key",
    "compile_library",
    "compiler",
    "locked",
    "shared_library_suffix",
    "toolchain_identity",
]

#: Bumped when the way an FMU is assembled changes (part of the cache key, not of the token).
_LAYOUT_VERSION = "2"
# -ffp-contract=off: no FMA contraction on any target, so the plant computes the same bits on
# every CPU (README, "Reproducibility")
CFLAGS = (
    "-std=c99",
    "-O2",
    "-ffp-contract=off",
    "-shared",
    "-fPIC",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
)
LDFLAGS = ("-lm",)
_COMPILE_TIMEOUT_S = 300.0


def binary_platform(fmi_version: int = 2) -> str:
    """Name of the ``binaries/`` sub-directory for this machine.

    FMI 2.0 uses ``linux64``, ``darwin64``, ``win64`` (``...32`` on 32-bit x86), FMI 3.0 the
    platform tuple ``<arch>-<os>`` such as ``x86_64-linux`` or ``aarch64-darwin``.
    """
    version = check_version(fmi_version)
    if sys.platform.startswith("linux"):
        system = "linux"
    elif sys.platform == "darwin":
        system = "darwin"
    elif sys.platform.startswith(("win", "cygwin")):
        system = "windows"
    else:
        raise BuildError(f"unsupported operating system for the plant FMU: {sys.platform}")
    machine = platform.machine().lower()
    bits = struct.calcsize("P") * 8
    if machine in {"aarch64", "arm64"}:
        arch = "aarch64"
    elif machine in {"x86_64", "amd64", "i386", "i686", "x86", "x86pc"}:
        arch = "x86_64" if bits == 64 else "x86"
    else:
        raise BuildError(f"unsupported machine architecture for the plant FMU: {machine}")
    if version == 3:
        return f"{arch}-{system}"
    return {"linux": "linux", "darwin": "darwin", "windows": "win"}[system] + str(bits)


def shared_library_suffix() -> str:
    if sys.platform == "darwin":
        return ".dylib"
    if sys.platform.startswith(("win", "cygwin")):
        return ".dll"
    return ".so"


def cache_dir() -> Path:
    """Root of the FMU build cache (created on demand)."""
    explicit = os.environ.get("LBSC_FMI_CACHE")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg).expanduser() / "lbsc-fmi"
    return Path.home() / ".cache" / "lbsc-fmi"


def compiler() -> list[str]:
    """The C compiler command (``$CC`` split like a shell would, default ``cc``), resolved."""
    spec = os.environ.get("CC", "").strip() or "cc"
    try:
        argv = shlex.split(spec)
    except ValueError as exc:
        raise BuildError(f"cannot parse $CC={spec!r}: {exc}") from exc
    resolved = shutil.which(argv[0])
    if resolved is None:
        raise BuildError(
            f"no C compiler found: {argv[0]!r} is not on PATH (command {shlex.join(argv)}); "
            "install a C99 compiler (e.g. gcc or clang) or set $CC"
        )
    return [resolved, *argv[1:]]


@functools.lru_cache(maxsize=8)
def _compiler_identity(argv: tuple[str, ...], mtime_ns: int) -> str:
    """First line of ``<cc> --version`` (part of the cache key); the mtime invalidates it."""
    del mtime_ns
    try:
        out = subprocess.run(
            [*argv, "--version"], capture_output=True, text=True, timeout=60, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    lines = (out.stdout or out.stderr).strip().splitlines()
    return lines[0] if lines else ""


def cache_key(model: str, fmi_version: int, command: list[str]) -> str:
    """Hash of (model, sources, compiler and its ``--version``, flags, FMI version, platform)."""
    try:
        mtime = os.stat(command[0]).st_mtime_ns
    except OSError:
        mtime = 0
    parts = [
        _LAYOUT_VERSION,
        model,
        source_digest(model),
        shlex.join(command),
        _compiler_identity(tuple(command), mtime),
        shlex.join(CFLAGS + LDFLAGS),
        str(fmi_version),
        binary_platform(fmi_version),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]


def toolchain_identity(command: list[str]) -> str:
    """The compiler side of a cache key: the command, its ``--version``, the flags."""
    try:
        mtime = os.stat(command[0]).st_mtime_ns
    except OSError:
        mtime = 0
    return "\n".join(
        (
            shlex.join(command),
            _compiler_identity(tuple(command), mtime),
            shlex.join(CFLAGS + LDFLAGS),
        )
    )


@contextlib.contextmanager
def locked(lock_file: Path) -> Iterator[None]:
    """An exclusive inter-process lock (``fcntl.flock``; no-op where fcntl does not exist)."""
    lock_file.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_file, "a+b") as handle:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            yield
            return
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def compile_library(command: list[str], c_files: list[str], sources: Path, output: Path) -> None:
    """Compile ``c_files`` (names relative to ``sources``, the working directory, so that no
    temporary path ends up in the binary) into the shared library ``output``."""
    output.parent.mkdir(parents=True, exist_ok=True)
    argv = [*command, *CFLAGS, "-I.", *c_files, "-o", str(output), *LDFLAGS]
    try:
        result = subprocess.run(
            argv,
            capture_output=True,
            text=True,
            timeout=_COMPILE_TIMEOUT_S,
            check=False,
            cwd=sources,
        )
    except FileNotFoundError as exc:
        raise BuildError(
            f"no C compiler found: cannot run {shlex.join(argv)}: {exc}; "
            "install a C99 compiler or set $CC"
        ) from exc
    except (OSError, subprocess.SubprocessError) as exc:
        raise BuildError(f"cannot run the C compiler: {shlex.join(argv)}: {exc}") from exc
    if result.returncode != 0 or not output.is_file():
        raise BuildError(
            f"compiling the plant FMU failed (exit status {result.returncode}):\n"
            f"  {shlex.join(argv)}\n{result.stderr.strip() or result.stdout.strip()}"
        )
