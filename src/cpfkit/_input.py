"""Reading an input file (scenario, graph) safely: bounded in size, strictly UTF-8.

The error class is the caller's, and the message names the file: a file
beyond :data:`~cpfkit.limits.MAX_INPUT_BYTES` is refused without reading it
all (``/dev/zero`` included), and bytes that are not UTF-8 are reported with
their offset. :class:`OSError` (a missing file, a directory) is left to the
caller, which knows how to word it.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from cpfkit.limits import MAX_INPUT_BYTES

__all__ = ["read_input_text"]


def read_input_text(path: Path, what: str, error: type[Exception]) -> str:
    """The text of ``path`` (``what`` names it in messages, e.g. ``"scenario"``).

    Raises
    ------
    error
        If the file is larger than :data:`~cpfkit.limits.MAX_INPUT_BYTES` or is not UTF-8.
    OSError
        If it cannot be opened or read.
    """
    with open(path, "rb") as stream:
        info = os.fstat(stream.fileno())
        if stat.S_ISREG(info.st_mode) and info.st_size > MAX_INPUT_BYTES:
            size = info.st_size
        else:
            data = stream.read(MAX_INPUT_BYTES + 1)
            size = len(data)
    if size > MAX_INPUT_BYTES:
        more = "" if size <= MAX_INPUT_BYTES + 1 else f" ({size} bytes)"
        raise error(f"{what} {str(path)!r} cannot be read: it is larger than {MAX_INPUT_BYTES} "
                    f"bytes{more} (limits.MAX_INPUT_BYTES)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} cannot be read: it is not UTF-8 (byte "
                    f"0x{data[exc.start]:02x} at offset {exc.start}: {exc.reason})") from None
