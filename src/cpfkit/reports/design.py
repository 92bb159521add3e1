"""``cpfkit design``: gains chosen for the rates, predicted, then measured in one simulation.

:func:`design` takes a scenario and bounds and

1. chooses the coordination gains (a, b) (:mod:`cpfkit.coordination.design`: a
   closed form on a real spectrum, IPOPT from several points of a grid otherwise) and
   the path-following gains k1..k4, eps0 (:mod:`cpfkit.symbolic.path_design`: IPOPT
   on the factorised Hurwitz conditions from the fastest points of a Sobol sample of
   the box), each for the fastest rate within the bounds, or for ``target`` with the
   least gain; each design's ``search`` states how its best rate was found and what
   backs it (:class:`~cpfkit.symbolic.path_design.OptimumSearch`);
2. puts them into the scenario's text (:func:`~cpfkit.simulation.scenario_file.with_gains`),
   the numbers rounded to the fewest digits that keep every predicted rate;
3. predicts the rates of the designed scenario and measures them: one simulation
   with the generated C, long enough for the slowest predicted rate to show a
   tail, and a fit to the tail of each error (:mod:`cpfkit.simulation.rates`).

The result is data (:class:`DesignResult`); :mod:`cpfkit.reports.design_text`
formats it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cpfkit.coordination.design import (
    CoordinationBounds,
    CoordinationDesign,
    design_coordination,
)
from cpfkit.coordination.gains import CoordinationGains
from cpfkit.errors import DesignError
from cpfkit.limits import GAIN_RANGE, TIME_RANGE
from cpfkit.simulation.rates import (
    AGREEMENT,
    PredictedRates,
    RateComparison,
    compare_rates,
    operating_points,
    predicted_rates,
)
from cpfkit.simulation.scenario import MAX_STEPS, Scenario
from cpfkit.simulation.scenario_file import with_gains
from cpfkit.simulation.simulate import simulate
from cpfkit.symbolic.control_law import law_options
from cpfkit.symbolic.path_design import (
    PathFollowingBounds,
    PathFollowingDesign,
    check_target,
    design_path_following,
)

__all__ = ["SPARE", "TAIL_E_FOLDS", "DesignResult", "design"]

#: The measuring simulation lasts at least this many time constants of the slowest rate:
#: the transient, then the tail from 1e-3 of the peak to the rounding floor.
TAIL_E_FOLDS = 45.0
#: Most robot-steps of the measuring simulation (14 doubles each are kept: 1.1 GB).
MAX_MEASURE_ROBOT_STEPS = 10_000_000
#: Without a target, the faster loop is designed for this many times the slower loop's best
#: rate, with the least gain: the fleet's errors decay at the slower rate anyway, and the
#: margin keeps the two loops' modes apart (a loop driven at its own rate decays like
#: t e^(-rate t)).
SPARE = 1.25
#: Rounding the written gains may lower a predicted rate by at most this fraction.
KEEP_RTOL = 1e-3
#: Significant digits tried, fewest first, when writing the gains.
DIGITS = (3, 4, 5, 6, 8, 10, 12)


@dataclass(frozen=True)
class DesignResult:
    """What ``cpfkit design`` chose, predicted and measured.

    Attributes
    ----------
    scenario, designed : Scenario
        Before and after.
    text : str
        The designed scenario's TOML (the input's, with the new ``[gains]`` values).
    coordination : CoordinationDesign
    path_following : PathFollowingDesign
    target : float or None
    aims : dict
        The rate each loop was designed for (``coordination``, ``path_following``): the
        target, or None for the fastest; without a target the faster loop is designed for
        :data:`SPARE` times the slower's best rate, with the least gain.
    before, predicted : PredictedRates
        The rates the linearisations predict for the scenario as given, and as designed.
    comparison : RateComparison or None
        Predicted against fitted, from the measuring simulation (None if not run).
    duration : float
        Length [s] of the measuring simulation.
    peaks : dict
        Largest ``|F|`` and ``|N|`` in it.
    bounds : dict
        The bounds, as plain data.
    notes : tuple of str
    """

    scenario: Scenario
    designed: Scenario
    text: str
    coordination: CoordinationDesign
    path_following: PathFollowingDesign
    target: float | None
    aims: dict[str, float | None]
    before: PredictedRates
    predicted: PredictedRates
    comparison: RateComparison | None
    duration: float
    peaks: dict[str, float]
    bounds: dict[str, Any]
    notes: tuple[str, ...]

    @property
    def met(self) -> bool:
        """Whether both loops meet the target (without one: both rates > 0)."""
        return self.coordination.met and self.path_following.met

    @property
    def warnings(self) -> tuple[str, ...]:
        """The notes that call the design into question (a run outside Proposition 1, a
        prediction the run contradicts)."""
        return tuple(n for n in self.notes if n.startswith("WARNING"))

    @property
    def exit_code(self) -> int:
        """0 when the design meets the target, 1 when no design within the bounds can."""
        return 0 if self.met else 1

    @property
    def gains(self) -> dict[str, float]:
        """The written gains: k1..k4, eps0, a, b."""
        g = self.designed.gains.as_dict()
        return {**g, "a": self.designed.coordination.a, "b": self.designed.coordination.b}

    def summary(self) -> dict[str, Any]:
        """Plain data (``--format json``)."""
        def rates(p: PredictedRates) -> dict[str, Any]:
            return {"path_following": [r.rate for r in p.path_following],
                    "coordination_loop": (None if p.coordination_loop is None
                                          else p.coordination_loop.rate),
                    "coordination_errors": (None if p.coordination is None
                                            else p.coordination.rate)}

        c, pf = self.coordination, self.path_following
        return {
            "scenario": self.scenario.name, "target": self.target, "met": self.met,
            "designed_for": dict(self.aims),
            "bounds": self.bounds, "gains": self.gains,
            "coordination": {"method": c.method, "rate": c.rate, "best_rate": c.best_rate,
                             "search": c.search.as_dict(),
                             "met": c.met, "b_cap": c.b_cap, "b_limit": c.b_limit,
                             "defective": c.defective,
                             "force_per_unit_error": c.force},
            "path_following": {"method": pf.method, "rate": pf.rate,
                               "best_rate": pf.best_rate, "search": pf.search.as_dict(),
                               "met": pf.met, "torque_per_unit_error": pf.torque,
                               "points": [{"v": p.v, "c_c": p.c_c, "robots": list(p.robots),
                                           "rate": r} for p, r in zip(pf.points, pf.rates,
                                                                      strict=True)]},
            "predicted_before": rates(self.before), "predicted": rates(self.predicted),
            "measured": None if self.comparison is None else {
                "duration": self.duration, "peaks": self.peaks,
                "rows": [r.as_dict() for r in self.comparison.rows]},
            "notes": list(self.notes), "warnings": list(self.warnings),
        }


def _bounds_data(cb: CoordinationBounds, pb: PathFollowingBounds) -> dict[str, Any]:
    return {"a_max": cb.a_max, "b_max": cb.b_max, "force_max": cb.force_max,
            "k_min": pb.k_min, "k_max": pb.k_max, "k2_max": pb.k2_max,
            "eps0": list(pb.eps0), "torque_max": pb.torque_max}


def _with(scenario: Scenario, gains: dict[str, float]) -> Scenario:
    """``scenario`` with the gains k1..k4, eps0, a, b of ``gains``."""
    robot = {k: v for k, v in gains.items() if k not in ("a", "b")}
    return replace(scenario, gains=replace(scenario.gains, **robot),
                   coordination=CoordinationGains(gains["a"], gains["b"]))


def _keeps(new: PredictedRates, old: PredictedRates, target: float | None) -> bool:
    """Whether every rate of ``new`` is that of ``old`` (to KEEP_RTOL) and meets the target."""
    pairs = [(n.rate, o.rate) for n, o in zip(new.path_following, old.path_following,
                                              strict=True)]
    if new.coordination_loop is not None and old.coordination_loop is not None:
        pairs.append((new.coordination_loop.rate, old.coordination_loop.rate))
    return all(n >= o * (1 - KEEP_RTOL) and (target is None or o < target or n >= target)
               for n, o in pairs)


def _readable(scenario: Scenario, gains: dict[str, float], target: float | None
              ) -> dict[str, float]:
    """``gains`` rounded to the fewest significant digits that keep every predicted rate."""
    exact = predicted_rates(_with(scenario, gains))
    for digits in DIGITS:
        rounded = {k: float(f"{v:.{digits}g}") for k, v in gains.items()}
        if (_admissible(rounded)
                and _keeps(predicted_rates(_with(scenario, rounded)), exact, target)):
            return rounded
    return gains


def _measure_notes(comparison: RateComparison) -> list[str]:
    """Warnings for a governed prediction the run contradicts, or a run that checks none."""
    notes = []
    for row in comparison.rows:
        if row.agree is False:
            notes.append(f"WARNING: the measured rate of the {row.error} error, "
                         f"{row.fitted.rate:.4g} 1/s, is {100 * row.relative:+.1f} % from the "
                         f"predicted {row.predicted.rate:.4g} 1/s (more than "
                         f"{100 * AGREEMENT:g} %): the linearisation does not describe this run")
    if not any(row.governs for row in comparison.rows):
        notes.append("no prediction could be checked against this run: in every error more "
                     "than the slowest mode shapes the tail (see the notes of the table)")
    return notes


def _comment(scenario: Scenario, target: float | None, gains: dict[str, float]) -> str:
    rates = predicted_rates(_with(scenario, gains))
    path = ", ".join(f"{p.rate:.4g}" for p in rates.path_following)
    loop = "-" if rates.coordination_loop is None else f"{rates.coordination_loop.rate:.4g}"
    aim = "the fastest within the bounds" if target is None else f"target {target:g} 1/s"
    return (f"gains chosen by cpfkit design ({aim}); predicted rates [1/s]: path "
            f"following {path}, coordination loop {loop}")


def _admissible(gains: dict[str, float]) -> bool:
    """Rounding must not push k2 above 1 or a gain to 0."""
    return gains["k2"] <= 1.0 and all(v > 0 for v in gains.values())


def _duration(scenario: Scenario, predicted: PredictedRates) -> float:
    """The scenario's duration, or longer: :data:`TAIL_E_FOLDS` over the slowest rate."""
    rates = [p.rate for p in predicted.path_following]
    if predicted.coordination is not None:
        rates.append(predicted.coordination.rate)
    slowest = min(rates)
    need = TAIL_E_FOLDS / slowest if slowest > 0 else scenario.duration
    steps = min(MAX_STEPS, MAX_MEASURE_ROBOT_STEPS // scenario.n)
    duration = min(max(scenario.duration, need), TIME_RANGE[1], steps * scenario.dt)
    return max(1, math.floor(duration / scenario.dt + 1e-9)) * scenario.dt


def design(scenario: Scenario, text: str, *, target: float | None = None,
           coordination_bounds: CoordinationBounds | None = None,
           path_bounds: PathFollowingBounds | None = None,
           measure: bool = True) -> DesignResult:
    """Design the gains of ``scenario`` (whose TOML is ``text``) and measure the result.

    Parameters
    ----------
    scenario : Scenario
    text : str
        The scenario file's text, rewritten with the new gains.
    target : float, optional
        alpha > 0 [1/s] for both loops; None maximises both rates.
    coordination_bounds : CoordinationBounds, optional
    path_bounds : PathFollowingBounds, optional
        Default: the defaults, with eps0 fixed at the scenario's.
    measure : bool
        Run the measuring simulation.

    Raises
    ------
    DesignError
        For a target <= 0, bounds that admit no gain, or a graph without a globally
        reachable vertex (no rate exists).
    """
    check_target(target)
    cb = coordination_bounds or CoordinationBounds()
    pb = path_bounds or PathFollowingBounds(eps0=(scenario.gains.eps0, scenario.gains.eps0))
    delta = law_options(scenario.law)["delta"]
    if delta is not None and not pb.eps0[0] > delta:
        raise DesignError(f"--eps0 must stay > gains.delta = {delta:g} (the smooth sigma needs "
                          f"delta < eps0), got {pb.eps0[0]:g}:{pb.eps0[1]:g}")
    notes = []
    if not scenario.formation.covered:
        notes.append(f"Proposition 2 does not cover this formation "
                     f"({scenario.formation.reason}): a and b are designed as if it did, and "
                     "the coordination rate is not a guarantee")
    radii = [r.path.radius for r in scenario.robots]
    points = operating_points(scenario)
    coordination = design_coordination(scenario.graph, radii, cb, target)
    path = design_path_following(points, pb, scenario.gains.as_dict(), target, scenario.law)
    aims: dict[str, float | None] = {"coordination": target, "path_following": target}
    if target is None:
        # The errors decay at the slower loop's rate: the faster one gets the least gain
        # for SPARE times that rate, not more.
        spare = SPARE * min(coordination.best_rate, path.best_rate)
        if not spare > 0:  # pragma: no cover - both designs have positive rates
            raise DesignError(f"the best rates are {coordination.best_rate:.3g} and "
                              f"{path.best_rate:.3g} 1/s: no design within the bounds converges")
        if spare < GAIN_RANGE[0]:
            pass  # a rate below the gains' range: both loops stay at their fastest
        elif coordination.best_rate > spare:
            coordination = design_coordination(scenario.graph, radii, cb, spare)
            aims["coordination"] = spare
        elif path.best_rate > spare:
            path = design_path_following(points, pb, scenario.gains.as_dict(), spare,
                                         scenario.law)
            aims["path_following"] = spare
    gains = _readable(scenario, {**path.gains, "a": coordination.a, "b": coordination.b},
                      target)
    outside = {k: v for k, v in gains.items() if not GAIN_RANGE[0] <= v <= GAIN_RANGE[1]}
    if outside:
        shown = ", ".join(f"{k} = {v:.3g}" for k, v in outside.items())
        raise DesignError(f"the designed {shown} falls outside [{GAIN_RANGE[0]:g}, "
                          f"{GAIN_RANGE[1]:g}] (limits.GAIN_RANGE, the gains a scenario admits): "
                          "the target or the bounds ask for gains no scenario can hold")
    new_text, designed = with_gains(text, gains, scenario.name,
                                    comment=_comment(scenario, target, gains))
    designed = replace(designed, law=scenario.law, name=scenario.name)
    predicted = predicted_rates(designed)
    comparison, peaks = None, {}
    duration = _duration(designed, predicted)
    if measure:
        sim = simulate(replace(designed, duration=duration), backend="c")
        comparison = compare_rates(sim)
        peaks = {name: float(np.max(np.abs(sim.series(name)))) for name in ("F", "N")}
        if sim.crossings:
            first = sim.crossings[0]
            more = f" and {len(sim.crossings) - 1} more" if len(sim.crossings) > 1 else ""
            notes.append(f"WARNING: in the measuring run a speed reaches v = 0 (robot "
                         f"{first.robot} at t = {first.time:.4g} s{more}), outside the "
                         "assumption of Proposition 1: bound the gains that drive the speed "
                         "(--force-max, --a-max, --b-max)")
    if comparison is not None:
        notes += _measure_notes(comparison)
    if coordination.defective:
        notes.append("the coordination design is critical damping: its slowest eigenvalue is "
                     "a double root, so the coordination errors decay like "
                     "(1 + rate t) e^(-rate t)")
    return DesignResult(
        scenario=scenario, designed=designed, text=new_text, coordination=coordination,
        path_following=path, target=target, aims=aims, before=predicted_rates(scenario),
        predicted=predicted, comparison=comparison, duration=duration, peaks=peaks,
        bounds=_bounds_data(cb, pb), notes=tuple(notes))
