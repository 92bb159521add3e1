"""Claims of Section II: kinematics (1), Proposition 1 (3)-(4) and the Lyapunov functions (5)-(6).

=====  ============  ==========================================================
id     equation      statement
=====  ============  ==========================================================
P1     Sec. II       lines, circles and q(tau) give arc-length frames, psi_T' = c_c
K1     (1)           eq. (1) follows from the unicycle and the moving frame, on q(tau) too
V1     (5), (6)      with r = phi and s_dot from (4), V_dot = (6), each term <= 0
V2     (3), (6)      with N from (3), dV2/dt = (6) - k4 (r - phi)**2 (y_e != 0)
A1     Prop. 1       closed-form slopes sigma', sigma'' of the approach angle
D1     Prop. 1       Delta (psi_e - sigma) = sin psi_e - sin sigma, Delta = cos on psi_e = sigma
S1     (4)           s_dot -> v as x_e, psi_e -> 0
N1     (3), (4)      engines agree; phi, N, s_dot match an independent typing
=====  ============  ==========================================================
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import casadi as ca
import mpmath
import numpy as np
import sympy as sp

from cpfkit.symbolic import frenet
from cpfkit.symbolic import path as geometry
from cpfkit.symbolic.backend import CASADI, SYMPY
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.frenet import frame_errors
from cpfkit.symbolic.functions import (
    GAIN_NAMES,
    LAW_INPUTS,
    evaluate,
    law_function,
    law_symbols,
)
from cpfkit.symbolic.kinematics import ErrorState, error_kinematics, unicycle
from cpfkit.symbolic.lyapunov import (
    backstepping_lyapunov,
    lyapunov,
    lyapunov_rate_claimed,
    lyapunov_rate_terms,
)
from cpfkit.verification import curves as _curves
from cpfkit.verification.exact import (
    casadi_to_sympy,
    error_state,
    exact_law,
    residual,
    symbolic_gains,
)
from cpfkit.verification.registry import Outcome, VerifyContext, claim
from cpfkit.verification.sampling import random_states

__all__: list[str] = []

_SIGN_CASES = [(v, y) for v in ("positive", "negative") for y in ("positive", "negative", "zero")]


def _generic_curvature() -> Any:
    return sp.Function("c_c")


def _show(expr: Any, limit: int = 80) -> str:
    text = str(expr)
    return text if len(text) <= limit else text[:limit] + "..."


def _line_of_the_code(symbols: dict[str, Any]) -> tuple[list[Any], list[Any]]:
    """``p(s)`` and the chord-form ``(x_e, y_e)`` of the code in use at ``kappa = 0``, in sympy.

    The CasADi rendering (the one evaluated and compiled) is built with a
    literal ``kappa = 0``, where ``sinc`` takes its series branch, and read back
    operation by operation (:func:`~cpfkit.verification.exact.casadi_to_sympy`).
    """
    sx = {n: ca.SX.sym(n) for n in ("s", "x0", "y0", "h0", "x", "y")}
    position = geometry.arc_position(sx["s"], sx["x0"], sx["y0"], sx["h0"], 0.0, CASADI)
    errors = frenet.arc_frame_errors(sx["x"], sx["y"], sx["s"], sx["x0"], sx["y0"], sx["h0"], 0.0,
                              CASADI)
    out = casadi_to_sympy([*position, *errors], symbols)
    return out[:2], out[2:]


@claim("P1", "Sec. II", "exact",
       "lines and circles p(s) = p0 + s sinc(kappa s/2) (cos, sin)(h0 + kappa s/2) have unit "
       "tangent (cos psi_T, sin psi_T) and psi_T' = c_c = kappa; kappa -> 0 gives the line that "
       "the code evaluates at kappa = 0; the controller's chord form of (x_e, y_e) is the frame "
       "rotation of (x, y) - p(s); a general path q(tau) has ds/dtau = |q'|, unit tangent "
       "q'/|q'| = (cos psi_T, sin psi_T), d psi_T/ds = c_c = (x'y'' - y'x'')/|q'|^3 and "
       "dc_c/ds = (dc_c/dtau)/|q'|, in sympy and in the CasADi geometry the code evaluates",
       cost=0.3)
def _check_path_geometry(ctx: VerifyContext) -> Outcome:
    s, x0, y0, h0, x, y = sp.symbols("s x0 y0 h0 x y", real=True)
    kappa = sp.Symbol("kappa", nonzero=True, real=True)
    names = {"s": s, "x0": x0, "y0": y0, "h0": h0, "x": x, "y": y}
    line, line_errors = _line_of_the_code(names)
    arc = geometry.arc_position(s, x0, y0, h0, kappa, SYMPY)
    for k, position in ((kappa, arc), (sp.Integer(0), line)):
        psi_T = geometry.arc_tangent_angle(s, h0, k)
        if sp.diff(psi_T, s) != k:
            return Outcome(False, f"psi_T' = {sp.diff(psi_T, s)}, expected c_c = {k}")
        for got, want in zip((sp.diff(c, s) for c in position), (sp.cos(psi_T), sp.sin(psi_T)),
                             strict=True):
            res = residual(sp.expand_trig(got - want))
            if res != 0:
                return Outcome(False, f"p'(s) is not the unit tangent (kappa = {k}): residual "
                                      f"{_show(res)}")
    for name, component, want in zip(("x", "y"), arc, line, strict=True):
        limit = sp.limit(component, kappa, 0)
        if sp.simplify(limit - want) != 0:
            return Outcome(False, f"kappa -> 0 gives {name}(s) -> {limit}, but the code's line "
                                  f"at kappa = 0 has {name}(s) = {want}")
    for k, position, chord_form in (
            (kappa, arc, frenet.arc_frame_errors(x, y, s, x0, y0, h0, kappa, SYMPY)),
            (sp.Integer(0), line, line_errors)):
        direct = frame_errors(x, y, *position, geometry.arc_tangent_angle(s, h0, k), SYMPY)
        for name, a, b in zip(("x_e", "y_e"), chord_form, direct, strict=True):
            res = residual(sp.expand_trig(a - b))
            if res != 0:
                return Outcome(False, f"{name} of the chord form differs from the rotated "
                                      f"p - p(s) by {_show(res)} (kappa = {k})")
    general = _curves.curve_frame_outcome()
    if not general.passed:
        return general
    return Outcome(True, "p'(s) = (cos psi_T, sin psi_T) and psi_T' = kappa for kappa != 0 "
                         "and for the code's line at kappa = 0; the kappa -> 0 limits of x(s) "
                         "and y(s) are that line; the chord form of (x_e, y_e) equals the "
                         "rotation of (x, y) - p(s) by -psi_T, for both; " + general.detail)


@claim("K1", "(1)", "exact",
       "eq. (1) follows from x' = v cos psi, y' = v sin psi, psi' = r and the Serret-Frenet "
       "frame of an arc-length path with curvature c_c(s), and of a general path q(tau) whose "
       "parameter moves at tau_dot = s_dot/|q'(tau)|, with c_c(tau) = (x'y'' - y'x'')/|q'|^3",
       cost=0.3)
def _check_kinematics(ctx: VerifyContext) -> Outcome:
    x, y, psi, v, r, s, s_dot = sp.symbols("x y psi v r s s_dot", real=True)
    px, py, psi_T = (sp.Function(n)(s) for n in ("p_x", "p_y", "psi_T"))
    c_c = _generic_curvature()(s)
    # The frame moves along an arc-length path: p' = (cos psi_T, sin psi_T), psi_T' = c_c.
    frame_rules = {sp.Derivative(px, s): sp.cos(psi_T), sp.Derivative(py, s): sp.sin(psi_T),
                   sp.Derivative(psi_T, s): c_c}
    x_e, y_e = frame_errors(x, y, px, py, psi_T, SYMPY)
    psi_e = psi - psi_T
    rates = (*unicycle(v, psi, r, SYMPY), s_dot)
    derived = [SYMPY.total_derivative(e, [x, y, psi, s], rates).subs(frame_rules)
               for e in (x_e, y_e, psi_e)]
    claimed = error_kinematics(ErrorState(x_e, y_e, psi_e, v, r, s), s_dot, c_c, SYMPY)
    for name, d, c in zip(("x_e'", "y_e'", "psi_e'"), derived, claimed, strict=True):
        res = residual(sp.expand_trig(sp.expand(d - c)))
        if res != 0:
            return Outcome(False, f"{name} differs from eq. (1) by {_show(res)}")
    general = _curves.curve_kinematics_outcome()
    if not general.passed:
        return general
    return Outcome(True, "arc-length frame with c_c(s): x_e', y_e', psi_e' of the moving frame "
                         "equal eq. (1) identically; " + general.detail)


def _opaque_sigma(law: PathFollowingLaw) -> PathFollowingLaw:
    """``law`` with sigma replaced by an arbitrary smooth function ``sigma(y_e)``.

    Every other term (s_dot, Delta, phi, N) is the law's own; the slopes are
    sympy's derivatives of ``sigma(y_e)``, as claim A1 proves the law's closed
    forms to be.
    """

    class _OpaqueSigma(type(law)):  # type: ignore[misc]
        def sigma(self, y_e: Any, v: Any, gains: Any, ops: Any) -> Any:
            return sp.Function("sigma")(y_e)

        def sigma_slopes(self, y_e: Any, v: Any, gains: Any, ops: Any) -> tuple[Any, Any]:
            sigma = self.sigma(y_e, v, gains, ops)
            return sp.diff(sigma, y_e), sp.diff(sigma, y_e, 2)

    opaque = _OpaqueSigma()
    opaque.__dict__.update(law.__dict__)
    return opaque


@lru_cache(maxsize=8)
def _v1_residuals(law: PathFollowingLaw) -> tuple[tuple[str, Any], ...]:
    """The two residuals whose vanishing is V_dot = (6) with r = phi.

    1. For any smooth sigma(y_e) (the law's s_dot, Delta and phi):
       ``V_dot - (-k3 x_e^2 - k1 (psi_e - sigma)^2 + v y_e sin sigma)``.
    2. For the law's sigma, in each sign case of v and y_e:
       ``v y_e sin sigma - (-k2 |v| y_e^2 / (rho + eps0))``, the path term of (6).
    """
    exact = exact_law(law)
    st = error_state()
    opaque = _opaque_sigma(exact.law)
    terms = opaque.terms(st, sp.Symbol("F", real=True), _generic_curvature(), exact.gains, SYMPY)
    kinematic = ErrorState(st.x_e, st.y_e, st.psi_e, st.v, terms.phi, st.s)
    rates = error_kinematics(kinematic, terms.s_dot, terms.c_c, SYMPY)
    v_dot = SYMPY.total_derivative(lyapunov(st, terms.sigma), [st.x_e, st.y_e, st.psi_e], rates)
    x_term, heading_term, _ = lyapunov_rate_terms(st, terms.sigma, 0, exact.gains, SYMPY)
    generic = v_dot - (x_term + heading_term + st.v * st.y_e * sp.sin(terms.sigma))
    out = [("any sigma(y_e)", residual(generic))]
    for v_sign, y_sign in _SIGN_CASES:
        st = error_state(v_sign, y_sign)
        sigma = exact.law.sigma(st.y_e, st.v, exact.gains, SYMPY)
        distance = exact.law.approach_distance(st.y_e, SYMPY)
        path_term = lyapunov_rate_terms(st, sigma, distance, exact.gains, SYMPY)[2]
        diff = st.v * st.y_e * sp.sin(sigma) - path_term
        diff = diff.subs(st.y_e, 0) if y_sign == "zero" else exact.reparametrize(diff, st.y_e)
        out.append((f"the law's sigma, v {v_sign}, y_e {y_sign}", residual(diff)))
    return tuple(out)


def _v1_signs(law: PathFollowingLaw) -> tuple[str, Any] | None:
    """The first term of (6) that sympy cannot prove <= 0, with its name, or None.

    Each term of :func:`~cpfkit.symbolic.lyapunov.lyapunov_rate_terms` is built
    from the law's own ``rho(y_e)`` and must be ``is_nonpositive`` by sympy's
    assumptions alone (sound when it answers True), for every real state, real
    sigma and positive symbolic gains; ``rho`` itself must be ``is_nonnegative``.
    """
    exact = exact_law(law)
    st = error_state()
    # sigma is a real angle (an atan2 of reals for k2 <= 1, which the symbolic gains do
    # not encode); the sign of (6) does not depend on its value.
    sigma = sp.Symbol("sigma", real=True)
    distance = exact.law.approach_distance(st.y_e, SYMPY)
    if distance.is_nonnegative is not True:
        return "rho(y_e)", distance
    named = zip(("-k3 x_e^2", "-k1 (psi_e - sigma)^2", "-k2 |v| y_e^2 / (rho + eps0)"),
                lyapunov_rate_terms(st, sigma, distance, exact.gains, SYMPY), strict=True)
    for name, term in named:
        if term.is_nonpositive is not True:
            return name, term
    return None


def _sampled_inputs(ctx: VerifyContext) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(ctx.seed)
    states = random_states(rng, ctx.samples)
    return {**states, **ctx.gains.as_dict()}


def _lyapunov_rate_function(law: PathFollowingLaw) -> ca.Function:
    state, sym, gains = law_symbols()
    terms = law.terms(state, sym["F"], lambda s: sym["c_c"], gains, CASADI)
    kinematic = ErrorState(state.x_e, state.y_e, state.psi_e, state.v, terms.phi, state.s)
    rates = error_kinematics(kinematic, terms.s_dot, terms.c_c, CASADI)
    v_dot = CASADI.total_derivative(lyapunov(state, terms.sigma),
                                    [state.x_e, state.y_e, state.psi_e], rates)
    v2 = backstepping_lyapunov(state, terms.sigma, terms.phi)
    v2_dot = CASADI.total_derivative(v2, list(state.as_tuple()), list(terms.state_rates))
    claimed = lyapunov_rate_claimed(state, terms.sigma,
                                    law.approach_distance(state.y_e, CASADI), gains, CASADI)
    return ca.Function("lyapunov_rates", [sym[n] for n in LAW_INPUTS],
                       [v_dot, claimed, v2_dot, claimed - gains.k4 * (state.r - terms.phi) ** 2],
                       list(LAW_INPUTS), ["V_dot", "eq6", "V2_dot", "V2_dot_claimed"])


@lru_cache(maxsize=8)
def _sampled_lyapunov_rates(ctx: VerifyContext) -> dict[str, np.ndarray]:
    """V_dot, (6), dV2/dt and its claimed value at the sampled states (shared by V1 and V2)."""
    return evaluate(_lyapunov_rate_function(ctx.law), **_sampled_inputs(ctx))


def _relative_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1.0)


_SAMPLED_TOL = 1e-9


@claim("V1", "(5), (6)", "exact+sampled",
       "with r = phi and s_dot from (4), V_dot = (6) identically for v > 0 and v < 0, "
       "and each term of (6) is <= 0 (rho(y_e) >= 0)",
       cost=0.3)
def _check_lyapunov_rate(ctx: VerifyContext) -> Outcome:
    for case, res in _v1_residuals(ctx.law):
        if res != 0:
            return Outcome(False, f"identity: V_dot - (6) = {_show(res)} ({case})")
    sign = _v1_signs(ctx.law)
    if sign is not None:
        return Outcome(False, f"sign: {sign[0]} = {_show(sign[1])} is not provably "
                              f"{'>= 0' if sign[0] == 'rho(y_e)' else '<= 0'}")
    out = _sampled_lyapunov_rates(ctx)
    nan = ~np.isfinite(out["V_dot"]) | ~np.isfinite(out["eq6"])
    gap = np.where(nan, np.inf, _relative_gap(out["V_dot"], out["eq6"]))
    positive = np.where(nan, False, out["V_dot"] > 0)
    bad = nan | (gap > _SAMPLED_TOL) | positive
    detail = (f"exact: V_dot = -k3 x_e^2 - k1 (psi_e - sigma)^2 + v y_e sin sigma for any "
              f"sigma(y_e), and v y_e sin sigma = -k2 |v| y_e^2/(rho + eps0) for the law's sigma "
              f"(v >< 0, y_e >< 0, = 0), so V_dot = (6) with sigma_dot = sigma' y_e_dot (A1); "
              f"sign: -k3 x_e^2, -k1 (psi_e - sigma)^2 and -k2 |v| y_e^2/(rho + eps0) are each "
              f"<= 0 by sympy's assumptions, with rho(y_e) >= 0; sampled {ctx.samples}: max rel "
              f"gap {np.max(gap, initial=0.0):.1e} (tol {_SAMPLED_TOL:.0e}), max V_dot "
              f"{np.max(np.where(nan, -np.inf, out['V_dot']), initial=-np.inf):.2e}")
    if not bad.any():
        return Outcome(True, detail)
    return Outcome(False, f"sampled: {int(bad.sum())} of {ctx.samples} samples fail "
                          f"({int(nan.sum())} not finite, {int(positive.sum())} with V_dot > 0); "
                          + detail)


@lru_cache(maxsize=8)
def _backstepping_residual(law: PathFollowingLaw) -> Any:
    """dV2/dt - (V_dot|_{r=phi} - k4 (r - phi)**2) for an arbitrary smooth sigma(y_e)."""
    opaque = _opaque_sigma(law)
    gains = symbolic_gains()
    st = error_state()
    terms = opaque.terms(st, sp.Symbol("F", real=True), _generic_curvature(), gains, SYMPY)
    v2_dot = SYMPY.total_derivative(backstepping_lyapunov(st, terms.sigma, terms.phi),
                                    list(st.as_tuple()), list(terms.state_rates))
    kinematic = ErrorState(st.x_e, st.y_e, st.psi_e, st.v, terms.phi, st.s)
    rates = error_kinematics(kinematic, terms.s_dot, terms.c_c, SYMPY)
    v_dot = SYMPY.total_derivative(lyapunov(st, terms.sigma), [st.x_e, st.y_e, st.psi_e], rates)
    return residual(v2_dot - (v_dot - gains.k4 * (st.r - terms.phi) ** 2))


@claim("V2", "(3), (6)", "exact+sampled",
       "with N from (3), dV2/dt = (6) - k4 (r - phi)^2 for V2 = V + (r - phi)^2/2 "
       "(the backstepping step), wherever y_e != 0: the paper's sigma is only C^1 at y_e = 0, "
       "so phi is not differentiable and N jumps there (A1); the smooth sigma needs no exception",
       shares="V1", cost=0.8)
def _check_backstepping(ctx: VerifyContext) -> Outcome:
    res = _backstepping_residual(ctx.law)
    if res != 0:
        return Outcome(False, f"dV2/dt - V_dot|r=phi + k4 (r-phi)^2 = {_show(res)}")
    for case, v1 in _v1_residuals(ctx.law):
        if v1 != 0:
            return Outcome(False, f"V_dot|r=phi differs from (6) ({case}): {_show(v1)}")
    out = _sampled_lyapunov_rates(ctx)
    # The statement excludes y_e = 0 for the paper's sigma, which is only C^1 there.
    y_e = _sampled_inputs(ctx)["y_e"]
    keep = (y_e != 0) if ctx.law.sigma_kind == "paper" else np.ones(y_e.shape, dtype=bool)
    gap = _relative_gap(out["V2_dot"], out["V2_dot_claimed"])[keep]
    finite = np.isfinite(out["V2_dot"][keep]) & np.isfinite(out["V2_dot_claimed"][keep])
    ok = bool(np.all(finite) and gap.max() <= _SAMPLED_TOL)
    left = ctx.samples - int(np.count_nonzero(keep))
    return Outcome(ok, ("" if ok else "sampled part fails; ")
                   + "exact: dV2/dt = V_dot|r=phi - k4 (r-phi)^2 for any smooth sigma(y_e), "
                     f"and V_dot|r=phi = (6) (V1); sampled {ctx.samples - left} with CasADi AD"
                     + (f" ({left} at y_e = 0 left out)" if left else "")
                     + f": max rel gap {gap.max():.1e} (tol {_SAMPLED_TOL:.0e})"
                     + ("" if finite.all() else f", {int((~finite).sum())} not finite"))


_SLOPE_TOL = 1e-13
_SLOPE_DIGITS = 50


def _printed_sigma(y_e: Any, v_sign: Any, k2: Any, eps0: Any, width: Any, side: int) -> Any:
    """sigma as Proposition 1 prints it, ``-sign(v) asin(k2 y_e / (rho + eps0))``, on one side of 0.

    The reference of A1 and N1, typed from the text and not from the law's code:
    ``rho = side y_e`` (``|y_e|`` where ``sign(y_e) = side``) for the paper's sigma
    (``width`` None), ``sqrt(y_e^2 + delta^2) - delta`` with ``delta = width`` for
    the smooth one.
    """
    if width is None:
        rho = side * y_e
    else:
        delta = sp.Rational(float(width))
        rho = sp.sqrt(y_e**2 + delta**2) - delta
    return -v_sign * sp.asin(k2 * y_e / (rho + eps0))


@lru_cache(maxsize=4)
def _sigma_reference_callables(width: Any) -> dict[int, Any]:
    """sigma in its printed asin form and two sympy derivatives, per side of 0.

    ``width`` is None for the paper's ``|y_e|``; otherwise the smooth
    ``rho = sqrt(y_e**2 + delta**2) - delta`` with ``delta = width``, typed here
    from its definition, not from the law's code.
    """
    t, v_sign, k2, eps0 = sp.symbols("t v_sign k2 eps0", real=True)
    out = {}
    for side in (1, -1):
        sigma = _printed_sigma(t, v_sign, k2, eps0, width, side)
        out[side] = sp.lambdify([t, v_sign, k2, eps0],
                                [sigma, sp.diff(sigma, t), sp.diff(sigma, t, 2)], "mpmath")
    return out


def _sigma_reference(y: float, v_sign: float, k2: float, eps0: float,
                     width: Any = None) -> list[mpmath.mpf]:
    """sigma, sigma', sigma'' at a float y_e, from the asin form in enough digits.

    The working precision grows with log10 |y_e|, since 1 - u**2 cancels to about
    eps0 / |y_e| when k2 = 1. At y_e = 0 the second derivative of the paper's
    sigma is the mean of the one-sided values, which is 0.
    """
    fns = _sigma_reference_callables(width)
    sides = [1 if y > 0 else -1] if y != 0 else [1, -1]
    digits = _SLOPE_DIGITS + max(0, int(np.log10(abs(y)))) if y != 0 else _SLOPE_DIGITS
    with mpmath.workdps(digits):
        values = [fns[b](mpmath.mpf(y), v_sign, mpmath.mpf(k2), mpmath.mpf(eps0))
                  for b in sides]
        return [sum(col) / len(values) for col in zip(*values, strict=True)]


@claim("A1", "Prop. 1", "exact+sampled",
       "the closed forms of d sigma/d y_e and d^2 sigma/d y_e^2 used by phi_dot are the "
       "derivatives of sigma; sigma is C^1 at y_e = 0, where the code's sigma'' is the mean of "
       "its one-sided limits (the paper's sigma'' jumps there, so N jumps; the smooth one "
       "does not)",
       cost=1.6)
def _check_sigma_slopes(ctx: VerifyContext) -> Outcome:
    exact = exact_law(ctx.law)
    law, gains = exact.law, exact.gains
    for v_sign in ("positive", "negative"):
        for y_sign in ("positive", "negative"):
            st = error_state(v_sign, y_sign)
            sigma = law.sigma(st.y_e, st.v, gains, SYMPY)
            first, second = law.sigma_slopes(st.y_e, st.v, gains, SYMPY)
            # sigma'' is checked against the derivative of sigma' once sigma' is proven.
            for name, got, want in (("sigma'", first, sp.diff(sigma, st.y_e)),
                                    ("sigma''", second, sp.diff(first, st.y_e))):
                res = exact.reduce_radicals(exact.reparametrize(got - want, st.y_e))
                if res != 0:
                    return Outcome(False, f"{name} - d sigma = {_show(res)} "
                                          f"(v {v_sign}, y_e {y_sign})")
    st = error_state("positive", "real")
    first, second = law.sigma_slopes(st.y_e, st.v, gains, SYMPY)
    at_zero = [sp.simplify(e.subs(st.y_e, 0)) for e in (first, second)]
    sides = [[sp.simplify(sp.limit(e, st.y_e, 0, d)) for d in ("+", "-")] for e in (first, second)]
    if any(sp.simplify(lim + gains.k2 / gains.eps0) != 0 for lim in [*sides[0], at_zero[0]]):
        return Outcome(False, f"sigma' at y_e -> 0+, 0- and 0 is {[*sides[0], at_zero[0]]}, "
                              "expected -k2/eps0 (v > 0)")
    if sp.simplify(at_zero[1] - (sides[1][0] + sides[1][1]) / 2) != 0:
        return Outcome(False, f"sigma'' at y_e = 0 is {at_zero[1]}, not the mean of its "
                              f"one-sided limits {sides[1]}")
    jump = sp.simplify(sides[1][0] - sides[1][1])
    regularity = ("sigma'' is continuous at 0" if jump == 0 else
                  f"sigma'' jumps by {jump} at 0 (v > 0), so N jumps there")

    y_s, v_s = ca.SX.sym("y_e"), ca.SX.sym("v")
    g = ctx.gains
    fn = ca.Function("sigma", [y_s, v_s],
                     [ctx.law.sigma(y_s, v_s, g, CASADI),
                      *ctx.law.sigma_slopes(y_s, v_s, g, CASADI)],
                     ["y_e", "v"], ["sigma", "first", "second"])
    rng = np.random.default_rng(ctx.seed + 2)
    n = ctx.samples // 10
    y = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-12, 300, n)
    y[:10] = 0.0
    v = rng.choice([-1.0, 1.0], n)
    got = evaluate(fn, y_e=y, v=v)
    width = getattr(ctx.law, "width", None)
    worst, worst_at = 0.0, 0.0
    for i in range(n):
        ref = _sigma_reference(y[i], v[i], g.k2, g.eps0, width)
        for key, r in zip(("sigma", "first", "second"), ref, strict=True):
            value = got[key][i]
            # below 1e-290 the float64 result may underflow to 0 or a subnormal
            err = (float(abs(mpmath.mpf(float(value)) - r) / max(abs(r), mpmath.mpf(1e-290)))
                   if np.isfinite(value) else np.inf)
            if err > worst:
                worst, worst_at = err, y[i]
    ok = worst <= _SLOPE_TOL
    return Outcome(ok, ("" if ok else "sampled part fails; ")
                   + "exact: sigma', sigma'' = d sigma/d y_e, d^2 sigma/d y_e^2 for v >< 0, "
                     f"y_e >< 0; sigma'(0+) = sigma'(0-) = sigma'(0) = -sign(v) k2/eps0; "
                     f"{regularity}; the code uses their mean {at_zero[1]}; sampled "
                     f"{n} at |y_e| in {{0}} u [1e-12, 1e300]: max rel error vs "
                     f"sympy derivatives of the asin form in mpmath {worst:.1e} (tol "
                     f"{_SLOPE_TOL:.0e})" + ("" if ok else f" at y_e = {worst_at:.3e}"))


def _delta_reference(psi: float, sig: float) -> tuple[mpmath.mpf, mpmath.mpf, mpmath.mpf]:
    """Delta, dDelta/dpsi, dDelta/dsigma at the float inputs, in 80-digit arithmetic."""
    p, q = mpmath.mpf(psi), mpmath.mpf(sig)
    d = p - q
    if d == 0:
        return mpmath.cos(p), -mpmath.sin(p) / 2, -mpmath.sin(p) / 2
    quotient = (mpmath.sin(p) - mpmath.sin(q)) / d
    return (quotient, (mpmath.cos(p) - quotient) / d, (quotient - mpmath.cos(q)) / d)


_DELTA_TOL = 1e-14
_DELTA_OFFSETS = (1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 1e-14, 1e-16)


@claim("D1", "Prop. 1", "exact+sampled",
       "Delta (psi_e - sigma) = sin psi_e - sin sigma off the diagonal; on it, Delta and its "
       "gradient in the code in use are the exact limits cos sigma, -sin sigma/2, -sin sigma/2 "
       "(Delta = cos sigma there, not 1 as printed)",
       cost=0.9)
def _check_delta(ctx: VerifyContext) -> Outcome:
    p, q = sp.symbols("psi_e sigma", real=True)
    h = sp.Symbol("h", real=True, nonzero=True)
    # 1. identity off the diagonal: sigma = psi_e - 2h with h != 0 (any branch for h = 0
    #    is resolved away, so a value put on the diagonal cannot make this part fail)
    off = ctx.law.delta(p, p - 2 * h, SYMPY)
    res = residual(off * 2 * h - (sp.sin(p) - sp.sin(p - 2 * h)))
    if res != 0:
        return Outcome(False, f"identity: Delta (psi_e - sigma) - (sin psi_e - sin sigma) = "
                              f"{_show(res)}")
    # 2. the limits at psi_e -> sigma (sp.limit, then sp.simplify)
    delta = off.subs(h, (p - q) / 2)
    limits = [sp.limit(e, p, q) for e in (delta, sp.diff(delta, p), sp.diff(delta, q))]
    expected = [sp.cos(q), -sp.sin(q) / 2, -sp.sin(q) / 2]
    if any(sp.simplify(a - b) != 0 for a, b in zip(limits, expected, strict=True)):
        return Outcome(False, f"limit: at psi_e -> sigma, (Delta, dDelta/dpsi_e, dDelta/dsigma) "
                              f"-> {limits}, expected {expected}")
    # 3. the diagonal value of the code in use: the CasADi Delta and its AD gradient with
    #    sigma = psi_e, read back operation by operation into sympy
    psi_s, sig_s = ca.SX.sym("psi_e"), ca.SX.sym("sigma")
    d_expr = ctx.law.delta(psi_s, sig_s, CASADI)
    grad = ca.gradient(d_expr, ca.vertcat(psi_s, sig_s))
    on_diagonal = ca.substitute([d_expr, grad[0], grad[1]], [sig_s], [psi_s])
    values = casadi_to_sympy(list(on_diagonal), {"psi_e": q})
    if any(residual(a - b) != 0 for a, b in zip(values, expected, strict=True)):
        return Outcome(False, f"diagonal: the code in use has (Delta, dDelta/dpsi_e, "
                              f"dDelta/dsigma) = {values} at psi_e = sigma, the limits are "
                              f"{expected}")

    fn = ca.Function("delta", [psi_s, sig_s], [d_expr, grad[0], grad[1]],
                     ["psi_e", "sigma"], ["delta", "d_psi", "d_sigma"])
    rng = np.random.default_rng(ctx.seed + 1)
    n = ctx.samples
    sig = rng.uniform(-np.pi / 2, np.pi / 2, n)
    offsets = np.array(_DELTA_OFFSETS)[rng.integers(0, len(_DELTA_OFFSETS), n)]
    offsets *= rng.choice([-1.0, 1.0], n)
    offsets[: n // 4] = 0.0  # a quarter exactly on the diagonal
    psi = sig + offsets
    got = evaluate(fn, psi_e=psi, sigma=sig)
    worst, worst_at = 0.0, (0.0, 0.0)
    with mpmath.workdps(80):
        for i in range(n):
            ref = _delta_reference(psi[i], sig[i])
            for key, r in zip(("delta", "d_psi", "d_sigma"), ref, strict=True):
                err = abs(float(got[key][i] - r)) if np.isfinite(got[key][i]) else np.inf
                if err > worst:
                    worst, worst_at = err, (psi[i] - sig[i], sig[i])
    ok = worst <= _DELTA_TOL
    return Outcome(ok, ("" if ok else "sampled part fails; ")
                   + "exact: identity for psi_e != sigma; limits and the code's values at "
                       "psi_e = sigma are cos sigma, -sin sigma/2, -sin sigma/2; "
                       f"sampled {n} at psi_e - sigma in {{0, +-1e-4 .. +-1e-16}}: max abs error "
                       f"of Delta and its gradient vs 80-digit mpmath {worst:.1e} "
                       f"(tol {_DELTA_TOL:.0e})"
                       + ("" if ok else f" at psi_e - sigma = {worst_at[0]:.1e}, "
                                        f"sigma = {worst_at[1]:.3f}"))


@claim("S1", "(4)", "exact", "s_dot -> v as x_e -> 0 and psi_e -> 0")
def _check_target_speed(ctx: VerifyContext) -> Outcome:
    st = error_state()
    s_dot = ctx.law.s_dot(st.x_e, st.psi_e, st.v, symbolic_gains(), SYMPY)
    lim = sp.limit(sp.limit(s_dot, st.x_e, 0), st.psi_e, 0)
    joint = sp.simplify(s_dot.subs({st.x_e: 0, st.psi_e: 0}))
    ok = sp.simplify(lim - st.v) == 0 and sp.simplify(joint - st.v) == 0
    return Outcome(ok, f"lim s_dot = {lim}; s_dot is continuous, s_dot(0, 0) = {joint}")


_N1_TOL = 1e-12
_N1_OUTPUTS = ("phi", "N", "s_dot")


@lru_cache(maxsize=8)
def _sympy_law_callables(law: PathFollowingLaw) -> dict[tuple[str, str], Any]:
    gains = symbolic_gains()
    c_c, F = sp.symbols("c_c F", real=True)
    out = {}
    for v_sign in ("positive", "negative"):
        for y_sign in ("positive", "negative"):
            st = error_state(v_sign, y_sign)
            terms = law.terms(st, F, lambda s, c=c_c: c, gains, SYMPY)
            args = [*st.as_tuple(), F, c_c, *(getattr(gains, g) for g in GAIN_NAMES)]
            out[(v_sign, y_sign)] = sp.lambdify(
                args, [terms.phi, terms.N, terms.s_dot], modules="mpmath", cse=True)
    return out


_N1_DIGITS = 30


@lru_cache(maxsize=8)
def _paper_equations(width: Any, side: int) -> Any:
    """phi, N and s_dot typed here from the paper's text, independently of the law's code.

    sigma in its printed ``asin`` form (with ``rho(y_e) = sqrt(y_e^2 + delta^2) -
    delta`` in place of ``|y_e|`` when ``width = delta`` is given), Delta as the
    quotient ``(sin psi_e - sin sigma)/(psi_e - sigma)``, eq. (1) for the error
    rates, ``sigma_dot = (d sigma/d y_e) y_e_dot`` and ``phi_dot`` as sympy's total
    derivative along eq. (1) with ``v_dot = F`` (eq. 2), then N from eq. (3) and
    s_dot from eq. (4). ``sign(v)`` is an argument: it is constant between
    speed reversals; ``side = sign(y_e)`` gives ``|y_e| = side y_e``.
    """
    x, y, psi, v, r, F, cc, vs = sp.symbols("x_e y_e psi_e v r F c_c v_sign", real=True)
    k1, k2, k3, k4, eps0 = sp.symbols("k1 k2 k3 k4 eps0", positive=True)
    sigma = _printed_sigma(y, vs, k2, eps0, width, side)
    s_dot = v * sp.cos(psi) + k3 * x                                    # (4)
    x_dot = -s_dot * (1 - cc * y) + v * sp.cos(psi)                     # (1)
    y_dot = -cc * s_dot * x + v * sp.sin(psi)
    psi_dot = r - cc * s_dot
    delta_quotient = (sp.sin(psi) - sp.sin(sigma)) / (psi - sigma)
    phi = (cc * s_dot + sp.diff(sigma, y) * y_dot - k1 * (psi - sigma)
           - v * y * delta_quotient)
    phi_dot = (sp.diff(phi, x) * x_dot + sp.diff(phi, y) * y_dot + sp.diff(phi, psi) * psi_dot
               + sp.diff(phi, v) * F)
    N = phi_dot - k4 * (r - phi) - (psi - sigma)                        # (3)
    return sp.lambdify([x, y, psi, v, r, F, cc, vs, k1, k2, k3, k4, eps0],
                       [phi, N, s_dot, psi - sigma], modules="mpmath", cse=True)


#: One in this many N1 samples is also checked against the independent typing.
_N1_PHYSICS_EVERY = 10
#: Below this |psi_e - sigma| the quotient form of Delta would need more digits; skipped.
_N1_QUOTIENT_MIN = 1e-6


def _n1_gap(got: float, ref: Any, scale: float) -> float:
    if not np.isfinite(got):
        return np.inf
    return float(abs(mpmath.mpf(float(got)) - ref) / max(abs(ref), scale))


@claim("N1", "(3), (4)", "sampled",
       "engines: the CasADi law in use (evaluated and compiled) agrees with its sympy "
       "rendering; physics: phi, N and s_dot agree with an independent typing of the paper's "
       "(1)-(4) and sigma (asin form, quotient Delta, phi_dot by sympy)",
       cost=3.0)
def _check_engines_agree(ctx: VerifyContext) -> Outcome:
    inputs = _sampled_inputs(ctx)
    inputs["y_e"] = np.where(inputs["y_e"] == 0.0, 1e-3, inputs["y_e"])
    casadi_out = evaluate(law_function(ctx.law), **inputs)
    sympy_fns = _sympy_law_callables(ctx.law)
    width = getattr(ctx.law, "width", None)
    names = [*("x_e", "y_e", "psi_e", "v", "r", "s"), "F", "c_c", *GAIN_NAMES]
    columns = dict(zip(names, (np.broadcast_to(inputs[n], (ctx.samples,)) for n in names),
                       strict=True))
    worst = {"engines": (0.0, ""), "physics": (0.0, "")}
    physics, skipped = 0, 0
    g = ctx.gains
    with mpmath.workdps(_N1_DIGITS):
        for i in range(ctx.samples):
            row = {n: mpmath.mpf(float(columns[n][i])) for n in names}
            v_sign = 1 if columns["v"][i] > 0 else -1
            key = ("positive" if v_sign > 0 else "negative",
                   "positive" if columns["y_e"][i] > 0 else "negative")
            refs = {"engines": sympy_fns[key](*(row[n] for n in names))}
            if i % _N1_PHYSICS_EVERY == 0:
                paper = _paper_equations(width, 1 if columns["y_e"][i] > 0 else -1)
                *values, angle_error = paper(
                    row["x_e"], row["y_e"], row["psi_e"], row["v"], row["r"], row["F"],
                    row["c_c"], v_sign, g.k1, g.k2, g.k3, g.k4, g.eps0)
                if abs(angle_error) > _N1_QUOTIENT_MIN:
                    refs["physics"] = values
                    physics += 1
                else:
                    skipped += 1
            # phi and N contain the term v y_e Delta (|Delta| <= 1): a float64 evaluation of
            # either form cannot beat eps * |v y_e| when that term cancels against the others.
            scale = max(1.0, abs(float(columns["v"][i] * columns["y_e"][i])))
            for part, values in refs.items():
                for name, ref in zip(_N1_OUTPUTS, values, strict=True):
                    gap = _n1_gap(casadi_out[name][i], ref, scale)
                    if gap > worst[part][0]:
                        worst[part] = (gap, name)
    failed = [part for part, (gap, _) in worst.items() if not gap <= _N1_TOL]
    detail = (f"engines: {ctx.samples} states, sympy rendering in {_N1_DIGITS}-digit mpmath, "
              f"max |casadi - sympy|/max(|sympy|, |v y_e|, 1) {worst['engines'][0]:.1e} in "
              f"{worst['engines'][1]}; physics: {physics} states ({skipped} with |psi_e - sigma| "
              f"< {_N1_QUOTIENT_MIN:.0e} skipped), independent typing of the paper, max "
              f"{worst['physics'][0]:.1e} in {worst['physics'][1]} (tol {_N1_TOL:.0e})")
    return Outcome(not failed, "".join(f"{part} part fails; " for part in failed) + detail)

