"""Coordination gains a, b of Proposition 2 (eqs. 16-18), kept exact where the input is."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

from cpfkit._validate import exact_number, parse_number, positive_finite, shown
from cpfkit.errors import GainsError

__all__ = ["CoordinationGains"]


def _positive_exact(name: str, value: object) -> Fraction:
    exact = exact_number(name, value, GainsError)
    if exact <= 0:
        raise GainsError(f"{name} must be > 0, got {shown(value)}")
    try:
        positive_finite(name, float(exact), GainsError)
    except OverflowError:
        raise GainsError(f"{name} must be finite in float64, got {shown(value)}") from None
    except GainsError:
        raise GainsError(f"{name} must be > 0 and representable in float64, "
                         f"got {shown(value)}") from None
    return exact


@dataclass(frozen=True)
class CoordinationGains:
    """The gains ``A = a I`` and ``B = b I`` of the coordination law (16)-(18).

    Parameters
    ----------
    a : float or Fraction
        Speed-error gain [1/s], ``a > 0`` and finite (ints, fractions and
        decimals are kept exactly in ``a_exact``).
    b : float or Fraction
        Coordination gain [1/s^2 per unit of xi], ``b > 0`` and finite.

    Any magnitude float64 holds is allowed here (the eigen-analysis is scale-safe); a
    scenario file further bounds them to :data:`~cpfkit.limits.GAIN_RANGE` for the C package.

    Attributes
    ----------
    a_exact, b_exact : Fraction
        The gains as exact rationals (used by the exact certificate); a float
        input contributes the binary rational it stores.

    Raises
    ------
    GainsError
        If a or b is not a finite real number > 0.

    Examples
    --------
    >>> g = CoordinationGains(2, 1)
    >>> g.a, g.b, g.a_exact
    (2.0, 1.0, Fraction(2, 1))
    >>> CoordinationGains(2, -1)
    Traceback (most recent call last):
    ...
    cpfkit.errors.GainsError: gains.b must be > 0, got -1
    """

    a: float
    b: float
    a_exact: Fraction = field(init=False, repr=False, compare=False)
    b_exact: Fraction = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("a", "b"):
            exact = _positive_exact(f"gains.{name}", getattr(self, name))
            object.__setattr__(self, f"{name}_exact", exact)
            object.__setattr__(self, name, float(exact))

    @classmethod
    def parse(cls, a: str, b: str) -> CoordinationGains:
        """Parse ``a`` and ``b`` from strings such as ``"2"``, ``"0.5"`` or ``"1/3"``.

        Examples
        --------
        >>> CoordinationGains.parse("2", "1/4").b_exact
        Fraction(1, 4)
        >>> CoordinationGains.parse("2", "inf")
        Traceback (most recent call last):
        ...
        cpfkit.errors.GainsError: gains.b must be finite, got Infinity
        """
        return cls(parse_number("gains.a", a, GainsError),  # type: ignore[arg-type]
                   parse_number("gains.b", b, GainsError))
