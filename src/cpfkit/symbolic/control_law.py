"""The path-following law of Proposition 1: sigma, Delta, phi, N (3) and s_dot (4).

Every term is one method of :class:`PathFollowingLaw`, written once over an
:class:`~cpfkit.symbolic.backend.Ops`. :meth:`PathFollowingLaw.terms` chains
them in the only admissible order (s_dot, sigma, sigma_dot, phi, then phi_dot
with F given, then N). ``phi_dot`` is the total time derivative along the
closed loop, obtained by the engine (sympy ``diff`` or CasADi forward AD).
sigma enters it by the chain rule through the closed-form slopes of
:meth:`PathFollowingLaw.sigma_slopes`, which claim A1 proves to be the
derivatives of :meth:`PathFollowingLaw.sigma`.

The verification claims take a law object as argument, so a deliberately
wrong subclass (a mutant) can show that each claim is able to fail.

:class:`SmoothSigmaLaw` is an option that is not the paper's: it replaces
``|y_e|`` in sigma by ``rho(y_e) = sqrt(y_e**2 + delta**2) - delta``. The
paper's sigma is only C^1 at ``y_e = 0`` (sigma'' jumps there, and so does
N); the smooth one is C^infinity, so N is continuous.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from cpfkit.errors import GainsError
from cpfkit.symbolic.backend import Ops
from cpfkit.symbolic.kinematics import ErrorState, dynamics, error_kinematics

__all__ = [
    "CACHEABLE_LAWS",
    "DEFAULT_DELTA",
    "SIGMA_KINDS",
    "GainsLike",
    "LawTerms",
    "PathFollowingLaw",
    "SmoothSigmaLaw",
    "is_cacheable",
    "law_label",
    "law_options",
    "path_following_law",
]

#: The approach angles: the paper's (``|y_e|``) and the smooth option (``rho(y_e)``).
SIGMA_KINDS = ("paper", "smooth")

#: Default width delta [m] of the smooth sigma: a tenth of the default eps0 = 0.5 m.
DEFAULT_DELTA = 0.05


class GainsLike(Protocol):
    """Anything with the five gains of Proposition 1 (numbers or symbols)."""

    k1: Any
    k2: Any
    k3: Any
    k4: Any
    eps0: Any


@dataclass(frozen=True)
class LawTerms:
    """All intermediate terms of Proposition 1 for one robot.

    Attributes
    ----------
    c_c : expression
        Path curvature at s.
    s_dot : expression
        Virtual-target rate, eq. (4).
    sigma, sigma_dot : expression
        Approach angle and its total time derivative.
    delta : expression
        Continuous extension of ``(sin psi_e - sin sigma) / (psi_e - sigma)``.
    phi, phi_dot : expression
        Yaw-rate reference and its total time derivative (depends on F).
    N : expression
        Torque, eq. (3).
    error_rates : tuple
        ``(x_e_dot, y_e_dot, psi_e_dot)`` from eq. (1) with the actual r.
    state_rates : tuple
        Rates of ``ErrorState.as_tuple()``: errors, ``(F, N)`` and ``s_dot``.
    """

    c_c: Any
    s_dot: Any
    sigma: Any
    sigma_dot: Any
    delta: Any
    phi: Any
    phi_dot: Any
    N: Any
    error_rates: tuple[Any, Any, Any]
    state_rates: tuple[Any, ...]


@dataclass(frozen=True)
class PathFollowingLaw:
    """Proposition 1 of the paper, one method per equation.

    Instances are immutable and compare by type and parameters, so they can
    key caches of the CasADi Functions built from them.

    Examples
    --------
    >>> import sympy as sp
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> from cpfkit import Gains
    >>> x_e, psi_e, v = sp.symbols("x_e psi_e v")
    >>> PathFollowingLaw().s_dot(x_e, psi_e, v, Gains(k3=2), SYMPY)
    v*cos(psi_e) + 2.0*x_e
    """

    #: Name of the approach angle, one of :data:`SIGMA_KINDS`.
    sigma_kind = "paper"

    def approach_distance(self, y_e: Any, ops: Ops) -> Any:
        """``rho(y_e)``, the distance in sigma's denominator ``rho + eps0``: ``|y_e|`` here."""
        return ops.abs(y_e)

    def check_gains(self, gains: GainsLike) -> None:
        """Raise :class:`~cpfkit.errors.GainsError` if ``gains`` are outside the law's domain.

        The paper's law needs nothing beyond :class:`~cpfkit.symbolic.gains.Gains`.
        """

    def s_dot(self, x_e: Any, psi_e: Any, v: Any, gains: GainsLike, ops: Ops) -> Any:
        """Virtual-target rate ``s_dot = v cos psi_e + k3 x_e`` (eq. 4)."""
        return v * ops.cos(psi_e) + gains.k3 * x_e

    def sigma(self, y_e: Any, v: Any, gains: GainsLike, ops: Ops) -> Any:
        """Approach angle ``sigma = -sign(v) asin(k2 y_e / (|y_e| + eps0))`` (Prop. 1).

        Computed in the equivalent form ``-sign(v) atan2(k2 y_e, w)`` with
        ``w = sqrt(((1-k2)|y_e| + eps0) ((1+k2)|y_e| + eps0))``, since
        ``w**2 + (k2 y_e)**2 = (|y_e| + eps0)**2``. The product is taken as
        square roots so it neither cancels near ``k2 y_e/(|y_e|+eps0) = 1``
        nor overflows for huge ``|y_e|`` (float32 included); its derivative
        stays finite where that of ``asin`` becomes ``inf * 0``.
        """
        return -ops.sign(v) * ops.atan2(gains.k2 * y_e, self.cos_sigma_scaled(y_e, gains, ops))

    def sigma_slopes(self, y_e: Any, v: Any, gains: GainsLike, ops: Ops) -> tuple[Any, Any]:
        """Closed forms of ``d sigma / d y_e`` and ``d^2 sigma / d y_e^2`` (claim A1).

        With ``q = |y_e| + eps0``, ``u = k2 y_e / q`` has ``du/dy_e = k2 eps0 / q**2``
        on both sides of 0, and ``sqrt(1 - u**2) = w / q``, so

        ``sigma' = -sign(v) k2 (eps0 / q) / w`` and
        ``sigma'' = -sigma' sign(y_e) (1/q + (q - k2**2 |y_e|) / w**2)``.

        ``sigma'`` is continuous at ``y_e = 0`` (``-sign(v) k2 / eps0``): sigma is
        C^1 there, and ``sigma''`` jumps (it is 0 at ``y_e = 0``, the mean of the
        one-sided limits). They cost three divisions, where forward AD of the
        ``atan2`` form costs six.
        """
        a = ops.abs(y_e)
        q = a + gains.eps0
        w = self.cos_sigma_scaled(y_e, gains, ops)
        # Products of reciprocals: no intermediate overflows (q w would, for huge |y_e|).
        # The only divisions are 1/q, 1/w and (1/q)/w, into which CasADi folds 1/q * 1/w.
        inv_q, inv_w = 1 / q, 1 / w
        first = -ops.sign(v) * gains.k2 * gains.eps0 * (inv_q * inv_w)
        # q - k2**2 |y_e| as (1 - k2**2)|y_e| + eps0: no cancellation when k2 = 1.
        second = (-first * ops.sign(y_e)
                  * (inv_q + ((1 - gains.k2 ** 2) * a + gains.eps0) * (inv_w * inv_w)))
        return first, second

    def cos_sigma_scaled(self, y_e: Any, gains: GainsLike, ops: Ops) -> Any:
        """``w = (|y_e| + eps0) cos sigma``, as three square roots (see :meth:`sigma`)."""
        a = ops.abs(y_e)
        # sqrt((1+k2) a + eps0) as sqrt(1+k2) sqrt(a + eps0/(1+k2)): no overflow up to max float.
        return (ops.sqrt((1 - gains.k2) * a + gains.eps0) * ops.sqrt(1 + gains.k2)
                * ops.sqrt(a + gains.eps0 / (1 + gains.k2)))

    def delta(self, psi_e: Any, sigma: Any, ops: Ops) -> Any:
        """Divided difference ``(sin psi_e - sin sigma) / (psi_e - sigma)``, smoothly extended.

        Written as ``cos(m) sinc(h)`` with ``m = (psi_e + sigma)/2`` and
        ``h = (psi_e - sigma)/2`` (sum-to-product), which is entire in both
        arguments. On the diagonal it equals ``cos psi_e``, the exact limit,
        and not 1 as printed in Proposition 1 (claim D1).
        """
        h = (psi_e - sigma) / 2
        # cos(m) = cos(psi_e - h): reuses cos psi_e, sin psi_e and the sin h of sinc(h).
        cos_m = ops.cos(psi_e) * ops.cos(h) + ops.sin(psi_e) * ops.sin(h)
        return cos_m * ops.sinc(h)

    def phi(self, state: ErrorState, c_c: Any, s_dot: Any, sigma: Any, sigma_dot: Any,
            delta: Any, gains: GainsLike) -> Any:
        """Yaw-rate reference ``phi = c_c s_dot + sigma_dot - k1 (psi_e - sigma) - v y_e Delta``."""
        return (c_c * s_dot + sigma_dot - gains.k1 * (state.psi_e - sigma)
                - state.v * state.y_e * delta)

    def torque(self, state: ErrorState, sigma: Any, phi: Any, phi_dot: Any,
               gains: GainsLike) -> Any:
        """Torque ``N = phi_dot - k4 (r - phi) - (psi_e - sigma)`` (eq. 3)."""
        return phi_dot - gains.k4 * (state.r - phi) - (state.psi_e - sigma)

    def terms(self, state: ErrorState, F: Any, curvature: Callable[[Any], Any],
              gains: GainsLike, ops: Ops,
              path_variables: Sequence[tuple[Any, Callable[[Any], Any]]] = ()) -> LawTerms:
        """Every term of Proposition 1 for one robot; phi_dot by the engine and the chain rule.

        Parameters
        ----------
        state : ErrorState
            Symbols (sympy) or SX symbols (CasADi) of the robot's state. They
            must be plain symbols: the total derivatives differentiate with
            respect to them.
        F : expression
            Force, i.e. ``v_dot`` (eq. 2); ``phi_dot`` depends on it.
        curvature : callable
            ``s -> c_c(s)``.
        gains : GainsLike
            The five gains.
        ops : Ops
            Symbolic engine.
        path_variables : sequence of (symbol, callable), optional
            Further symbols that ``curvature(s)`` depends on, each with its time
            rate as a function of ``s_dot``. A general path gives ``c_c`` as a
            symbol with rate ``(dc_c/ds) s_dot`` (or its parameter tau with rate
            ``s_dot / |q'(tau)|``); lines and circles need none.

        Returns
        -------
        LawTerms
        """
        c_c = curvature(state.s)
        s_dot = self.s_dot(state.x_e, state.psi_e, state.v, gains, ops)
        error_rates = error_kinematics(state, s_dot, c_c, ops)
        sigma = self.sigma(state.y_e, state.v, gains, ops)
        v_dot, _ = dynamics(F, 0)
        # phi does not depend on r, so phi_dot does not depend on N.
        variables = [state.x_e, state.y_e, state.psi_e, state.v, state.s,
                     *(symbol for symbol, _ in path_variables)]
        rates = [*error_rates, v_dot, s_dot, *(rate(s_dot) for _, rate in path_variables)]
        # sign(v) is piecewise constant: sigma moves only through y_e (chain rule).
        sigma_1, sigma_2 = self.sigma_slopes(state.y_e, state.v, gains, ops)
        y_e_dot = error_rates[1]
        sigma_dot = sigma_1 * y_e_dot
        sigma_ddot = (sigma_2 * y_e_dot ** 2
                      + sigma_1 * ops.total_derivative(y_e_dot, variables, rates))
        # phi and Delta are built on stand-ins for sigma and sigma_dot, so that phi_dot is
        # the chain rule through sigma' and sigma'' instead of derivatives of atan2.
        sig, sig_dot = ops.symbol("sigma"), ops.symbol("sigma_dot")
        delta = self.delta(state.psi_e, sig, ops)
        phi = self.phi(state, c_c, s_dot, sig, sig_dot, delta, gains)
        phi_dot = ops.total_derivative(phi, [*variables, sig, sig_dot],
                                       [*rates, sigma_dot, sigma_ddot])
        delta, phi, phi_dot = ops.substitute([delta, phi, phi_dot], [sig, sig_dot],
                                             [sigma, sigma_dot])
        N = self.torque(state, sigma, phi, phi_dot, gains)
        state_rates = (*error_rates, *dynamics(F, N), s_dot)
        return LawTerms(c_c=c_c, s_dot=s_dot, sigma=sigma, sigma_dot=sigma_dot, delta=delta,
                        phi=phi, phi_dot=phi_dot, N=N, error_rates=error_rates,
                        state_rates=state_rates)


@dataclass(frozen=True)
class SmoothSigmaLaw(PathFollowingLaw):
    """Proposition 1 with a smooth approach angle (an option, not the paper's law).

    ``sigma = -sign(v) asin(k2 y_e / (rho + eps0))`` with
    ``rho(y_e) = sqrt(y_e**2 + delta**2) - delta``: ``rho >= 0``, ``rho = 0`` only
    at ``y_e = 0``, and ``|y_e| - delta < rho < |y_e|``. sigma is then
    C^infinity in ``y_e``, so N (3) is continuous where the paper's jumps.
    The proof of (6) <= 0 holds for any ``rho >= 0``: its path term becomes
    ``-k2 |v| y_e**2 / (rho + eps0)``.

    Parameters
    ----------
    width : float
        The width delta [m] of the smoothing (``gains.delta`` in scenario files
        and ``--delta`` on the command line), ``0 < delta < eps0`` (checked by
        :meth:`check_gains`). Then ``q - k2 |y_e| >= eps0 - delta > 0`` with
        ``q = rho + eps0``, so ``|k2 y_e / q| < 1`` for every ``k2 <= 1``, and
        ``d(y_e/q)/dy_e > 0``: sigma stays monotone in ``y_e``.

    Examples
    --------
    >>> from cpfkit.symbolic.backend import SYMPY
    >>> import sympy as sp
    >>> SmoothSigmaLaw(width=sp.Rational(1, 20)).approach_distance(sp.Integer(0), SYMPY)
    0
    """

    width: Any = DEFAULT_DELTA
    sigma_kind = "smooth"

    def __post_init__(self) -> None:
        if isinstance(self.width, int | float) and not (
                not isinstance(self.width, bool) and math.isfinite(self.width)
                and self.width > 0):
            raise GainsError(f"gains.delta must be finite and > 0, got {self.width!r}")

    def check_gains(self, gains: GainsLike) -> None:
        """Require ``0 < delta < eps0`` (see the class notes)."""
        if not float(self.width) < float(gains.eps0):
            raise GainsError(f"gains.delta must be < gains.eps0 = {gains.eps0!r} "
                             f"(the smooth sigma needs 0 < delta < eps0), got {self.width!r}")

    def _hypot(self, y_e: Any, ops: Ops) -> Any:
        return ops.hypot(y_e, self.width)

    def approach_distance(self, y_e: Any, ops: Ops) -> Any:
        """``rho = sqrt(y_e**2 + delta**2) - delta``, as ``y_e (y_e / (S + delta))``.

        The quotient form has no cancellation near ``y_e = 0`` and, with
        ``S = hypot(y_e, delta)``, no overflow for huge ``|y_e|``.
        """
        return y_e * (y_e / (self._hypot(y_e, ops) + self.width))

    def cos_sigma_scaled(self, y_e: Any, gains: GainsLike, ops: Ops) -> Any:
        """``w = (rho + eps0) cos sigma = sqrt((q - k2 |y_e|)(q + k2 |y_e|))``, ``q = rho + eps0``.

        ``q - k2 |y_e| = (1 - k2)|y_e| + (eps0 - delta) + delta**2 / (S + |y_e|)`` is a
        sum of non-negative terms (no cancellation, even for huge ``|y_e|`` and
        ``k2 = 1``), and ``q + k2 |y_e|`` is taken over ``1 + k2`` so that the sum
        cannot overflow.
        """
        a = ops.abs(y_e)
        S = self._hypot(y_e, ops)
        rho = self.approach_distance(y_e, ops)
        below = (1 - gains.k2) * a + (gains.eps0 - self.width) + self.width ** 2 / (S + a)
        above = (rho / (1 + gains.k2) + gains.k2 / (1 + gains.k2) * a
                 + gains.eps0 / (1 + gains.k2))
        return ops.sqrt(below) * ops.sqrt(1 + gains.k2) * ops.sqrt(above)

    def sigma_slopes(self, y_e: Any, v: Any, gains: GainsLike, ops: Ops) -> tuple[Any, Any]:
        """Closed forms of ``d sigma / d y_e`` and ``d^2 sigma / d y_e^2`` (claim A1).

        With ``S = sqrt(y_e**2 + delta**2)``, ``q = rho + eps0`` and ``w`` as in
        :meth:`cos_sigma_scaled`: ``u = k2 y_e / q`` has ``du/dy_e = k2 m / q**2``
        with ``m = q - y_e**2/S = (eps0 - delta) + delta**2/S > 0``, so

        ``sigma' = -sign(v) k2 m / (q w)`` and
        ``sigma'' = -sign(v) k2 (y_e/(q w)) (-delta**2/S**3 - m (1/(S q) + (q/S - k2**2)/w**2))``.

        Both are smooth at ``y_e = 0``, where ``sigma' = -sign(v) k2 / eps0`` and
        ``sigma'' = 0``, the paper's values there.
        """
        S = self._hypot(y_e, ops)
        q = self.approach_distance(y_e, ops) + gains.eps0
        w = self.cos_sigma_scaled(y_e, gains, ops)
        inv_s, inv_q, inv_w = 1 / S, 1 / q, 1 / w
        m = (gains.eps0 - self.width) + self.width ** 2 * inv_s
        scale = -ops.sign(v) * gains.k2 * (inv_q * inv_w)
        first = scale * m
        d_inv = self.width * inv_s
        # q/S - k2**2 as (1 - k2**2) + (eps0 - delta)/S: no cancellation when k2 = 1.
        bracket = (-(d_inv * d_inv) * inv_s
                   - m * (inv_s * inv_q + ((1 - gains.k2 ** 2) + (gains.eps0 - self.width) * inv_s)
                          * (inv_w * inv_w)))
        second = scale * y_e * bracket
        return first, second


#: The laws whose CasADi Functions and C sources may be cached by value (they are frozen
#: and compare by parameters); any other subclass, such as a test's mutant, is rebuilt.
CACHEABLE_LAWS = (PathFollowingLaw, SmoothSigmaLaw)


def is_cacheable(law: PathFollowingLaw) -> bool:
    """Whether what is built from ``law`` may be cached under it (see :data:`CACHEABLE_LAWS`)."""
    return type(law) in CACHEABLE_LAWS


def path_following_law(sigma: str = "paper", delta: Any = None) -> PathFollowingLaw:
    """The law of Proposition 1 with the approach angle ``sigma``, one of :data:`SIGMA_KINDS`.

    Examples
    --------
    >>> path_following_law("smooth", 0.1)
    SmoothSigmaLaw(width=0.1)
    >>> path_following_law("paper", 0.1)
    Traceback (most recent call last):
    ...
    cpfkit.errors.GainsError: gains.delta applies only to sigma = 'smooth', got sigma = 'paper'
    """
    if sigma not in SIGMA_KINDS:
        raise GainsError(f"gains.sigma must be one of {', '.join(map(repr, SIGMA_KINDS))}, "
                         f"got {sigma!r}")
    if sigma == "paper":
        if delta is not None:
            raise GainsError(f"gains.delta applies only to sigma = 'smooth', got sigma = {sigma!r}")
        return PathFollowingLaw()
    return SmoothSigmaLaw(DEFAULT_DELTA if delta is None else delta)


def law_options(law: PathFollowingLaw) -> dict[str, Any]:
    """The options of :func:`path_following_law` that give ``law``, as plain data.

    ``{"sigma": kind, "delta": width}``; ``delta`` is None for the paper's sigma.

    Examples
    --------
    >>> law_options(SmoothSigmaLaw(0.1)), law_options(PathFollowingLaw())
    ({'sigma': 'smooth', 'delta': 0.1}, {'sigma': 'paper', 'delta': None})
    """
    # SmoothSigmaLaw keeps delta as ``width``: ``law.delta`` is the Delta of Proposition 1.
    delta = getattr(law, "width", None) if law.sigma_kind == "smooth" else None
    return {"sigma": law.sigma_kind, "delta": None if delta is None else float(delta)}


def law_label(law: PathFollowingLaw) -> str:
    """One line naming the approach angle of ``law`` (for reports and generated files).

    Examples
    --------
    >>> law_label(PathFollowingLaw())
    "sigma = 'paper': the paper's, with |y_e| (Proposition 1)"
    >>> law_label(SmoothSigmaLaw(0.05))
    "sigma = 'smooth', delta = 0.05 m: |y_e| replaced by sqrt(y_e^2 + delta^2) - delta \
(not the paper's)"
    """
    options = law_options(law)
    if options["delta"] is None:
        return f"sigma = {options['sigma']!r}: the paper's, with |y_e| (Proposition 1)"
    return (f"sigma = {options['sigma']!r}, delta = {options['delta']!r} m: |y_e| replaced by "
            "sqrt(y_e^2 + delta^2) - delta (not the paper's)")
