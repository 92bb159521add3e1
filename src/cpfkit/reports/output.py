"""Writing an output directory all at once: never over existing files without force, never half.

Files are written into a temporary directory beside the target and moved into
place only when everything succeeded; a failure removes the temporary
directory and leaves the target as it was.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from cpfkit.errors import CpfkitError

__all__ = ["OutputError", "OutputExistsError", "atomic_directory", "atomic_file", "file_target"]


class OutputError(CpfkitError, OSError):
    """The output directory cannot be created where it was asked for."""


class OutputExistsError(OutputError, FileExistsError):
    """The output directory is not empty and ``force`` was not given."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _missing_parents(path: Path) -> list[Path]:
    """The ancestors of ``path`` that do not exist yet, nearest first."""
    missing = []
    for parent in path.absolute().parents:
        if parent.exists():
            break
        missing.append(parent)
    return missing


@contextmanager
def atomic_directory(target: str | Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary directory that replaces ``target`` when the block succeeds.

    Parameters
    ----------
    target : path
        The output directory. It may be missing or empty; a non-empty one is
        replaced only with ``force``. Missing parent directories are created,
        and removed again if the block fails.
    force : bool
        Replace a non-empty ``target``.

    Raises
    ------
    OutputExistsError
        If ``target`` is a file, or a non-empty directory and not ``force``;
        also at the end, if another run filled ``target`` meanwhile (the
        final rename fails rather than replace it; nothing is left behind).
    OutputError
        If a parent of ``target`` cannot be created (a file is in the way, no
        permission).

    Notes
    -----
    The directory that takes the place of ``target`` gets the permissions of
    a new directory under the current umask (not the 0700 of a temporary one).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with atomic_directory(out) as tmp:
    ...     _ = (tmp / "a.txt").write_text("1")
    >>> sorted(p.name for p in out.iterdir())
    ['a.txt']
    """
    shown = str(target)
    # The absolute, normalised path: "." or "run/.." must name the directory itself, so that
    # the temporary directory is created beside it, not inside it.
    out = Path(os.path.abspath(target))
    if out.parent == out:
        raise OutputError(f"--out {shown!r} is the root directory; choose a directory below it")
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"--out {shown!r} exists and is not a directory")
    try:
        if out.is_dir() and any(out.iterdir()) and not force:
            raise OutputExistsError(f"--out {shown!r} is not empty; use --force to replace it")
    except OSError as exc:
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"--out {shown!r} cannot be read: {exc.strerror or exc}") from None
    created = _missing_parents(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    except OSError as exc:
        _remove_empty(created)
        raise OutputError(f"--out {shown!r} cannot be created: {exc.strerror or exc}") \
            from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        _move_into_place(tmp, out, shown, force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(created)
        raise


def _move_into_place(tmp: Path, out: Path, shown: str, force: bool) -> None:
    """Rename ``tmp`` to ``out``; without ``force``, fail if ``out`` was filled meanwhile.

    Without ``force`` a single ``rename`` does it: it replaces a missing or empty
    directory and fails, atomically, on a non-empty one (another run that
    finished first), so two runs on the same ``out`` never replace each other.
    """
    if not force:
        try:
            os.rename(tmp, out)
        except OSError as exc:
            if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                raise OutputExistsError(
                    f"--out {shown!r} was written by another run meanwhile; use --force to "
                    "replace it") from None
            if exc.errno == errno.ENOTDIR:
                raise OutputExistsError(f"--out {shown!r} exists and is not a directory") \
                    from None
            raise OutputError(f"--out {shown!r} cannot be written: {exc.strerror or exc}") \
                from None
        return
    old = None
    try:
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, old / out.name)
        try:
            os.replace(tmp, out)
        except OSError:
            if old is not None:
                os.replace(old / out.name, out)
            raise
    except OSError as exc:
        raise OutputError(f"--out {shown!r} cannot be replaced: {exc.strerror or exc}") \
            from None
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)


def _remove_empty(directories: list[Path]) -> None:
    """Remove the directories this call created, nearest first, while they are empty."""
    for directory in directories:
        try:
            directory.rmdir()
        except OSError:
            return


def file_target(text: str, option: str, suffixes: tuple[str, ...], force: bool) -> Path:
    """Check an output file of ``option`` (e.g. ``--plot``) before any work is done.

    Raises
    ------
    OutputError
        For a suffix not in ``suffixes``, a missing directory, a directory in the way.
    OutputExistsError
        For an existing file without ``force``.
    """
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise OutputError(f"{option} must end in {', '.join(suffixes)}, got {text!r}")
    if not path.parent.is_dir():
        state = "is not a directory" if path.parent.exists() else "does not exist"
        raise OutputError(f"{option} directory {str(path.parent)!r} {state}")
    if path.is_dir():
        raise OutputError(f"{option} {text!r} is a directory; give a file name")
    if path.exists() and not force:
        raise OutputExistsError(f"{option} {text!r} exists; pass --force to overwrite it")
    return path


@contextmanager
def atomic_file(path: Path, option: str, force: bool) -> Iterator[str]:
    """Yield a temporary file name beside ``path`` that becomes ``path`` when the block succeeds.

    The move is atomic (same file system); without ``force`` it is a hard link,
    which fails rather than overwrite a file created in the meantime. Nothing
    is left behind on failure.
    """
    try:
        tmpdir = tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{option} {str(path)!r} cannot be written: "
                          f"{exc.strerror or exc}") from None
    tmp = os.path.join(tmpdir, path.name)
    try:
        yield tmp
        if force:
            os.replace(tmp, path)
        else:
            os.link(tmp, path)
    except FileExistsError:
        raise OutputExistsError(f"{option} {str(path)!r} exists; pass --force to "
                                "overwrite it") from None
    except IsADirectoryError:
        raise OutputError(f"{option} {str(path)!r} is a directory; give a file name") from None
    except OSError as exc:
        raise OutputError(f"{option} {str(path)!r} cannot be written: "
                          f"{exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
