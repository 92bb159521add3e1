"""The one way cpfkit makes the read-only arrays that its frozen dataclasses hold."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import DTypeLike

__all__ = ["readonly"]


def readonly(value: Any, dtype: DTypeLike = None, *, copy: bool = True,
             shape: tuple[int, ...] | None = None, finite: bool = False, name: str = "array",
             error: type[Exception] = ValueError) -> np.ndarray:
    """Return ``value`` as a read-only, C-contiguous numpy array.

    Parameters
    ----------
    value : array_like
    dtype : data-type, optional
        Convert to this type (default: keep numpy's choice for ``value``).
    copy : bool, optional
        True (default): the result never shares memory with ``value``, so
        neither can change the other. False: ``value`` is handed over (an
        array the caller has just built and keeps no writable reference to);
        it is frozen in place, and copied only when ``dtype`` or contiguity
        requires it. Use False only for such fresh arrays (large results).
    shape : tuple of int, optional
        Required shape; a different one raises ``error``.
    finite : bool, optional
        Require every entry to be finite; otherwise raise ``error``.
    name : str, optional
        Field name used in the messages.
    error : type of Exception, optional
        Raised by the checks (e.g. :class:`~cpfkit.errors.ScenarioError`).

    Raises
    ------
    error
        ``"{name} must have shape {shape}, got {actual}"`` or
        ``"{name} must be finite, got [...]"``.

    Examples
    --------
    >>> a = np.zeros(2)
    >>> b = readonly(a)
    >>> b.flags.writeable, a.flags.writeable, np.shares_memory(a, b)
    (False, True, False)
    >>> readonly([1, float("inf")], float, finite=True, name="gains")
    Traceback (most recent call last):
    ...
    ValueError: gains must be finite, got [1.0, inf]
    """
    if copy:
        array = np.array(value, dtype=dtype, order="C")
    else:
        array = np.asarray(value, dtype=dtype, order="C")
    if shape is not None and array.shape != tuple(shape):
        raise error(f"{name} must have shape {tuple(shape)}, got {array.shape}")
    if finite and not np.all(np.isfinite(array)):
        raise error(f"{name} must be finite, got {array.tolist()}")
    array.flags.writeable = False
    return array
