"""Small validators and number parsers shared by the frozen input dataclasses.

Each raises the error class it is given with a message that names the field,
the rule and the value. :func:`exact_number` and :func:`parse_number` keep
numbers exact (as :class:`~fractions.Fraction`) for the exact certificates.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from numbers import Integral, Rational, Real

from cpfkit.limits import MAX_DECIMAL_EXPONENT, MAX_DIGITS

__all__ = [
    "exact_number",
    "finite_real",
    "in_half_open_unit",
    "in_range",
    "parse_number",
    "positive_finite",
    "shorten",
    "shown",
]

#: Longest text shown whole in a message; longer text keeps its two ends and its length.
_SHOWN_CHARS = 40
#: Bits of an integer numerator or denominator read exactly (MAX_DIGITS decimal digits).
_MAX_BITS = math.ceil(MAX_DIGITS * math.log2(10))
_FRACTION = re.compile(r"\s*([+-]?\d+)\s*/\s*(\d+)\s*")


class _Written(Fraction):
    """A Fraction parsed from text: messages show the text (``1e300``, not its 301 digits)."""

    __slots__ = ("written",)

    def __repr__(self) -> str:
        return f"Fraction({self.numerator}, {self.denominator})"


def _written(value: Fraction, text: str) -> Fraction:
    out = _Written(value.numerator, value.denominator)
    out.written = text.strip()
    return out


def shorten(text: str, unit: str = "characters") -> str:
    """``text``, or for long text its two ends and its length in ``unit``."""
    if len(text) <= _SHOWN_CHARS:
        return text
    return f"{text[:12]}...{text[-12:]} ({len(text)} {unit})"


def shown(value: object) -> str:
    """``value`` as the user wrote it, for a message: ``-3``, ``1/3``, ``0.1``, ``inf``, ``'x'``.

    Long numbers keep their first and last digits and give their digit count; floats (numpy's
    too) are shown as Python floats, decimals and fractions without their constructor.

    Examples
    --------
    >>> shown(Fraction(-3)), shown(Decimal("0.1")), shown(float("inf")), shown(10**50)
    ('-3', '0.1', 'inf', '100000000000...000000000000 (51 digits)')
    """
    if isinstance(value, bool) or value is None:
        return repr(value)
    written = getattr(value, "written", None)
    if isinstance(value, _Written) and isinstance(written, str):
        return shorten(written, "digits" if written.isdigit() else "characters")
    if isinstance(value, Integral):
        number = int(value)
        if number.bit_length() > 4 * _MAX_BITS:  # str() of it would be slow or refused
            return f"an integer of about {int(number.bit_length() * math.log10(2)) + 1} digits"
        return shorten(str(number), "digits")
    if isinstance(value, Decimal):  # 1e999 as written, not 1E+999
        return shorten(str(value).replace("E+", "e").replace("E", "e"))
    if isinstance(value, Fraction):
        return shorten(str(value))
    if isinstance(value, Real):
        return repr(float(value))
    if isinstance(value, str):
        return shorten(repr(value), "digits" if value.isdigit() else "characters")
    if isinstance(value, list | tuple):
        return shorten("[" + ", ".join(shown(v) for v in value[:8])
                        + (", ..." if len(value) > 8 else "") + "]")
    if isinstance(value, dict):
        items = list(value.items())
        return shorten("{" + ", ".join(f"{shown(k)}: {shown(v)}" for k, v in items[:8])
                        + (", ..." if len(items) > 8 else "") + "}")
    return shorten(repr(value))


def in_range(name: str, value: Real, bounds: tuple[float, float], limit: str,
             error: type[Exception], shown_as: object = None) -> Real:
    """Return ``value`` unless it lies outside ``bounds`` (``limit`` names the limits.py entry).

    ``value`` may be a Fraction (compared exactly); ``shown_as`` is what the message shows.
    """
    low, high = bounds
    if not low <= value <= high:
        raise error(f"{name} must be between {low:g} and {high:g} ({limit}), "
                    f"got {shown(value if shown_as is None else shown_as)}")
    return value


def finite_real(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` if it is not a finite real."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise error(f"{name} must be a finite real number, got {shown(value)}")
    try:
        out = float(value)
    except OverflowError:
        raise error(f"{name} must be finite in float64, got {shown(value)}") from None
    if not math.isfinite(out):
        raise error(f"{name} must be finite, got {shown(value)}")
    return out


def positive_finite(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` unless it is finite and > 0."""
    out = finite_real(name, value, error)
    if not out > 0.0:
        raise error(f"{name} must be > 0, got {shown(value)}")
    return out


def in_half_open_unit(name: str, value: object, error: type[Exception]) -> float:
    """Return ``value`` as a float, or raise ``error`` unless it lies in (0, 1]."""
    out = finite_real(name, value, error)
    if not 0.0 < out <= 1.0:
        raise error(f"{name} must be in (0, 1], got {shown(value)}")
    return out


def exact_number(name: str, value: object, error: type[Exception]) -> Fraction:
    """Return ``value`` as an exact :class:`~fractions.Fraction`, or raise ``error``.

    Integers, fractions and decimals are kept exactly; a float becomes the
    exact binary rational it stores (``0.5 -> 1/2``, ``0.1 -> 3602879701896397/2**55``).
    Non-finite and non-numeric values raise ``error`` with a message naming ``name``, and so
    do numbers too long to keep exactly cheaply: more than
    :data:`~cpfkit.limits.MAX_DIGITS` digits, or a decimal exponent beyond
    :data:`~cpfkit.limits.MAX_DECIMAL_EXPONENT` (``Decimal("1e999999999")`` would otherwise
    build a billion-digit integer).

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
        raise error(f"{name} must be a finite real number, got {shown(value)}")
    if isinstance(value, Rational):
        numerator, denominator = int(value.numerator), int(value.denominator)
        if max(numerator.bit_length(), denominator.bit_length()) > _MAX_BITS:
            raise error(f"{name} must have at most {MAX_DIGITS} digits (limits.MAX_DIGITS), "
                        f"got {shown(value)}")
        return Fraction(numerator, denominator)
    if isinstance(value, Decimal):
        if not value.is_finite():
            raise error(f"{name} must be finite, got {value}")
        if len(value.as_tuple().digits) > MAX_DIGITS:
            raise error(f"{name} must have at most {MAX_DIGITS} digits (limits.MAX_DIGITS), "
                        f"got {shown(value)}")
        if value and abs(value.adjusted()) > MAX_DECIMAL_EXPONENT:
            raise error(f"{name} must have a decimal exponent within +-{MAX_DECIMAL_EXPONENT} "
                        f"(limits.MAX_DECIMAL_EXPONENT; float64 spans 4.9e-324 to 1.8e308), "
                        f"got {shown(value)}")
        return Fraction(value)
    as_float = float(value)
    if not math.isfinite(as_float):
        raise error(f"{name} must be finite, got {shown(value)}")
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
    if len(stripped) > 2 * MAX_DIGITS + 16:  # no valid number within the limits is longer
        raise error(f"{name} must have at most {MAX_DIGITS} digits (limits.MAX_DIGITS), "
                    f"got {shown(text)}")
    if "/" not in stripped:
        try:
            return _written(exact_number(name, Decimal(stripped), error), text)
        except InvalidOperation:
            raise error(f"{name} must be a finite real number, got {shown(text)}") from None
    match = _FRACTION.fullmatch(stripped)
    if match is None or not int(match.group(2)):
        raise error(f"{name} must be a finite real number, got {shown(text)}")
    exact = exact_number(name, _written(Fraction(int(match.group(1)), int(match.group(2))), text),
                         error)
    return _written(exact, text)
