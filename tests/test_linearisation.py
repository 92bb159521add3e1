"""Claim L1 and the linearised path-following loop (Proposition 1, locally)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from cpfkit.symbolic.control_law import SmoothSigmaLaw
from cpfkit.symbolic.linearisation import linearisation_function, local_rate, rate_floor
from cpfkit.verification.linearisation import (
    characteristic_polynomial,
    check_linearisation,
    positive_certificate,
)
from tests.test_claims import TargetOffset, WrongTorque

GAINS = {"k1": 1.0, "k2": 0.8, "k3": 1.0, "k4": 2.0, "eps0": 0.5}


@pytest.mark.parametrize("law", [None, SmoothSigmaLaw(0.05)], ids=["paper", "smooth"])
def test_l1_holds(law):
    outcome = check_linearisation(law, samples=300)
    assert outcome.passed, outcome.detail


@pytest.mark.parametrize("mutant", [WrongTorque(), TargetOffset()], ids=lambda m: type(m).__name__)
def test_l1_fails_for_a_wrong_law(mutant):
    outcome = check_linearisation(mutant, samples=300)
    assert not outcome.passed
    print(type(mutant).__name__, "->", outcome.detail)


def test_the_characteristic_polynomial_is_that_of_the_readme():
    a, s = characteristic_polynomial()
    C, g, u = s["C"], s["g"], s["u"]
    k1, k3, k4 = s["k1"], s["k3"], s["k4"]
    readme = [1, k1 + k3 + k4 + g,
              C * u**2 + u**2 + 1 + k1 * k3 + k1 * k4 + k3 * k4 + g * (k1 + k3 + k4),
              C * u**2 * (k1 + k4) + (k3 + k4) * u**2 + k3 + k1 * k3 * k4
              + g * (1 + k1 * k3 + k1 * k4 + k3 * k4),
              C * u**2 * (1 + k1 * k4) + k3 * k4 * u**2 + g * k3 * (1 + k1 * k4)]
    assert all(sp.expand(x - y) == 0 for x, y in zip(a, readme, strict=True))
    assert characteristic_polynomial(v_sign=-1)[0] == a  # the same for v < 0


def test_the_certificate_can_fail():
    x, y = sp.symbols("x y", positive=True)
    assert positive_certificate(x**2 + y**2 - 2 * x * y + x, [x, y])[0]  # (x - y)^2 + x
    assert not positive_certificate(x**2 + y**2 - 3 * x * y, [x, y])[0]  # < 0 at x = y
    assert not positive_certificate(x - y, [x, y])[0]


def test_local_rate_matches_numpy_eigenvalues_and_the_floor():
    """The local rate on the paper's circles: about the floor, never below it."""
    for v, c_c in ((0.2, 0.5), (0.3, 1 / 3), (0.4, 0.25), (-0.4, 0.25), (1.0, 0.0)):
        J = np.asarray(linearisation_function()(v=v, c_c=c_c, **GAINS)["J"], dtype=float)
        rate = local_rate(v, c_c, GAINS)
        assert rate == pytest.approx(-np.linalg.eigvals(J).real.max(), rel=1e-12)
        assert rate >= rate_floor(v, GAINS) * (1 - 1e-12)
    assert np.all(np.isfinite(np.asarray(linearisation_function()(v=0.0, c_c=0.3, **GAINS)["J"])))
