"""Small validators and number parsers shared by the frozen input dataclasses.

Each raises the error class it is given with a message that names the field,
the rule and the value. :func:`exact_number` and :func:`parse_number` keep
numbers exact (as :class:`~fractions.Fraction`) for the exact certificates.
"""

from __future__ import annotations

import math
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from numbers import Rational, Real

__all__ = [
    "exact_number",
    "finite_real",
    "in_half_open_unit",
    "parse_number",
    "positive_finite",
]


def finite_real(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` if it is not a finite real."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise error(f"{name} must be a finite real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise error(f"{name} must be finite, got {value!r}")
    return out


def positive_finite(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` unless it is finite and > 0."""
    out = finite_real(name, value, error)
    if not out > 0.0:
        raise error(f"{name} must be > 0, got {value!r}")
    return out


def in_half_open_unit(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` unless it lies in (0, 1]."""
    out = finite_real(name, value, error)
    if not 0.0 < out <= 1.0:
        raise error(f"{name} must be in (0, 1], got {value!r}")
    return out


def exact_number(name: str, value: object, error: type[Exception]) -> Fraction:
    """Return ``value`` as an exact :class:`~fractions.Fraction`, or raise ``error``.

    Integers, fractions and decimals are kept exactly; a float becomes the
    exact binary rational it stores (``0.5 -> 1/2``, ``0.1 -> 3602879701896397/2**55``).
    Non-finite and non-numeric values raise ``error`` with a message naming ``name``.

    Examples
    --------
    >>> from cpfkit.errors import GainsError
    >>> exact_number("a", Decimal("0.1"), GainsError)
    Fraction(1, 10)
    >>> exact_number("a", float("nan"), GainsError)
    Traceback (most recent call last):
    ...
    cpfkit.errors.GainsError: a must be finite, got nan
    """
    if isinstance(value, bool) or not isinstance(value, Real | Decimal):
        raise error(f"{name} must be a finite real number, got {value!r}")
    if isinstance(value, Rational):
        return Fraction(int(value.numerator), int(value.denominator))
    if isinstance(value, Decimal):
        if not value.is_finite():
            raise error(f"{name} must be finite, got {value}")
        return Fraction(value)
    as_float = float(value)
    if not math.isfinite(as_float):
        raise error(f"{name} must be finite, got {value!r}")
    return Fraction(as_float)


def parse_number(name: str, text: str, error: type[Exception]) -> Fraction:
    """Parse a decimal or ``p/q`` string into an exact :class:`~fractions.Fraction`.

    Examples
    --------
    >>> from cpfkit.errors import GainsError
    >>> parse_number("b", "0.25", GainsError), parse_number("b", "1/3", GainsError)
    (Fraction(1, 4), Fraction(1, 3))
    >>> parse_number("b", "x", GainsError)
    Traceback (most recent call last):
    ...
    cpfkit.errors.GainsError: b must be a finite real number, got 'x'
    """
    stripped = text.strip()
    if "/" not in stripped:
        try:
            return exact_number(name, Decimal(stripped), error)
        except InvalidOperation:
            raise error(f"{name} must be a finite real number, got {text!r}") from None
    try:
        return Fraction(stripped)
    except (ValueError, ZeroDivisionError):
        raise error(f"{name} must be a finite real number, got {text!r}") from None
