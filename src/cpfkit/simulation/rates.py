"""Exponential rates fitted to the tails of a simulation's errors, and the rates predicted.

A rate is the slope of ``-log e(t)`` over the tail of an error e, where the
linearisation governs. The tail runs from the time the error stays below
:data:`TAIL_START` of its peak to the time it reaches :data:`TAIL_END` of it, or
the floor of the run (RK4's offset, rounding); the fit takes the last half of it,
in decades: the line through its peaks (the inner vertices of the upper hull of
``log e``) when it oscillates, since the peaks of a damped oscillation lie on its
decay whatever the phase, else through its upper envelope (the most it reaches in
the next tenth of the run). The errors are:

* path following, robot i: ``|(x_e, y_e, psi_e)|``;
* coordination: ``|(eta_1, ..., eta_n, xi_i - xi_j over the edges)|``,

each measured from the state where the run settles (:func:`settled_norm`).

:func:`predicted_rates` gives what the linearisations predict for the same run:
the local rate of each robot's path-following loop (claim L1) and the rate of A_cl
(claims C2, C5). The coordination errors are driven by path following through
``s_dot = v cos(psi_e) + k3 x_e`` (eq. 4), so the linearised fleet is block
triangular and its coordination errors decay at ``min(A_cl's rate, every path
rate)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from scipy.ndimage import maximum_filter1d

from cpfkit.symbolic.curve import CurvePath

if TYPE_CHECKING:
    from cpfkit.simulation.scenario import Scenario
    from cpfkit.simulation.simulate import SimulationResult
    from cpfkit.symbolic.path_design import OperatingPoint

__all__ = [
    "AGREEMENT",
    "CURVATURE_SAMPLES",
    "SEPARATION",
    "FittedRate",
    "PredictedRate",
    "PredictedRates",
    "RateComparison",
    "RateRow",
    "SettledError",
    "compare_rates",
    "coordination_error",
    "fit_rate",
    "operating_points",
    "path_errors",
    "predicted_rates",
    "settled_norm",
    "slowest_two",
    "upper_hull",
]

#: The tail starts once the error stays below this fraction of its peak ...
TAIL_START = 1e-3
#: ... and ends at this fraction of the peak, or at 100 times the run's rounding floor (the
#: level where the error stops falling), whichever is higher. Only the tail's last half, in
#: decades, is fitted: there the slowest mode has outgrown any faster one that started
#: larger.
TAIL_END = 1e-13
#: The end of a run is at the floor when it is this far below the peak: RK4's offset and
#: rounding lie below, a physical error still decaying there is not resolved anyway.
FLOOR_BELOW = 1e-9
#: The speed is settled over a tail when it stays this close to R_i v_L, relative.
SPEED_SETTLED = 0.01
#: The fewest decades (factors of 10) a tail must span to be fitted.
MIN_DECADES = 2.0
#: A tail with this many peaks oscillates, and is fitted through them: the peaks of a damped
#: oscillation lie on the line of its decay, whatever its phase.
MIN_PEAKS = 2
#: Parameters at which a curve's curvature is evaluated for its range.
CURVE_SAMPLES = 1025
#: Curvatures sampled along a curve for its operating points (c_c^2 evenly spaced).
CURVATURE_SAMPLES = 5
#: A prediction and a fit agree when they are this close, relative.
AGREEMENT = 0.10
#: The slowest mode governs a tail when the next falls this many times further over it.
SEPARATION = 10.0
#: Eigenvalues this close (relative) are one repeated eigenvalue.
REPEATED_RTOL = 1e-6


@dataclass(frozen=True)
class FittedRate:
    """An exponential rate fitted to the tail of one error.

    Attributes
    ----------
    rate : float or None
        The fitted rate [1/s]; None when the error has no tail to fit (see ``reason``).
    window : (float, float) or None
        The tail's time window [s].
    decades : float
        How many factors of 10 the error falls over the window.
    reason : str
        Why no rate was fitted, or ``""``.
    start_level : float or None
        The fitted line's value at the window's start: the line is
        ``start_level exp(-rate (t - window[0]))``.
    """

    rate: float | None
    window: tuple[float, float] | None
    decades: float
    reason: str = ""
    start_level: float | None = None


def upper_hull(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the vertices of the upper concave hull of the points ``(x, y)``, x rising.

    Andrew's monotone chain, keeping points on a hull edge (within rounding). Of a damped
    oscillation's log, the inner vertices are its peaks; of a log-convex decay (a sum of
    exponentials), there are none.

    Examples
    --------
    >>> upper_hull(np.arange(5.0), np.array([0.0, 2.0, 1.0, 2.5, 0.0])).tolist()
    [0, 1, 3, 4]
    """
    hull: list[int] = []
    for k in range(len(x)):
        while len(hull) >= 2:
            i, j = hull[-2], hull[-1]
            # pop j only when it lies strictly below the chord i-k: the peaks of a damped
            # oscillation are collinear in log, and all of them are wanted
            cross = (y[j] - y[i]) * (x[k] - x[i]) - (y[k] - y[i]) * (x[j] - x[i])
            if cross < -1e-12 * (abs(y[j]) + 1.0) * (x[k] - x[i]):
                hull.pop()
            else:
                break
        hull.append(k)
    return np.array(hull, dtype=np.int64)


def _peaks(t: np.ndarray, e: np.ndarray, start: int, stop: int) -> np.ndarray:
    """The peaks of an oscillating tail on ``[start, stop]``, or none.

    The local maxima of e whose logs lie on their upper hull (rounding noise makes local
    maxima below it); there must be at least :data:`MIN_PEAKS`, spread over a quarter of
    the window at least.
    """
    inner = e[start + 1:stop]
    rising, falling = inner >= e[start:stop - 1], inner >= e[start + 2:stop + 1]
    local = start + 1 + np.flatnonzero(rising & falling & (inner > 0))
    if local.size < MIN_PEAKS:
        return local[:0]
    peaks = local[upper_hull(t[local], np.log(e[local]))]
    if peaks.size < MIN_PEAKS or t[peaks[-1]] - t[peaks[0]] < (t[stop] - t[start]) / 4:
        return peaks[:0]
    return peaks


def _floor(e: np.ndarray, peak: float) -> float:
    """The floor of ``e``: the 90th percentile of its last tenth when that is at most
    ``FLOOR_BELOW`` of its peak (rounding and RK4's offset; a physical error still that
    large at the end has not settled), else 0."""
    level = float(np.quantile(e[-max(2, e.size // 10):], 0.9))
    return level if level <= FLOOR_BELOW * peak else 0.0


class SettledError(NamedTuple):
    """An error measured from where its run settles, and the floor it settled at.

    Attributes
    ----------
    values : numpy.ndarray
    floor : float
        The floor of the error as simulated (before the settled state is taken off; 0 when
        it has not settled): rounding steps of that size stay in ``values``.
    """

    values: np.ndarray
    floor: float


def settled_norm(components: np.ndarray) -> SettledError:
    """The norm of each row of ``components`` (K+1, m), measured from where the run settles.

    RK4 holds a fleet at an equilibrium offset from the exact one by O(dt^4) (about
    1e-11 rad in psi_e at dt = 0.01 s). When the run has settled there (the norm has a
    floor, see :func:`fit_rate`), each component's mean over the last 10 % is taken off,
    so the tail runs on further down.
    """
    c = np.asarray(components, dtype=float)
    e = np.sqrt(np.sum(c * c, axis=1))
    peak = float(np.max(e, initial=0.0))
    if not (peak > 0 and np.all(np.isfinite(e))):
        return SettledError(e, 0.0)
    floor = _floor(e, peak)
    if floor == 0.0:
        return SettledError(e, 0.0)
    d = c - np.mean(c[-max(2, e.size // 10):], axis=0)
    return SettledError(np.sqrt(np.sum(d * d, axis=1)), floor)


def fit_rate(t: np.ndarray, error: np.ndarray, floor: float = 0.0) -> FittedRate:
    """Fit ``e(t) ~ C exp(-rate t)`` to the tail of ``error`` (see the module notes).

    ``floor`` is the level the error settled at before its settled state was taken off
    (:class:`SettledError`): the tail ends at ten times it at least, since the state
    moves by rounding steps of that size.

    Examples
    --------
    >>> t = np.linspace(0, 120, 12001)
    >>> e = np.exp(-0.4 * t) * (1.5 + np.cos(2 * t))  # an oscillating tail
    >>> round(fit_rate(t, e).rate, 3)
    0.4
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(error, dtype=float))
    if not np.all(np.isfinite(e)):
        return FittedRate(None, None, 0.0, "the error is not finite")
    peak = float(np.max(e, initial=0.0))
    if peak == 0.0:
        return FittedRate(None, None, 0.0, "the error is 0 throughout")
    envelope = np.maximum.accumulate(e[::-1])[::-1]
    floor_here = _floor(e, peak)
    end_level = max(100 * floor_here, 10 * floor, TAIL_END * peak, 1e-300)
    floor = max(floor_here, floor)
    below_start = envelope < TAIL_START * peak
    if not below_start[-1]:
        return FittedRate(None, None, 0.0, f"the error never falls below {TAIL_START:g} of its "
                                           "peak: no linear tail in this run (lengthen it)")
    start = int(np.argmax(below_start))
    # the stop, and the fit, look ahead a tenth of the run only: rounding spikes far later
    # must not hold the tail up
    horizon = max(20, e.size // 10)
    envelope = maximum_filter1d(e, size=horizon, mode="nearest", origin=-(horizon // 2))
    below = np.flatnonzero(envelope[start:] <= end_level)
    stop = start + int(below[0]) if below.size else e.size - 1
    top, bottom = float(envelope[start]), float(envelope[stop])
    decades = math.log10(top / bottom) / 2 if bottom > 0 else 0.0
    if decades >= MIN_DECADES:
        start += int(np.argmax(envelope[start:] <= top * 10.0 ** -decades))
    if stop - start < 10 or decades < MIN_DECADES:
        ending = (f"the rounding floor {floor:.1e}" if floor > 0 else "the end of the run "
                  "(lengthen it)")
        return FittedRate(None, (float(t[start]), float(t[stop])), decades,
                          f"the tail's last half spans {decades:.2g} decades (< {MIN_DECADES:g})"
                          f" before {ending}: too short to fit")
    peaks = _peaks(t, e, start, stop)
    if peaks.size >= MIN_PEAKS:  # an oscillating tail: the line through its peaks
        slope, intercept = np.polyfit(t[peaks], np.log(e[peaks]), 1)
    else:
        window = slice(start, stop + 1)
        slope, intercept = np.polyfit(t[window], np.log(envelope[window]), 1)
    if not (np.isfinite(slope) and np.isfinite(intercept)):
        return FittedRate(None, (float(t[start]), float(t[stop])), decades,
                          "the tail's logarithm has no finite slope")
    return FittedRate(float(-slope), (float(t[start]), float(t[stop])), decades,
                      start_level=float(np.exp(intercept + slope * t[start])))


def operating_points(scenario: Scenario) -> tuple[OperatingPoint, ...]:
    """The speed ``R_i v_L`` and curvatures of each robot once coordinated.

    Lines and circles have one curvature; a curve gets :data:`CURVATURE_SAMPLES`
    values of ``c_c`` with ``c_c^2`` evenly spaced between its least and largest
    (the linearisation depends on ``c_c^2``). Points shared by robots are merged.
    """
    from cpfkit.symbolic.path_design import OperatingPoint

    merged: dict[tuple[float, float], list[int]] = {}
    for i, robot in enumerate(scenario.robots, start=1):
        path = robot.path
        v = float(path.radius) * scenario.leader_speed
        curvatures = _curvatures(path)
        for c in curvatures:
            merged.setdefault((v, c), []).append(i)
    return tuple(OperatingPoint(v, c, tuple(robots)) for (v, c), robots in merged.items())


def _curvatures(path: Any) -> list[float]:
    if not isinstance(path, CurvePath):
        return [float(path.curvature_at(np.zeros(1))[0])]
    tau = np.linspace(*path.curve.domain, CURVE_SAMPLES)
    c2 = np.asarray(path.curvature_at(tau), dtype=float) ** 2
    return [float(math.sqrt(x)) for x in np.linspace(c2.min(), c2.max(), CURVATURE_SAMPLES)]


def slowest_two(eigenvalues: np.ndarray, matrix: np.ndarray | None = None
                ) -> tuple[float, float]:
    """The rate of the slowest mode and of the next one, ``-Re`` of each [1/s].

    A conjugate pair is one mode. A slowest eigenvalue of multiplicity k > 1 (within
    :data:`REPEATED_RTOL`) gives ``next == rate`` when it is defective (its errors
    decay like ``t^(k-1) e^(-rate t)``): so it is unless ``matrix`` is given and shows
    k independent eigenvectors (``rank(matrix - lambda I) = n - k``).

    Examples
    --------
    >>> slowest_two(np.array([-1.0, -0.5 + 1j, -0.5 - 1j, -3.0]))
    (0.5, 1.0)
    >>> slowest_two(np.array([-1.0, -1.0, -2.0]))  # taken as defective
    (1.0, 1.0)
    >>> slowest_two(np.array([-1.0, -1.0, -2.0]), np.diag([-1.0, -1.0, -2.0]))
    (1.0, 2.0)
    """
    lam = np.asarray(eigenvalues, dtype=np.complex128)
    lam = lam[np.argsort(-lam.real, kind="stable")]
    slow = lam[0]
    tol = REPEATED_RTOL * max(1.0, abs(slow))
    same = np.abs(lam - slow) <= tol
    mode = same | (np.abs(lam - np.conj(slow)) <= tol)
    rest = lam[~mode]
    following = float(-rest[0].real) if rest.size else math.inf
    k = int(np.count_nonzero(same))
    if k > 1 and not _semisimple(matrix, complex(slow), k):
        following = float(-slow.real)
    return float(-slow.real), following


def _semisimple(matrix: np.ndarray | None, lam: complex, k: int) -> bool:
    """Whether ``lam`` has k independent eigenvectors in ``matrix`` (False without one)."""
    if matrix is None:
        return False
    A = np.asarray(matrix, dtype=np.complex128)
    sv = np.linalg.svd(A - lam * np.eye(A.shape[0]), compute_uv=False)
    small = int(np.count_nonzero(sv <= 1e-7 * max(1.0, float(sv[0]))))
    return small >= k


@dataclass(frozen=True)
class PredictedRate:
    """A rate the linearisation predicts for one error, and the next-slowest mode's.

    Attributes
    ----------
    rate : float
        ``-Re`` of the slowest mode [1/s].
    next : float
        ``-Re`` of the next mode (``inf`` when there is none; equal to ``rate`` when the
        slowest eigenvalue is repeated).
    frequency : float
        ``|Im|`` of the slowest mode [rad/s].
    """

    rate: float
    next: float
    frequency: float = 0.0

    @classmethod
    def of(cls, eigenvalues: np.ndarray, matrix: np.ndarray | None = None) -> PredictedRate:
        """The slowest mode of a loop's eigenvalues (see :func:`slowest_two`)."""
        lam = np.asarray(eigenvalues, dtype=np.complex128)
        rate, following = slowest_two(lam, matrix)
        return cls(rate, following, float(abs(lam[np.argmax(lam.real)].imag)))


def _combined(sources: list[PredictedRate]) -> PredictedRate:
    """The slowest of several loops' modes, and the next among them all.

    ``sources[0]`` is driven by the others (the coordination loop by path following):
    when it shares the slowest rate with a driver, the response is ``t e^(-rate t)``,
    so the rate is taken as repeated.
    """
    slow = min(p.rate for p in sources)

    def close(x: float) -> bool:
        return abs(x - slow) <= REPEATED_RTOL * max(1.0, slow)

    driven, drivers = sources[0], sources[1:]
    if close(driven.rate) and any(close(p.rate) for p in drivers):
        return PredictedRate(slow, slow)  # a loop driven at its own rate: t e^(-rate t)
    rest = [p.next for p in sources if close(p.rate)]
    rest += [x for p in sources if not close(p.rate) for x in (p.rate, p.next)]
    frequency = max(p.frequency for p in sources if close(p.rate))
    return PredictedRate(slow, min(rest, default=math.inf), frequency)


@dataclass(frozen=True)
class PredictedRates:
    """What the linearisations predict for one scenario.

    Attributes
    ----------
    path_following : tuple of PredictedRate
        Each robot's loop (claim L1), the slowest over its operating points.
    coordination_loop : PredictedRate or None
        A_cl's (claims C2, C5); None when Proposition 2 does not cover the fleet.
    coordination : PredictedRate or None
        The coordination errors': A_cl's modes and every path-following mode together.
    """

    path_following: tuple[PredictedRate, ...]
    coordination_loop: PredictedRate | None
    coordination: PredictedRate | None


def predicted_rates(scenario: Scenario) -> PredictedRates:
    """The rates the linearisations predict for ``scenario`` (see the module notes)."""
    from cpfkit.coordination.closed_loop import closed_loop_eigenvalues, closed_loop_matrix
    from cpfkit.coordination.decomposition import decomposition
    from cpfkit.graph.reachability import has_globally_reachable_vertex
    from cpfkit.graph.spectrum import laplacian_spectrum
    from cpfkit.limits import DENSE_CHECK_MAX_VEHICLES
    from cpfkit.symbolic.linearisation import linearisation_function

    gains = scenario.gains.as_dict()
    per_robot: list[PredictedRate | None] = [None] * scenario.n
    for point in operating_points(scenario):
        J = np.asarray(linearisation_function(scenario.law)(v=point.v, c_c=point.c_c,
                                                            **gains)["J"], dtype=float)
        mode = PredictedRate.of(np.linalg.eigvals(J), J)
        for i in point.robots:
            held = per_robot[i - 1]
            if held is None or mode.rate < held.rate:
                per_robot[i - 1] = mode
    path = tuple(p for p in per_robot if p is not None)
    loop = coordination = None
    if scenario.formation.covered and has_globally_reachable_vertex(scenario.graph):
        a, b = scenario.coordination.a, scenario.coordination.b
        A = (closed_loop_matrix(decomposition(scenario.graph), a, b,
                                [r.path.radius for r in scenario.robots])
             if scenario.n <= DENSE_CHECK_MAX_VEHICLES else None)
        loop = PredictedRate.of(closed_loop_eigenvalues(
            laplacian_spectrum(scenario.graph).l11_eigenvalues, a, b), A)
        coordination = _combined([loop, *path])
    return PredictedRates(path, loop, coordination)


@dataclass(frozen=True)
class RateRow:
    """One error's predicted rate beside its fitted one.

    Attributes
    ----------
    error : str
        Which error.
    predicted : PredictedRate or None
    fitted : FittedRate
    governs : bool
        Whether the linearisation's slowest mode governs the fitted tail: the tail
        exists and the next mode falls at least :data:`SEPARATION` times further over
        it. When False, ``note`` says why and the agreement is not asked.
    note : str
    """

    error: str
    predicted: PredictedRate | None
    fitted: FittedRate
    governs: bool
    note: str

    @property
    def relative(self) -> float | None:
        """``(fitted - predicted) / predicted``, or None."""
        if self.predicted is None or self.fitted.rate is None or self.predicted.rate == 0:
            return None
        return (self.fitted.rate - self.predicted.rate) / self.predicted.rate

    @property
    def agree(self) -> bool | None:
        """``|relative| <= AGREEMENT``; None when not governed or not fitted."""
        rel = self.relative
        return None if rel is None or not self.governs else abs(rel) <= AGREEMENT

    def as_dict(self) -> dict[str, Any]:
        """Plain data (JSON)."""
        p = self.predicted
        return {"error": self.error, "predicted": None if p is None else p.rate,
                "next_mode": None if p is None or math.isinf(p.next) else p.next,
                "fitted": self.fitted.rate, "window": self.fitted.window,
                "decades": self.fitted.decades, "relative": self.relative,
                "governs": self.governs, "agree": self.agree,
                "note": self.note or self.fitted.reason}


def _row(error: str, predicted: PredictedRate | None, fitted: FittedRate,
         caveat: str) -> RateRow:
    if predicted is None:
        return RateRow(error, None, fitted, False, caveat or "no prediction")
    if fitted.rate is None or fitted.window is None:
        return RateRow(error, predicted, fitted, False, fitted.reason)
    if caveat:
        return RateRow(error, predicted, fitted, False, caveat)
    if predicted.next <= predicted.rate * (1 + REPEATED_RTOL):
        return RateRow(error, predicted, fitted, False,
                       "the slowest eigenvalue is repeated (defective): the tail is "
                       "t^k e^(-rate t), slower than e^(-rate t) over any finite window")
    span = fitted.window[1] - fitted.window[0]
    if 0 < predicted.frequency * span < math.pi / 2:
        return RateRow(error, predicted, fitted, False,
                       f"the slowest pair -{predicted.rate:.4g} +- {predicted.frequency:.3g}j "
                       f"turns by only {predicted.frequency * span:.2g} rad over the "
                       f"{span:.3g} s tail: nearly a double root, it decays like "
                       "t e^(-rate t) there")
    factor = math.exp(min(700.0, (predicted.next - predicted.rate) * span))
    if factor < SEPARATION:
        return RateRow(error, predicted, fitted, False,
                       f"the next mode ({predicted.next:.4g} 1/s) is too close to the slowest "
                       f"({predicted.rate:.4g} 1/s): over the {span:.3g} s tail they "
                       f"separate by a factor {factor:.3g} (< {SEPARATION:g}), so the fit "
                       "sees both")
    return RateRow(error, predicted, fitted, True, "")


@dataclass(frozen=True)
class RateComparison:
    """Predicted against fitted rates of one run.

    Attributes
    ----------
    predicted : PredictedRates
    rows : tuple of RateRow
        The path-following error of each robot, then the coordination errors.
    """

    predicted: PredictedRates
    rows: tuple[RateRow, ...]

    @property
    def agree(self) -> bool:
        """Whether every governed prediction agrees with its fit."""
        return all(r.agree is not False for r in self.rows)


def path_errors(sim: SimulationResult) -> list[SettledError]:
    """``|(x_e, y_e, psi_e)|`` of each robot from where it settles (:func:`settled_norm`)."""
    parts = np.stack([sim.series(k) for k in ("x_e", "y_e", "psi_e")], axis=-1)
    return [settled_norm(parts[:, i]) for i in range(sim.n)]


def coordination_error(sim: SimulationResult) -> SettledError:
    """``|(eta_1..eta_n, xi_i - xi_j over the edges)|`` from where it settles."""
    _labels, edges = sim.coordination_errors()
    return settled_norm(np.column_stack([sim.series("eta"), edges]))


def _unsettled(sim: SimulationResult, i: int, fitted: FittedRate) -> str:
    """Why robot i's speed keeps its loop away from the predicted one, or ``""``."""
    if fitted.window is None:
        return ""
    inside = (sim.t >= fitted.window[0]) & (sim.t <= fitted.window[1])
    target = float(sim.speed_targets()[i])
    off = float(np.max(np.abs(sim.series("v")[inside, i] - target))) / abs(target)
    if off <= SPEED_SETTLED:
        return ""
    return (f"the speed is still up to {100 * off:.2g} % from R v_L = {target:.4g} m/s during "
            "the tail (the coordination loop is slower), so the loop runs at another speed "
            "than the prediction's")


def compare_rates(sim: SimulationResult) -> RateComparison:
    """The predicted rates of ``sim``'s scenario beside the rates fitted to its errors."""
    scenario = sim.scenario
    predicted = predicted_rates(scenario)
    caveats = []
    if any(isinstance(r.path, CurvePath) for r in scenario.robots):
        caveats.append("the curvature varies along a curve, so the loop is time-varying and "
                       "the prediction is the frozen-curvature rate")
    if sim.crossings:
        caveats.append("a speed crosses 0, outside Proposition 1")
    caveat = "; ".join(caveats)
    errors = path_errors(sim)
    rows = []
    for i, p in enumerate(predicted.path_following):
        fitted = fit_rate(sim.t, *errors[i])
        rows.append(_row(f"path following, robot {i + 1}", p, fitted,
                         caveat or _unsettled(sim, i, fitted)))
    if predicted.coordination is None:
        why = caveat or ("Proposition 2 does not cover this formation"
                         if not scenario.formation.covered else "no globally reachable vertex")
    else:
        why = caveat
    rows.append(_row("coordination", predicted.coordination,
                     fit_rate(sim.t, *coordination_error(sim)), why))
    return RateComparison(predicted, tuple(rows))
