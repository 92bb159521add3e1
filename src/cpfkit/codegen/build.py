"""Compile the generated C: a shared library for ctypes, cached by a hash of its inputs.

The cache key is the sha256 of the library sources (which name the law, so
the paper's and the smooth sigma are built apart), the compiler command and
the compiler's ``--version``; the library is built in a temporary directory
beside its final place and moved there atomically, so concurrent builds and
interrupted builds never leave a broken file under the final name. The
sha256 of each library is stored beside it (``NAME.so.sha256``); a cached
library that does not match it (truncated, corrupt) is rebuilt, and when the
cache cannot be written the library is built in a temporary directory of this
process, removed at exit.

The cache directory is ``$CPFKIT_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/cpfkit`` (``~/.cache/cpfkit``).
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

from cpfkit.codegen.package import CPackage, library_sources
from cpfkit.errors import CodegenError
from cpfkit.symbolic.path_family import ARC, PathFamily

if TYPE_CHECKING:
    from cpfkit.symbolic.control_law import PathFollowingLaw

__all__ = ["COMPILER", "LIBRARY_FLAGS", "OUTPUT", "build_library", "cache_dir", "cached_build",
           "run_compiler"]

#: C compiler used for the shared library (``$CC`` if set).
COMPILER = "gcc"
#: Flags of the shared library: the package's own warning flags, optimised, PIC.
#: ``-fno-semantic-interposition`` lets calls inside the library skip the PLT
#: (about 6 % of a fleet run); nothing interposes these symbols.
LIBRARY_FLAGS = ("-std=c99", "-O2", "-fPIC", "-fno-semantic-interposition", "-shared",
                 "-Wall", "-Wextra", "-Werror", "-pedantic")
#: Hex digits of the sha256 cache key in the library's file name: 80 bits, so two different
#: inputs share a name with probability below 1e-12 even in a cache of a million builds.
KEY_HEX_DIGITS = 20


def cache_dir() -> Path:
    """Directory of the build cache (created on demand by :func:`build_library`)."""
    explicit = os.environ.get("CPFKIT_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cpfkit"


def run_compiler(command: Sequence[str], cwd: str | Path | None = None
                 ) -> subprocess.CompletedProcess[str]:
    """Run a compiler command; a failure raises :class:`CodegenError` with its stderr."""
    try:
        return subprocess.run(list(command), check=True, capture_output=True, text=True,
                              cwd=cwd)
    except FileNotFoundError as exc:
        raise CodegenError(f"compiler not found: {command[0]!r} ({exc})") from None
    except subprocess.CalledProcessError as exc:
        raise CodegenError(f"command failed ({exc.returncode}): {' '.join(command)}\n"
                           f"{exc.stderr}") from None


def _compiler() -> str:
    return os.environ.get("CC") or COMPILER


@cache
def _compiler_version(cc: str) -> str:
    return run_compiler([cc, "--version"]).stdout


def build_library(precision: str = "double", *, cache: str | Path | None = None,
                  extra_flags: Sequence[str] = (), law: PathFollowingLaw | None = None,
                  family: PathFamily = ARC) -> Path:
    """Compile the controller library of :func:`library_sources` to a shared object.

    Parameters
    ----------
    precision : {"double", "float"}
        Arithmetic of the generated code.
    cache : path, optional
        Cache directory (default :func:`cache_dir`).
    extra_flags : sequence of str, optional
        More compiler flags (e.g. sanitizers); part of the cache key.
    law : PathFollowingLaw, optional
        The law of the controller (default: the paper's); part of the cache key.
    family : ArcFamily or CurveFamily, optional
        The paths' family (default: lines and circles); its curves are part of
        the sources, and so of the cache key.

    Returns
    -------
    pathlib.Path
        The shared library, reused when the same sources, flags and compiler
        were built before.

    Raises
    ------
    CodegenError
        If the compiler is missing or fails, or ``law`` is not a PathFollowingLaw.
    """
    package: CPackage = library_sources(precision, law, family)  # type: ignore[arg-type]
    cc = _compiler()
    flags = [*LIBRARY_FLAGS, *extra_flags]
    stem = f"libcpf-{precision}-{package.law.sigma_kind}-{family.kind}"
    return cached_build(stem, package.files,
                        [[cc, *flags, "-o", OUTPUT, "cpf_gen.c", "cpf.c", "-lm"]], cache)


#: Placeholder for the shared object's path in the commands of :func:`cached_build`.
OUTPUT = "{out}"


def cached_build(stem: str, files: Mapping[str, str], commands: Sequence[Sequence[str]],
                 cache: str | Path | None = None) -> Path:
    """Build a shared object from ``files`` by ``commands``, cached by a hash of everything.

    The commands run in a temporary directory holding ``files``; :data:`OUTPUT` in a
    command stands for the shared object it writes. The key is the sha256 of the files,
    the commands and the compiler's ``--version``; the object is moved into place
    atomically with its sha256 beside it (see the module notes).
    """
    cc = _compiler()
    version = _compiler_version(cc)
    key = hashlib.sha256()
    for name, text in files.items():
        key.update(name.encode() + b"\0" + text.encode() + b"\0")
    for command in commands:
        key.update("\0".join(command).encode() + b"\1")
    key.update(version.encode())
    root = Path(os.path.abspath(cache if cache is not None else cache_dir()))  # cwd=build below
    digest = key.hexdigest()[:KEY_HEX_DIGITS]
    target = root / f"{stem}-{digest}.so"
    if target.is_file():
        if _intact(target):
            return target
        _discard(target)  # truncated or corrupt (an interrupted copy, a full disk): rebuild it
    try:
        root.mkdir(parents=True, exist_ok=True)
        build = tempfile.mkdtemp(prefix=".build-", dir=root)
    except OSError:
        # The cache cannot be written: build for this process only, in a private temporary
        # directory that is removed when the process exits.
        root = Path(tempfile.mkdtemp(prefix="cpfkit-build-"))
        atexit.register(shutil.rmtree, root, ignore_errors=True)
        target = root / target.name
        build = tempfile.mkdtemp(prefix=".build-", dir=root)
    try:
        for name, text in files.items():
            (Path(build) / name).write_text(text, encoding="utf-8")
        out = Path(build) / target.name
        for command in commands:
            run_compiler([str(out) if c == OUTPUT else c for c in command], cwd=build)
        checksum = Path(build) / _checksum_of(target).name
        checksum.write_text(_sha256(out), encoding="ascii")
        os.replace(checksum, _checksum_of(target))
        os.replace(out, target)
    except OSError as exc:
        raise CodegenError(f"the C library cannot be written to the build cache {str(root)!r} "
                           f"($CPFKIT_CACHE_DIR): {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(build, ignore_errors=True)
    return target


def _checksum_of(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _intact(library: Path) -> bool:
    """Whether ``library`` is the file that was built: its sha256 is the one stored beside it.

    A truncated or corrupt shared object must not reach the dynamic loader: it
    may fail to load or, mapped beyond its end, kill the process with SIGBUS.
    A library without its checksum (an older cache) is rebuilt once.
    """
    try:
        return _checksum_of(library).read_text(encoding="ascii").strip() == _sha256(library)
    except (OSError, UnicodeDecodeError):
        return False


def _discard(library: Path) -> None:
    for path in (library, _checksum_of(library)):
        try:
            path.unlink()
        except OSError:
            pass  # read-only cache: the rebuilt library replaces it, or the build says why
