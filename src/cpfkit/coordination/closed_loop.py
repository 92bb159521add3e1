"""The closed-loop coordination matrix A_cl of eq. (20) and its eigenvalues.

``A_cl = [[-a I, -b C^-1 F1 L11], [F2 C, 0]]`` acts on ``(eta, theta)`` with
``theta = F2 xi`` (eqs. 15, 19) and ``C = diag(1/R_i)`` (eq. 11). It is built
from one definition (:func:`_eq20`) three ways: floating point, exact
rationals and sympy symbols in ``a``, ``b`` and ``R_i``.

Its characteristic polynomial is ``(lambda + a) det(lambda (lambda + a) I + b L11)``
(claim C2), so its eigenvalues are ``-a`` and, for each ``mu`` in
``sigma(L11)``, the two roots of ``lambda^2 + a lambda + b mu``:
:func:`closed_loop_eigenvalues` computes them from the ``mu`` without forming
the ``(2n - 1) x (2n - 1)`` matrix, which is how large fleets are handled.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import sympy as sp

from cpfkit.coordination.decomposition import Decomposition, ExactDecomposition
from cpfkit.coordination.radii import path_radii
from cpfkit.graph.spectrum import sort_eigenvalues

__all__ = [
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
    "closed_loop_matrix_exact",
    "closed_loop_matrix_symbolic",
    "closed_loop_statespace",
    "is_hurwitz",
    "quadratic_roots",
    "spectral_abscissa",
]


def _eq20(a: Any, b: Any, C: Any, C_inv: Any, F1: Any, F2: Any, L11: Any, lib: Any) -> Any:
    """Eq. (20) once, for a matrix library ``lib`` with ``eye``, ``zeros`` and ``block``."""
    n, m = F1.shape
    return lib.block([[-a * lib.eye(n), -b * (C_inv @ F1 @ L11)],
                      [F2 @ C, lib.zeros(m, m)]])


class _NumPy:
    eye = staticmethod(np.eye)
    block = staticmethod(np.block)

    @staticmethod
    def zeros(r: int, c: int) -> np.ndarray:
        return np.zeros((r, c))


class _SymPy:
    eye = staticmethod(sp.eye)
    zeros = staticmethod(sp.zeros)

    @staticmethod
    def block(rows: list[list[sp.Matrix]]) -> sp.Matrix:
        return sp.Matrix.vstack(*[sp.Matrix.hstack(*row) for row in rows])


def closed_loop_matrix(d: Decomposition, a: float, b: float,
                       radii: Sequence[Any] | None = None) -> np.ndarray:
    """``A_cl`` of eq. (20) in floating point, shape ``(2n - 1, 2n - 1)``.

    Examples
    --------
    >>> from cpfkit.graph.digraph import Digraph
    >>> from cpfkit.coordination.decomposition import decomposition
    >>> d = decomposition(Digraph.from_edges([[1, 2]]))
    >>> closed_loop_matrix(d, 2.0, 1.0, [1, 2]) + 0.0
    array([[-2. ,  0. , -1. ],
           [ 0. , -2. ,  0. ],
           [ 1. , -0.5,  0. ]])
    """
    R = np.array([float(r) for r in path_radii(radii, d.L.shape[0])])
    return _eq20(float(a), float(b), np.diag(1 / R), np.diag(R), d.F1, d.F2, d.L11, _NumPy)


def closed_loop_matrix_symbolic(d: ExactDecomposition, a: Any = None, b: Any = None,
                                radii: Sequence[Any] | None = None) -> sp.Matrix:
    """``A_cl`` of eq. (20) as a sympy matrix; ``a``, ``b``, ``R_i`` default to positive symbols.

    Examples
    --------
    >>> from cpfkit.graph.digraph import Digraph
    >>> from cpfkit.coordination.decomposition import exact_decomposition
    >>> closed_loop_matrix_symbolic(exact_decomposition(Digraph.from_edges([[1, 2]])))
    Matrix([
    [  -a,     0, -R1*b],
    [   0,    -a,     0],
    [1/R1, -1/R2,     0]])
    """
    n = d.L.shape[0]
    a = sp.Symbol("a", positive=True) if a is None else sp.sympify(a)
    b = sp.Symbol("b", positive=True) if b is None else sp.sympify(b)
    if radii is None:
        R = [sp.Symbol(f"R{i}", positive=True) for i in range(1, n + 1)]
    else:
        R = [sp.sympify(r) for r in radii]
    C = sp.diag(*[1 / r for r in R]) if n else sp.zeros(0, 0)
    C_inv = C.inv() if n else C
    return _eq20(a, b, C, C_inv, d.F1.to_Matrix(), d.F2.to_Matrix(), d.L11.to_Matrix(), _SymPy)


def closed_loop_matrix_exact(d: ExactDecomposition, a: Fraction, b: Fraction,
                             radii: Sequence[Fraction]) -> sp.Matrix:
    """``A_cl`` of eq. (20) with exact rational ``a``, ``b`` and ``R_i``."""
    return closed_loop_matrix_symbolic(
        d, sp.Rational(a.numerator, a.denominator), sp.Rational(b.numerator, b.denominator),
        [sp.Rational(r.numerator, r.denominator) for r in radii])


def quadratic_roots(mu: np.ndarray, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """The two roots of ``lambda^2 + a lambda + b mu = 0`` for each ``mu`` (vectorized).

    The equation is scaled by ``s = max(a, sqrt(b |mu|))`` so that no
    intermediate overflows, and the second root is ``(b mu) / lambda_1``
    (no cancellation). ``lambda_1`` is the root of larger modulus.

    Examples
    --------
    >>> l1, l2 = quadratic_roots(np.array([1.5 + 0.8660254037844386j]), 2.0, 1.0)
    >>> complex(l1[0]).real.__round__(12), complex(l2[0]).real.__round__(12)
    (-1.5, -0.5)
    """
    mu = np.asarray(mu, dtype=np.complex128)
    a = float(a)
    b = float(b)
    modulus = np.abs(mu)
    scale = np.maximum(a, np.sqrt(b) * np.sqrt(modulus))
    p = a / scale
    safe_modulus = np.where(modulus > 0, modulus, 1.0)
    phase = np.where(modulus > 0, mu.real / safe_modulus + 1j * (mu.imag / safe_modulus), 0.0)
    q = (np.sqrt(b) * np.sqrt(modulus) / scale) ** 2 * phase
    s = np.sqrt(p * p - 4 * q)  # principal root: Re s >= 0
    nu1 = -(p + s) / 2
    safe = np.where(nu1 != 0, nu1, 1.0)
    nu2 = np.where(nu1 != 0, q / safe, 0.0)
    return scale * nu1, scale * nu2


def closed_loop_eigenvalues(l11_eigenvalues: np.ndarray, a: float, b: float) -> np.ndarray:
    """Eigenvalues of ``A_cl``: ``-a`` and the roots of ``lambda^2 + a lambda + b mu`` (sorted).

    Examples
    --------
    >>> closed_loop_eigenvalues(np.array([1.0]), 2.0, 1.0).real.tolist()
    [-2.0, -1.0, -1.0]
    """
    l1, l2 = quadratic_roots(l11_eigenvalues, a, b)
    return sort_eigenvalues(np.concatenate([[-float(a)], l1, l2]))


def spectral_abscissa(eigenvalues: np.ndarray) -> float:
    """``max Re(lambda)``: minus the slowest decay rate."""
    return float(np.max(np.asarray(eigenvalues).real))


def is_hurwitz(eigenvalues: np.ndarray) -> bool:
    """Whether every eigenvalue has a negative real part."""
    return spectral_abscissa(eigenvalues) < 0.0


def closed_loop_statespace(d: Decomposition, a: float, b: float,
                           radii: Sequence[Any] | None = None) -> Any:
    """A python-control ``StateSpace`` view of the coordination loop (15), (19)-(20).

    State ``(eta, theta)`` (n + n - 1), input the path-following residual
    ``d`` of eq. (11) entering as ``theta_dot = F2 C eta + F2 d`` (so
    ``B = [0; F2]``), output the full state (``C = I``, ``D = 0``).

    Examples
    --------
    >>> from cpfkit.graph.digraph import Digraph
    >>> from cpfkit.coordination.decomposition import decomposition
    >>> sys = closed_loop_statespace(decomposition(Digraph.from_edges([[1, 2], [2, 1]])), 2, 1)
    >>> sys.nstates, sys.ninputs, sys.noutputs
    (3, 2, 3)
    """
    import control

    A = closed_loop_matrix(d, a, b, radii)
    n = d.L.shape[0]
    B = np.vstack([np.zeros((n, n)), d.F2])
    return control.ss(A, B, np.eye(A.shape[0]), np.zeros((A.shape[0], n)))
