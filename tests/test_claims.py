"""Every claim holds for the law of the paper, and each can fail (mutation tests)."""

import casadi as ca
import pytest
import sympy as sp

from cpfkit import Gains
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw, SmoothSigmaLaw
from cpfkit.verification import path_following
from cpfkit.verification.registry import CLAIMS, ClaimError, VerifyContext, run_claims

SECTION_II = ["P1", "K1", "V1", "V2", "A1", "D1", "S1", "N1"]


@pytest.fixture(scope="module")
def results():
    return {r.id: r for r in run_claims(SECTION_II)}


@pytest.mark.parametrize("cid", SECTION_II)
def test_claim_holds_for_the_paper_law(results, cid):
    r = results[cid]
    assert r.passed, r.detail
    assert r.equation == CLAIMS[cid].equation and r.method == CLAIMS[cid].method
    assert r.seconds >= 0


def test_claims_carry_equation_numbers_and_methods():
    run_claims(["S1"])
    for c in CLAIMS.values():
        assert c.equation and c.method in ("exact", "sampled", "exact+sampled")


def test_sampled_claims_hold_for_other_admissible_gains():
    ctx = VerifyContext(gains=Gains(k1=3.0, k2=1.0, k3=0.2, k4=7.0, eps0=0.05), seed=11)
    assert all(r.passed for r in run_claims(["V1", "V2", "A1", "D1", "N1"], ctx))


def test_unknown_claim_is_rejected_with_the_valid_ids():
    with pytest.raises(ClaimError, match=r"^claim must be one of P1, K1, .*; got Q7$"):
        run_claims(["Q7"])


def _fails(cid, law, **kwargs):
    (result,) = run_claims([cid], VerifyContext(law=law, **kwargs))
    return not result.passed


class FlippedPhi(PathFollowingLaw):
    """phi with the sign of its k1 term flipped."""

    def phi(self, state, c_c, s_dot, sigma, sigma_dot, delta, gains):
        return (super().phi(state, c_c, s_dot, sigma, sigma_dot, delta, gains)
                + 2 * gains.k1 * (state.psi_e - sigma))


class WrongK3(PathFollowingLaw):
    """s_dot = v cos psi_e - k3 x_e."""

    def s_dot(self, x_e, psi_e, v, gains, ops):
        return super().s_dot(x_e, psi_e, v, gains, ops) - 2 * gains.k3 * x_e


class DeltaOneOnDiagonal(PathFollowingLaw):
    """Delta = 1 at psi_e = sigma, as printed in Proposition 1."""

    def delta(self, psi_e, sigma, ops):
        base = super().delta(psi_e, sigma, ops)
        if ops is CASADI:
            return ca.if_else(psi_e == sigma, 1.0, base)
        return sp.Piecewise((1, sp.Eq(psi_e, sigma)), (base, True))


class DeltaOneOnDiagonalNumericOnly(DeltaOneOnDiagonal):
    """The same bug in the CasADi form only: the code in use is what the diagonal part reads."""

    def delta(self, psi_e, sigma, ops):
        if ops is CASADI:
            return super().delta(psi_e, sigma, ops)
        return PathFollowingLaw.delta(self, psi_e, sigma, ops)


class DeltaScaledOffDiagonal(PathFollowingLaw):
    """Delta (1 + h^2) with h = (psi_e - sigma)/2: right on the diagonal, wrong off it."""

    def delta(self, psi_e, sigma, ops):
        h = (psi_e - sigma) / 2
        return super().delta(psi_e, sigma, ops) * (1 + h * h)


class DeltaSeriesDriftNumericOnly(PathFollowingLaw):
    """The CasADi Delta off by 1e-3 h^2 near the diagonal only: exact parts hold, samples fail."""

    def delta(self, psi_e, sigma, ops):
        base = super().delta(psi_e, sigma, ops)
        if ops is CASADI:
            h = (psi_e - sigma) / 2
            return base * (1 + 1e-3 * h * h)
        return base


class WrongTorque(PathFollowingLaw):
    """N with +k4 (r - phi)."""

    def torque(self, state, sigma, phi, phi_dot, gains):
        return super().torque(state, sigma, phi, phi_dot, gains) + 2 * gains.k4 * (state.r - phi)


class TargetOffset(PathFollowingLaw):
    """s_dot with a spurious 1 % of v: s_dot no longer tends to v."""

    def s_dot(self, x_e, psi_e, v, gains, ops):
        return super().s_dot(x_e, psi_e, v, gains, ops) + v / 100


class CasadiOnlyPhiDrift(PathFollowingLaw):
    """phi perturbed by 1e-9 relative in the CasADi form only."""

    def phi(self, state, c_c, s_dot, sigma, sigma_dot, delta, gains):
        base = super().phi(state, c_c, s_dot, sigma, sigma_dot, delta, gains)
        return base * (1 + 1e-9) if isinstance(base, ca.SX) else base


class SlopeOffByOnePercent(PathFollowingLaw):
    """sigma' one per cent too large (sigma'' follows it)."""

    def sigma_slopes(self, y_e, v, gains, ops):
        first, second = super().sigma_slopes(y_e, v, gains, ops)
        return first * 1.01, second * 1.01


class WrongSigmaCurvature(PathFollowingLaw):
    """sigma'' with the sign of its 1/q term flipped; sigma' is right."""

    def sigma_slopes(self, y_e, v, gains, ops):
        first, second = super().sigma_slopes(y_e, v, gains, ops)
        return first, second + 2 * first * ops.sign(y_e) / (ops.abs(y_e) + gains.eps0)


def test_wrong_sigma_slope_fails_a1_and_v1():
    assert _fails("A1", SlopeOffByOnePercent()) and _fails("V1", SlopeOffByOnePercent())


def test_wrong_sigma_curvature_fails_a1_and_the_sampled_part_of_v2():
    assert _fails("A1", WrongSigmaCurvature())
    (r,) = run_claims(["V2"], VerifyContext(law=WrongSigmaCurvature()))
    assert not r.passed and "max rel gap" in r.detail  # exact part is for any sigma


def test_sign_flip_in_phi_fails_v1_and_v2():
    assert _fails("V1", FlippedPhi()) and _fails("V2", FlippedPhi())


def test_wrong_k3_term_in_s_dot_fails_v1():
    assert _fails("V1", WrongK3())


@pytest.mark.parametrize(("law", "part"), [
    (DeltaOneOnDiagonal(), "diagonal:"),               # the paper's printed Delta = 1
    (DeltaOneOnDiagonalNumericOnly(), "diagonal:"),    # the same, in the CasADi form only
    (DeltaScaledOffDiagonal(), "identity:"),
    (DeltaSeriesDriftNumericOnly(), "sampled part fails"),
])
def test_each_part_of_d1_catches_its_mutant(law, part):
    (r,) = run_claims(["D1"], VerifyContext(law=law))
    assert not r.passed and r.detail.startswith(part), r.detail


def test_wrong_torque_fails_v2_but_not_v1():
    assert _fails("V2", WrongTorque())
    assert not _fails("V1", WrongTorque())


def test_target_offset_fails_s1():
    assert _fails("S1", TargetOffset())


def test_engine_drift_fails_n1():
    assert _fails("N1", CasadiOnlyPhiDrift())


def test_wrong_kinematics_fail_k1(monkeypatch):
    true = path_following.error_kinematics

    def wrong(state, s_dot, c_c, ops):
        x_dot, y_dot, psi_dot = true(state, s_dot, c_c, ops)
        return x_dot, y_dot + 2 * state.x_e * c_c * s_dot, psi_dot

    monkeypatch.setattr(path_following, "error_kinematics", wrong)
    assert _fails("K1", PathFollowingLaw())


def test_wrong_path_geometry_fails_p1(monkeypatch):
    def full_angle(s, x0, y0, h0, kappa, ops):
        chord = s * ops.sinc(kappa * s / 2)
        return (x0 + chord * ops.cos(h0 + kappa * s), y0 + chord * ops.sin(h0 + kappa * s))

    from cpfkit.symbolic import path

    monkeypatch.setattr(path, "arc_position", full_angle)
    assert _fails("P1", PathFollowingLaw())


def test_wrong_chord_form_of_the_frame_errors_fails_p1(monkeypatch):
    from cpfkit.symbolic import frenet

    true = frenet.arc_frame_errors

    def sign_flipped(x, y, s, x0, y0, h0, kappa, ops):
        x_e, y_e = true(x, y, s, x0, y0, h0, kappa, ops)
        theta = kappa * s / 2
        return x_e, y_e - 2 * ops.sin(theta) * s * ops.sinc(theta)  # -sin theta, not +

    monkeypatch.setattr(frenet, "arc_frame_errors", sign_flipped)
    (r,) = run_claims(["P1"])
    assert not r.passed and "chord form" in r.detail


# --------------------------------------------------------------------------- P1 on the code
def _line_mutant(original, dy=None, swap=False):
    """arc_position that is wrong only at a literal kappa = 0 (the code's line)."""

    def mutant(s, x0, y0, h0, kappa, ops):
        x, y = original(s, x0, y0, h0, kappa, ops)
        if isinstance(kappa, float) and kappa == 0.0:
            if swap:
                return x0 + s * ops.sin(h0), y0 + s * ops.cos(h0)
            return x, y + dy
        return x, y

    return mutant


@pytest.mark.parametrize(("kwargs", "part"), [
    ({"swap": True}, "p'(s) is not the unit tangent (kappa = 0)"),
    ({"dy": 0.25}, "kappa -> 0 gives y(s)"),
])
def test_p1_checks_the_line_that_the_code_evaluates(monkeypatch, kwargs, part):
    from cpfkit.symbolic import path

    monkeypatch.setattr(path, "arc_position", _line_mutant(path.arc_position, **kwargs))
    (r,) = run_claims(["P1"])
    assert not r.passed and r.detail.startswith(part), r.detail


def test_p1_checks_the_y_component_of_the_kappa_limit(monkeypatch):
    """A bend that vanishes in x but not in y as kappa -> 0 (the old check read x only)."""
    from cpfkit.symbolic import path

    original = path.arc_position

    def mutant(s, x0, y0, h0, kappa, ops):
        x, y = original(s, x0, y0, h0, kappa, ops)
        if isinstance(kappa, sp.Symbol):
            return x, y + 1 / (1 + kappa**2)  # tends to y + 1, not to the line
        return x, y

    monkeypatch.setattr(path, "arc_position", mutant)
    (r,) = run_claims(["P1"])
    assert not r.passed and r.detail.startswith("kappa -> 0 gives y(s)"), r.detail


# --------------------------------------------------------------------------- V1 parts, N1 parts
class SignedDistance(PathFollowingLaw):
    """sigma = -sign(v) asin(k2 y_e / (y_e + eps0)): rho = y_e can be negative.

    V_dot = (6) still holds identically (the path term uses the same rho), but
    the path term of (6) is no longer <= 0: only the sign part can see it.
    """

    def approach_distance(self, y_e, ops):
        return y_e

    def sigma(self, y_e, v, gains, ops):
        if ops is CASADI:
            return super().sigma(y_e, v, gains, ops)
        return -ops.sign(v) * sp.asin(gains.k2 * y_e / (y_e + gains.eps0))


class NanInCasadi(PathFollowingLaw):
    """phi + 1e-300 sqrt(y_e) in the CasADi form: NaN for every y_e < 0, else no change."""

    def phi(self, state, c_c, s_dot, sigma, sigma_dot, delta, gains):
        base = super().phi(state, c_c, s_dot, sigma, sigma_dot, delta, gains)
        return base + 1e-300 * ca.sqrt(state.y_e) if isinstance(base, ca.SX) else base


@pytest.mark.parametrize(("law", "part"), [
    (FlippedPhi(), "identity:"),
    (SignedDistance(), "sign: rho(y_e) = y_e is not provably >= 0"),
    (NanInCasadi(), "sampled:"),
])
def test_each_part_of_v1_catches_its_mutant(law, part):
    (r,) = run_claims(["V1"], VerifyContext(law=law))
    assert not r.passed and r.detail.startswith(part), r.detail
    if part == "sampled:":
        assert "not finite" in r.detail and " 0 not finite" not in r.detail


@pytest.mark.parametrize(("law", "parts"), [
    (FlippedPhi(), ("physics part fails; engines:",)),   # both engines render the wrong law
    (WrongTorque(), ("physics part fails; engines:",)),
    (CasadiOnlyPhiDrift(), ("engines part fails; physics part fails",)),
])
def test_each_part_of_n1_catches_its_mutant(law, parts):
    (r,) = run_claims(["N1"], VerifyContext(law=law))
    assert not r.passed and r.detail.startswith(parts), r.detail


# --------------------------------------------------------------------------- smooth sigma
SMOOTH = SmoothSigmaLaw(0.05)


@pytest.fixture(scope="module")
def smooth_results():
    ctx = VerifyContext(law=SMOOTH, samples=4000)
    return {r.id: r for r in run_claims(["V1", "V2", "A1", "D1", "N1"], ctx)}


@pytest.mark.parametrize("cid", ["V1", "V2", "A1", "D1", "N1"])
def test_claims_hold_for_the_smooth_sigma(smooth_results, cid):
    assert smooth_results[cid].passed, smooth_results[cid].detail


def test_a1_tells_the_two_sigmas_apart_at_zero(results, smooth_results):
    assert "sigma'' jumps by 4*k2/eps0**2 at 0" in results["A1"].detail
    assert "sigma'' is continuous at 0" in smooth_results["A1"].detail


class SmoothCurvatureDropped(SmoothSigmaLaw):
    """The smooth sigma'' without its -delta^2/S^3 term."""

    def sigma_slopes(self, y_e, v, gains, ops):
        first, second = super().sigma_slopes(y_e, v, gains, ops)
        S = ops.hypot(y_e, self.width)
        scale = -ops.sign(v) * gains.k2 / ((self.approach_distance(y_e, ops) + gains.eps0)
                                           * self.cos_sigma_scaled(y_e, gains, ops))
        return first, second - scale * y_e * (-(self.width / S) ** 2 / S)


class SmoothCosineWrong(SmoothSigmaLaw):
    """w without delta^2/(S + |y_e|): sigma is no longer asin(k2 y_e/(rho + eps0))."""

    def cos_sigma_scaled(self, y_e, gains, ops):
        a = ops.abs(y_e)
        rho = self.approach_distance(y_e, ops)
        below = (1 - gains.k2) * a + (gains.eps0 - self.width)
        return ops.sqrt(below) * ops.sqrt(rho + gains.eps0 + gains.k2 * a)


@pytest.mark.parametrize(("cid", "law", "part"), [
    ("A1", SmoothCurvatureDropped(0.05), "sigma'' - d sigma"),
    ("V1", SmoothCosineWrong(0.05), "identity:"),
    ("A1", SmoothCosineWrong(0.05), "sigma' - d sigma"),
])
def test_smooth_sigma_mutants_fail(cid, law, part):
    (r,) = run_claims([cid], VerifyContext(law=law, samples=2000))
    assert not r.passed and r.detail.startswith(part), r.detail
