"""Claims of Section II: kinematics (1), Proposition 1 (3)-(4) and the Lyapunov functions (5)-(6).

=====  ============  ==========================================================
id     equation      statement
=====  ============  ==========================================================
P1     Sec. II       lines and circles are arc-length paths with psi_T' = c_c
K1     (1)           eq. (1) follows from the unicycle and the moving frame
V1     (5), (6)      with r = phi and s_dot from (4), V_dot = (6) <= 0
V2     (3), (6)      with N from (3), dV2/dt = (6) - k4 (r - phi)**2
A1     Prop. 1       closed-form slopes sigma', sigma'' of the approach angle
D1     Prop. 1       Delta (psi_e - sigma) = sin psi_e - sin sigma, Delta -> cos
S1     (4)           s_dot -> v as x_e, psi_e -> 0
N1     (3), (4)      CasADi and sympy forms of phi, N, s_dot agree
=====  ============  ==========================================================
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import casadi as ca
import mpmath
import numpy as np
import sympy as sp

from cpfkit.symbolic.backend import CASADI, SYMPY
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.frenet import arc_frame_errors, frame_errors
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
)
from cpfkit.symbolic.path import arc_position
from cpfkit.verification.exact import error_state, residual, symbolic_gains
from cpfkit.verification.registry import Outcome, VerifyContext, claim
from cpfkit.verification.sampling import random_states

__all__: list[str] = []

_SIGN_CASES = [(v, y) for v in ("positive", "negative") for y in ("positive", "negative", "zero")]


def _generic_curvature() -> Any:
    return sp.Function("c_c")


def _show(expr: Any, limit: int = 80) -> str:
    text = str(expr)
    return text if len(text) <= limit else text[:limit] + "..."


@claim("P1", "Sec. II", "exact",
       "lines and circles p(s) = p0 + s sinc(kappa s/2) (cos, sin)(h0 + kappa s/2) have unit "
       "tangent (cos psi_T, sin psi_T) and psi_T' = c_c = kappa; the controller's chord form "
       "of (x_e, y_e) is the frame rotation of (x, y) - p(s)")
def _check_path_geometry(ctx: VerifyContext) -> Outcome:
    s, x0, y0, h0 = sp.symbols("s x0 y0 h0", real=True)
    kappa = sp.Symbol("kappa", nonzero=True, real=True)
    for k in (kappa, sp.Integer(0)):
        px, py = arc_position(s, x0, y0, h0, k, SYMPY) if k != 0 else (
            x0 + s * sp.cos(h0), y0 + s * sp.sin(h0))
        psi_T = h0 + k * s
        for got, want in ((sp.diff(px, s), sp.cos(psi_T)), (sp.diff(py, s), sp.sin(psi_T))):
            res = residual(sp.expand_trig(got - want))
            if res != 0:
                return Outcome(False, f"p'(s) is not the unit tangent: residual {_show(res)}")
    limit = sp.limit(arc_position(s, x0, y0, h0, kappa, SYMPY)[0], kappa, 0)
    if sp.simplify(limit - (x0 + s * sp.cos(h0))) != 0:
        return Outcome(False, f"kappa -> 0 does not give the line: x(s) -> {limit}")
    x, y = sp.symbols("x y", real=True)
    direct = frame_errors(x, y, *arc_position(s, x0, y0, h0, kappa, SYMPY), h0 + kappa * s,
                          SYMPY)
    chord_form = arc_frame_errors(x, y, s, x0, y0, h0, kappa, SYMPY)
    for name, a, b in zip(("x_e", "y_e"), chord_form, direct, strict=True):
        res = residual(sp.expand_trig(a - b))
        if res != 0:
            return Outcome(False, f"{name} of the chord form differs from the rotated "
                                  f"p - p(s) by {_show(res)}")
    return Outcome(True, "p'(s) = (cos psi_T, sin psi_T) for kappa != 0 and kappa = 0; "
                         "kappa -> 0 limit is the line; the chord form of (x_e, y_e) equals "
                         "the rotation of (x, y) - p(s) by -psi_T")


@claim("K1", "(1)", "exact",
       "eq. (1) follows from x' = v cos psi, y' = v sin psi, psi' = r and the Serret-Frenet "
       "frame of a general path with curvature c_c(s)")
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
    return Outcome(True, "x_e', y_e', psi_e' of the moving frame equal eq. (1) identically")


@lru_cache(maxsize=8)
def _v1_residuals(law: PathFollowingLaw) -> tuple[tuple[str, Any], ...]:
    """Residual of V_dot - (6) with r = phi, for each sign case of v and y_e."""
    gains = symbolic_gains()
    out = []
    for v_sign, y_sign in _SIGN_CASES:
        st = error_state(v_sign, y_sign)
        terms = law.terms(st, sp.Symbol("F", real=True), _generic_curvature(), gains, SYMPY)
        kinematic = ErrorState(st.x_e, st.y_e, st.psi_e, st.v, terms.phi, st.s)
        rates = error_kinematics(kinematic, terms.s_dot, terms.c_c, SYMPY)
        v_dot = SYMPY.total_derivative(lyapunov(st, terms.sigma), [st.x_e, st.y_e, st.psi_e],
                                       rates)
        diff = v_dot - lyapunov_rate_claimed(st, terms.sigma, gains, SYMPY)
        if y_sign == "zero":
            diff = diff.subs(st.y_e, 0)
        out.append((f"v {v_sign}, y_e {y_sign}", residual(diff)))
    return tuple(out)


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
    claimed = lyapunov_rate_claimed(state, terms.sigma, gains, CASADI)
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
       "and (6) <= 0",
       cost=3.0)
def _check_lyapunov_rate(ctx: VerifyContext) -> Outcome:
    for case, res in _v1_residuals(ctx.law):
        if res != 0:
            return Outcome(False, f"V_dot - (6) = {_show(res)} ({case})")
    out = _sampled_lyapunov_rates(ctx)
    gap = _relative_gap(out["V_dot"], out["eq6"])
    bad = ~np.isfinite(out["V_dot"]) | (gap > _SAMPLED_TOL) | (out["V_dot"] > 0)
    detail = (f"exact: residual 0 for v >< 0 and y_e >< 0, = 0; sign: each term of (6) is "
              f"-(gain)(square) or -k2 |v| y_e^2/(|y_e|+eps0) <= 0; sampled {ctx.samples}: "
              f"max rel gap {gap.max():.1e} (tol {_SAMPLED_TOL:.0e}), max V_dot "
              f"{out['V_dot'].max():.2e}")
    return Outcome(not bad.any(), detail if not bad.any() else
                   f"{int(bad.sum())} of {ctx.samples} samples fail; " + detail)


@lru_cache(maxsize=8)
def _backstepping_residual(law: PathFollowingLaw) -> Any:
    """dV2/dt - (V_dot|_{r=phi} - k4 (r - phi)**2) for an arbitrary smooth sigma(y_e)."""

    class _OpaqueSigma(type(law)):  # type: ignore[misc]
        def sigma(self, y_e: Any, v: Any, gains: Any, ops: Any) -> Any:
            return sp.Function("sigma")(y_e)

        def sigma_slopes(self, y_e: Any, v: Any, gains: Any, ops: Any) -> tuple[Any, Any]:
            sigma = self.sigma(y_e, v, gains, ops)
            return sp.diff(sigma, y_e), sp.diff(sigma, y_e, 2)

    opaque = _OpaqueSigma()
    opaque.__dict__.update(law.__dict__)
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
       "(the backstepping step)",
       shares="V1", cost=0.8)
def _check_backstepping(ctx: VerifyContext) -> Outcome:
    res = _backstepping_residual(ctx.law)
    if res != 0:
        return Outcome(False, f"dV2/dt - V_dot|r=phi + k4 (r-phi)^2 = {_show(res)}")
    for case, v1 in _v1_residuals(ctx.law):
        if v1 != 0:
            return Outcome(False, f"V_dot|r=phi differs from (6) ({case}): {_show(v1)}")
    out = _sampled_lyapunov_rates(ctx)
    gap = _relative_gap(out["V2_dot"], out["V2_dot_claimed"])
    ok = bool(np.all(np.isfinite(out["V2_dot"])) and gap.max() <= _SAMPLED_TOL)
    return Outcome(ok, "exact: dV2/dt = V_dot|r=phi - k4 (r-phi)^2 for any smooth sigma(y_e), "
                       f"and V_dot|r=phi = (6) (V1); sampled {ctx.samples} with CasADi AD: "
                       f"max rel gap {gap.max():.1e} (tol {_SAMPLED_TOL:.0e})")


_SLOPE_TOL = 1e-13
_SLOPE_DIGITS = 50


@lru_cache(maxsize=1)
def _sigma_reference_callables() -> dict[int, Any]:
    """sigma of Prop. 1 in its printed asin form and two sympy derivatives, per side of 0."""
    t, v_sign, k2, eps0 = sp.symbols("t v_sign k2 eps0", real=True)
    out = {}
    for side in (1, -1):
        sigma = -v_sign * sp.asin(k2 * t / (side * t + eps0))
        out[side] = sp.lambdify([t, v_sign, k2, eps0],
                                [sigma, sp.diff(sigma, t), sp.diff(sigma, t, 2)], "mpmath")
    return out


def _sigma_reference(y: float, v_sign: float, k2: float, eps0: float) -> list[mpmath.mpf]:
    """sigma, sigma', sigma'' at a float y_e, from the asin form in enough digits.

    The working precision grows with log10 |y_e|, since 1 - u**2 cancels to about
    eps0 / |y_e| when k2 = 1. At y_e = 0 the second derivative is the mean of
    the one-sided values, which is 0.
    """
    fns = _sigma_reference_callables()
    sides = [1 if y > 0 else -1] if y != 0 else [1, -1]
    digits = _SLOPE_DIGITS + max(0, int(np.log10(abs(y)))) if y != 0 else _SLOPE_DIGITS
    with mpmath.workdps(digits):
        values = [fns[b](mpmath.mpf(y), v_sign, mpmath.mpf(k2), mpmath.mpf(eps0))
                  for b in sides]
        return [sum(col) / len(values) for col in zip(*values, strict=True)]


@claim("A1", "Prop. 1", "exact+sampled",
       "the closed forms of d sigma/d y_e and d^2 sigma/d y_e^2 used by phi_dot are the "
       "derivatives of sigma; sigma is C^1 at y_e = 0",
       cost=1.3)
def _check_sigma_slopes(ctx: VerifyContext) -> Outcome:
    law, gains = ctx.law, symbolic_gains()
    for v_sign in ("positive", "negative"):
        for y_sign in ("positive", "negative"):
            st = error_state(v_sign, y_sign)
            sigma = law.sigma(st.y_e, st.v, gains, SYMPY)
            first, second = law.sigma_slopes(st.y_e, st.v, gains, SYMPY)
            # sigma'' is checked against the derivative of sigma' once sigma' is proven.
            for name, got, want in (("sigma'", first, sp.diff(sigma, st.y_e)),
                                    ("sigma''", second, sp.diff(first, st.y_e))):
                res = residual(got - want)
                if res != 0:
                    return Outcome(False, f"{name} - d sigma = {_show(res)} "
                                          f"(v {v_sign}, y_e {y_sign})")
    st = error_state("positive", "real")
    first, _ = law.sigma_slopes(st.y_e, st.v, gains, SYMPY)
    sides = [sp.limit(first, st.y_e, 0, d) for d in ("+", "-")]
    if any(sp.simplify(lim + gains.k2 / gains.eps0) != 0 for lim in sides):
        return Outcome(False, f"sigma' at y_e -> 0+/0- is {sides}, expected -k2/eps0 twice")

    y_s, v_s = ca.SX.sym("y_e"), ca.SX.sym("v")
    g = ctx.gains
    fn = ca.Function("sigma", [y_s, v_s],
                     [law.sigma(y_s, v_s, g, CASADI), *law.sigma_slopes(y_s, v_s, g, CASADI)],
                     ["y_e", "v"], ["sigma", "first", "second"])
    rng = np.random.default_rng(ctx.seed + 2)
    n = ctx.samples // 10
    y = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-12, 300, n)
    y[:10] = 0.0
    v = rng.choice([-1.0, 1.0], n)
    got = evaluate(fn, y_e=y, v=v)
    worst, worst_at = 0.0, 0.0
    for i in range(n):
        ref = _sigma_reference(y[i], v[i], g.k2, g.eps0)
        for key, r in zip(("sigma", "first", "second"), ref, strict=True):
            value = got[key][i]
            # below 1e-290 the float64 result may underflow to 0 or a subnormal
            err = (float(abs(mpmath.mpf(float(value)) - r) / max(abs(r), mpmath.mpf(1e-290)))
                   if np.isfinite(value) else np.inf)
            if err > worst:
                worst, worst_at = err, y[i]
    ok = worst <= _SLOPE_TOL
    return Outcome(ok, "exact: sigma', sigma'' = d sigma/d y_e, d^2 sigma/d y_e^2 for v >< 0, "
                       "y_e >< 0, and sigma'(0+) = sigma'(0-) = -sign(v) k2/eps0; sampled "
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
       "Delta (psi_e - sigma) = sin psi_e - sin sigma, and Delta is continuous at psi_e = sigma "
       "with the exact limit cos sigma (not 1 as printed)",
       cost=0.8)
def _check_delta(ctx: VerifyContext) -> Outcome:
    p, q = sp.symbols("psi_e sigma", real=True)
    delta = ctx.law.delta(p, q, SYMPY)
    res = residual(delta * (p - q) - (sp.sin(p) - sp.sin(q)))
    if res != 0:
        return Outcome(False, f"Delta (psi_e - sigma) - (sin psi_e - sin sigma) = {_show(res)}")
    limits = [sp.limit(e, p, q) for e in (delta, sp.diff(delta, p), sp.diff(delta, q))]
    expected = [sp.cos(q), -sp.sin(q) / 2, -sp.sin(q) / 2]
    if any(sp.simplify(a - b) != 0 for a, b in zip(limits, expected, strict=True)):
        return Outcome(False, f"limits at psi_e = sigma are {limits}, expected {expected}")

    psi_s, sig_s = ca.SX.sym("psi_e"), ca.SX.sym("sigma")
    d_expr = ctx.law.delta(psi_s, sig_s, CASADI)
    grad = ca.gradient(d_expr, ca.vertcat(psi_s, sig_s))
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
    return Outcome(ok, "exact: identity and limits (cos sigma, -sin sigma/2, -sin sigma/2); "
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


@claim("N1", "(3), (4)", "sampled",
       "the CasADi and sympy forms of phi, N and s_dot agree at sampled states",
       cost=2.3)
def _check_engines_agree(ctx: VerifyContext) -> Outcome:
    inputs = _sampled_inputs(ctx)
    inputs["y_e"] = np.where(inputs["y_e"] == 0.0, 1e-3, inputs["y_e"])
    casadi_out = evaluate(law_function(ctx.law), **inputs)
    sympy_fns = _sympy_law_callables(ctx.law)
    names = [*("x_e", "y_e", "psi_e", "v", "r", "s"), "F", "c_c", *GAIN_NAMES]
    columns = [np.broadcast_to(inputs[n], (ctx.samples,)) for n in names]
    worst, worst_name = 0.0, ""
    with mpmath.workdps(_N1_DIGITS):
        for i in range(ctx.samples):
            key = ("positive" if columns[3][i] > 0 else "negative",
                   "positive" if columns[1][i] > 0 else "negative")
            refs = sympy_fns[key](*(mpmath.mpf(float(c[i])) for c in columns))
            # phi and N contain the term v y_e Delta (|Delta| <= 1): a float64 evaluation of
            # either form cannot beat eps * |v y_e| when that term cancels against the others.
            scale = max(1.0, abs(float(columns[3][i] * columns[1][i])))
            for name, ref in zip(_N1_OUTPUTS, refs, strict=True):
                got = casadi_out[name][i]
                gap = (float(abs(mpmath.mpf(float(got)) - ref) / max(abs(ref), scale))
                       if np.isfinite(got) else np.inf)
                if gap > worst:
                    worst, worst_name = gap, name
    ok = worst <= _N1_TOL
    return Outcome(ok, f"{ctx.samples} states, sympy forms evaluated in {_N1_DIGITS}-digit "
                       f"mpmath: max |casadi - sympy|/max(|sympy|, |v y_e|, 1) {worst:.1e} in "
                       f"{worst_name} (tol {_N1_TOL:.0e})")
