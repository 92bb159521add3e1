"""Writing an output directory all at once: never over existing files without force, never half.

Files are written into a temporary directory beside the target and moved into
place only when everything succeeded; a failure removes the temporary
directory and leaves the target as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from cpfkit.errors import CpfkitError

__all__ = ["OutputError", "OutputExistsError", "atomic_directory"]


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
        If ``target`` is a file, or a non-empty directory and not ``force``.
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
    out = Path(target)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"--out {str(out)!r} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise OutputExistsError(f"--out {str(out)!r} is not empty; use --force to replace it")
    created = _missing_parents(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    except OSError as exc:
        _remove_empty(created)
        raise OutputError(f"--out {str(out)!r} cannot be created: {exc.strerror or exc}") \
            from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(created)
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / out.name)
    try:
        os.replace(tmp, out)
    except OSError:
        if old is not None:
            os.replace(old / out.name, out)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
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
