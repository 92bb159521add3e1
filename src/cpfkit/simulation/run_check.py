"""One run of a campaign, integrated in the generated C and judged: :func:`check_run`.

The run is integrated by ``cpf_fleet_run`` in chunks of :data:`CHECK_INTERVAL`
seconds; after each chunk ``cpf_fleet_outputs`` gives F, N and the errors at
every sample of it (``cpf_fleet_lyapunov`` gives V and V2 once, at the end), and the run stops early
once every error has stayed below the tolerance for T_hold (see
:mod:`cpfkit.simulation.campaign_spec`). Python runs once per chunk, never per
step.

What is recorded (:class:`RunRecord`):

* ``converged`` - every error below ``tolerance`` for the last T_hold of the
  simulated horizon, and ``settling_time`` (:func:`~cpfkit.simulation.metrics.settling_time`);
* ``peak_F``, ``peak_N`` - the largest ``|F|`` and ``|N|`` over robots and time;
* ``crossings`` - the v = 0 crossings (:func:`~cpfkit.simulation.simulate.speed_crossings`);
* ``v2_monotone`` - V2 of every robot non-increasing over every step on which
  sign(v) is constant, up to :func:`lyapunov_slack`; ``v2_max_rise`` is the
  largest rise, in units of that slack (<= 1 passes). ``v_monotone`` is the
  same test for V of (5), which is recorded but not required: V is
  non-increasing only when r = phi (the kinematic case of (6)); with the
  torque law only V2 is;
* ``reachable`` and ``condition17`` - whether Proposition 2 covers the run's
  graph and gains (a globally reachable vertex, and (17));
* ``wall_time`` - seconds spent on the run (not part of ``runs.csv``, which
  must not depend on the machine).

Outcomes, first match wins: ``diverged`` (the integration left the floats),
``v2_rise``, ``speed_crossing`` (v reached 0: outside Proposition 1),
``outside_prop2`` (no globally reachable vertex, or (17) fails: outside
Proposition 2), ``converged``, ``not_converged``. ``diverged``, ``v2_rise``
and ``not_converged`` are failures of the claims (:data:`FAILURES`).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from dataclasses import dataclass, replace
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np

from cpfkit._arrays import readonly
from cpfkit.coordination.condition17 import condition17_of
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import has_globally_reachable_vertex
from cpfkit.graph.spectrum import laplacian_spectrum
from cpfkit.simulation.metrics import HOLD_RTOL, error_signals, held, settling_time
from cpfkit.simulation.scenario import Scenario
from cpfkit.simulation.simulate import SimulationResult, speed_crossings
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = [
    "CHECK_INTERVAL",
    "FAILURES",
    "LYAPUNOV_ATOL",
    "LYAPUNOV_RTOL",
    "MAX_REFINED_STEPS",
    "OUTCOMES",
    "REFINE_FACTOR",
    "RunRecord",
    "RunTrajectory",
    "as_result",
    "check_run",
    "judge_run",
    "judged_steps",
    "lyapunov_slack",
    "outcome_of",
    "prop2_covers",
    "psi_e_wraps",
    "refined_rise",
]

#: Simulated seconds between two early-stop checks (one C call per chunk).
CHECK_INTERVAL = 1.0
#: Slack of "V2 non-increasing" per step: a rise of V2 over one step counts only above
#: ``LYAPUNOV_ATOL + LYAPUNOV_RTOL * V2``. Fixed-step RK4 is not exactly monotone, and V2 is
#: computed in floating point; the measured rises on the default campaign are below
#: 1e-3 of this slack (see the README).
LYAPUNOV_RTOL = 1e-9
LYAPUNOV_ATOL = 1e-12
OUTCOMES = ("diverged", "v2_rise", "coarse_step", "speed_crossing", "outside_prop2",
            "converged", "not_converged")
#: A run whose V2 rose is integrated again with the step divided by this; if V2 is then
#: monotone, the rise was the integrator's (outcome ``coarse_step``), not the law's.
REFINE_FACTOR = 10
#: Longest refined run [steps]: its samples take (steps + 1) x n x 16 x 8 bytes (51 MB per
#: robot here). A longer one is not refined, and a V2 rise stays a failure (``v2_rise``).
MAX_REFINED_STEPS = 400_000
FAILURES = ("diverged", "v2_rise", "not_converged")
#: Graphs and gains whose Proposition 2 coverage is kept (:func:`prop2_covers`).
PROP2_CACHE_SIZE = 4096


def lyapunov_slack(values: np.ndarray) -> np.ndarray:
    """The allowed rise of a Lyapunov function over one step from ``values``."""
    return LYAPUNOV_ATOL + LYAPUNOV_RTOL * np.abs(values)


@dataclass(frozen=True)
class RunRecord:
    """What one run gave (see the module for each field)."""

    run: int
    outcome: str
    converged: bool
    settling_time: float | None
    stop_time: float
    peak_F: float
    peak_N: float
    crossings: int
    wraps: int
    v2_monotone: bool
    v2_max_rise: float
    refined_v2_max_rise: float | None
    v_monotone: bool
    reachable: bool
    condition17: bool
    final_error: float
    wall_time: float

    @property
    def failed(self) -> bool:
        """Whether the run contradicts Propositions 1-2 (:data:`FAILURES`)."""
        return self.outcome in FAILURES


@dataclass(frozen=True)
class RunTrajectory:
    """The samples of one checked run, up to its stop (what ``--replay`` writes)."""

    states: np.ndarray
    controls: np.ndarray
    diagnostics: np.ndarray
    lyapunov: np.ndarray


_LOCAL = threading.local()


def _buffers(samples: int, n: int, fresh: bool = False
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Arrays for states, controls, diagnostics and V, V2 of a run, reused by this thread.

    A run of the default scenario needs 7 MB; allocating them anew for each run costs page
    faults (and, in a Dask worker, whose allocator returns freed memory at once, an mmap
    each time: runs were 30 % slower), so a campaign reuses one set per thread.
    """
    key = (samples, n)
    if fresh or getattr(_LOCAL, "key", None) != key:
        arrays = (np.empty((samples, n, len(STATE_NAMES))), np.empty((samples, n, 3)),
                  np.empty((samples, n, 5)), np.empty((samples, n, 2)))
        if fresh:
            return arrays
        _LOCAL.key, _LOCAL.arrays = key, arrays
    return _LOCAL.arrays


def prop2_covers(scenario: Scenario) -> tuple[bool, bool]:
    """``(reachable, condition17)``: whether Proposition 2 covers the graph and gains.

    Cached by graph and gains: the runs of a campaign share a few graphs (its links
    dropped or not), and the spectrum is the same each time. (17) is decided as the eigen
    report decides it (:func:`~cpfkit.coordination.condition17.condition17_of`, exactly or by
    enclosures), and a verdict that is not certified does not count as covered.

    Examples
    --------
    >>> from cpfkit.simulation.scenario import default_scenario
    >>> prop2_covers(default_scenario())
    (True, True)
    """
    gains = scenario.coordination
    return _prop2_covers(scenario.graph, gains.a_exact, gains.b_exact)


@lru_cache(maxsize=PROP2_CACHE_SIZE)
def _prop2_covers(graph: Digraph, a: Fraction, b: Fraction) -> tuple[bool, bool]:
    if not has_globally_reachable_vertex(graph):
        return False, False
    cond = condition17_of(laplacian_spectrum(graph), a, b)
    return True, bool(cond.holds and cond.certified)


def psi_e_wraps(psi_e: np.ndarray) -> np.ndarray:
    """Steps (K, n) on which psi_e, wrapped to (-pi, pi], jumped by about 2 pi."""
    return np.abs(np.diff(psi_e, axis=0)) > math.pi


def judged_steps(v: np.ndarray, psi_e: np.ndarray, y_e: np.ndarray, torque_jumps_at_zero: bool
                 ) -> np.ndarray:
    """The steps (K, n) on which the Lyapunov functions are judged.

    Left out: a step on which sign(v) changes or v is 0 (sigma jumps: outside
    Proposition 1), one on which psi_e wraps (V of (5) is written with the
    wrapped psi_e, so it jumps there), and, when ``torque_jumps_at_zero`` (the
    paper's sigma, only C^1 at y_e = 0, so N jumps), one on which y_e changes
    sign: a fixed RK4 step across a jump of N is only first-order accurate.
    """
    sign = np.sign(v)
    keep = (sign[1:] == sign[:-1]) & (sign[1:] != 0) & ~psi_e_wraps(psi_e)
    if torque_jumps_at_zero:
        keep &= np.sign(y_e[1:]) == np.sign(y_e[:-1])
    return keep


def _monotone(values: np.ndarray, keep: np.ndarray) -> tuple[bool, float]:
    """Largest rise of ``values`` (K+1, n) over the ``keep`` steps, in units of the slack."""
    if values.shape[0] < 2:
        return True, 0.0
    with np.errstate(invalid="ignore", over="ignore"):
        rise = (values[1:] - values[:-1]) / lyapunov_slack(values[:-1])
    rise = np.where(keep, np.where(np.isnan(rise), np.inf, rise), -np.inf)  # NaN fails
    worst = float(np.max(rise))
    return worst <= 1.0, min(max(worst, 0.0), sys.float_info.max)


def _finite_rows(*arrays: np.ndarray) -> np.ndarray:
    """Whether every value of each sample (first axis) of all ``arrays`` is finite."""
    return np.logical_and.reduce([np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=1)
                                  for a in arrays])


def _peak(values: np.ndarray) -> float:
    """The largest finite ``|value|`` (0 when there is none)."""
    finite = np.abs(values[np.isfinite(values)])
    return float(finite.max()) if finite.size else 0.0


def check_run(scenario: Scenario, library: Any, run: int = 0, *,
              keep_trajectory: bool = False, refine: bool = True,
              reuse_buffers: bool = True) -> tuple[RunRecord, RunTrajectory | None]:
    """Integrate ``scenario`` with the loaded C ``library`` and judge it (see the module).

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (:func:`~cpfkit.simulation.montecarlo.run_scenario`),
        with its ``campaign`` tolerances.
    library : CLibrary
        The double-precision library of ``scenario.law``
        (:func:`~cpfkit.codegen.binding.load_library`).
    run : int
        The run id, copied into the record.
    keep_trajectory : bool
        Also return the samples (for ``--replay``).
    refine : bool
        If V2 rose, integrate the run again with ``dt / REFINE_FACTOR`` (over
        the same simulated time, up to :data:`MAX_REFINED_STEPS` steps) and
        record its largest rise: ``coarse_step`` when V2 is monotone at the finer
        step.
    reuse_buffers : bool
        Integrate into this thread's arrays of the last run of the same size (see
        :func:`_buffers`); the refined run uses arrays of its own.

    Returns
    -------
    RunRecord, RunTrajectory or None
    """
    start = time.perf_counter()
    spec = scenario.campaign
    fleet = scenario.fleet_data()
    n, total, dt = fleet.n, fleet.steps, fleet.dt
    hold = spec.hold_for(scenario.duration)
    edges = scenario.graph.edge_list()
    states, controls, diags, lyap = _buffers(total + 1, n, fresh=not reuse_buffers)
    states[0] = fleet.initial
    current = np.array(fleet.initial, dtype=float)
    chunk = max(1, round(CHECK_INTERVAL / dt))
    hold_steps = hold / dt * (1 - HOLD_RTOL)  # the slack of metrics.held
    done, last_above, diverged = 0, -1, False

    session = library.session(fleet)

    def outputs(lo: int, hi: int) -> int:
        """Outputs of samples lo..hi-1; the count of them, from lo, that are all finite."""
        nonlocal last_above
        with np.errstate(all="ignore"):
            controls[lo:hi], diags[lo:hi] = session.outputs(states[lo:hi])
        ok = _finite_rows(states[lo:hi], controls[lo:hi], diags[lo:hi])
        good = hi - lo if ok.all() else int(np.argmin(ok))
        if spec.early_stop:  # only the early stop reads the last sample above the tolerance
            above = ~np.all(np.abs(error_signals(diags[lo:lo + good], edges)) < spec.tolerance,
                            axis=1)
            if above.any():
                last_above = lo + int(np.flatnonzero(above)[-1])
        return good

    diverged = outputs(0, 1) < 1
    while done < total and not diverged:
        m = min(chunk, total - done)
        with np.errstate(all="ignore"):
            session.run(current, m, states[done + 1:done + 1 + m])
        good = outputs(done + 1, done + 1 + m)  # the samples before the first one not finite
        diverged = good < m
        done += good
        if spec.early_stop and done - (last_above + 1) >= hold_steps:
            break
    end = done + 1
    with np.errstate(all="ignore"):
        lyap[:end] = session.lyapunov(states[:end])  # once: only the final check needs them
    return judge_run(scenario, library, run, states[:end], controls[:end], diags[:end],
                     lyap[:end], diverged, start, keep_trajectory=keep_trajectory,
                     refine=refine)


def refined_rise(scenario: Scenario, library: Any, run: int, end: int) -> float | None:
    """V2's largest rise when the run's ``end`` samples are integrated again at
    ``dt / REFINE_FACTOR`` (None when that is over :data:`MAX_REFINED_STEPS` steps)."""
    dt = scenario.dt
    if (end - 1) * REFINE_FACTOR > MAX_REFINED_STEPS:
        return None
    fine = scenario.with_time(dt=dt / REFINE_FACTOR, duration=max((end - 1) * dt, dt))
    fine = replace(fine, campaign=replace(scenario.campaign, early_stop=False))
    return check_run(fine, library, run, refine=False, reuse_buffers=False)[0].v2_max_rise


def outcome_of(diverged: bool, v2_ok: bool, refined: float | None, crossings: int,
               covered: bool, converged: bool) -> str:
    """The outcome of a judged run, first match wins (see the module)."""
    if diverged:
        return "diverged"
    if not v2_ok:
        return "v2_rise" if refined is None or refined > 1.0 else "coarse_step"
    if crossings:
        return "speed_crossing"
    if not covered:
        return "outside_prop2"
    return "converged" if converged else "not_converged"


def judge_run(scenario: Scenario, library: Any, run: int, states: np.ndarray,
              controls: np.ndarray, diags: np.ndarray, lyap: np.ndarray, diverged: bool,
              start: float, *, keep_trajectory: bool = False, refine: bool = True
              ) -> tuple[RunRecord, RunTrajectory | None]:
    """Judge an integrated run from its samples up to its stop (see :func:`check_run`).

    ``states``, ``controls``, ``diags`` and ``lyap`` hold the samples 0 .. stop;
    ``diverged`` whether the integration left the floats before the last of them;
    ``start`` the ``perf_counter`` time the run began; ``library`` the scalar library
    (for the refined run).
    """
    spec = scenario.campaign
    dt = scenario.dt
    hold = spec.hold_for(scenario.duration)
    edges = scenario.graph.edge_list()
    end = states.shape[0]
    finite_v = _finite_rows(lyap[:end])
    if not finite_v.all():
        end, diverged = max(1, int(np.argmin(finite_v))), True
    t = np.arange(end) * dt
    errors = error_signals(diags[:end], edges)
    settled = None if diverged else settling_time(t, errors, spec.tolerance)
    converged = not diverged and held(float(t[-1]), settled, hold)
    v = states[:end, :, 3]
    wraps = psi_e_wraps(diags[:end, :, 2])
    keep = judged_steps(v, diags[:end, :, 2], diags[:end, :, 1],
                        scenario.law.sigma_kind == "paper")
    v2_ok, v2_rise = _monotone(lyap[:end, :, 1], keep)
    v_ok, _ = _monotone(lyap[:end, :, 0], keep)
    crossings = len(speed_crossings(t, v))
    reachable, cond17 = prop2_covers(scenario)
    refined = (refined_rise(scenario, library, run, end)
               if not v2_ok and not diverged and refine else None)
    outcome = outcome_of(diverged, v2_ok, refined, crossings, reachable and cond17, converged)
    record = RunRecord(
        run=run, outcome=outcome, converged=converged, settling_time=settled,
        stop_time=float(t[-1]), peak_F=_peak(controls[:end, :, 0]),
        peak_N=_peak(controls[:end, :, 1]), crossings=crossings,
        wraps=int(np.count_nonzero(wraps)),
        v2_monotone=v2_ok, v2_max_rise=v2_rise, refined_v2_max_rise=refined, v_monotone=v_ok,
        reachable=reachable,
        condition17=cond17, final_error=_peak(errors[-1]),
        wall_time=time.perf_counter() - start)
    trajectory = RunTrajectory(states[:end].copy(), controls[:end].copy(), diags[:end].copy(),
                               lyap[:end].copy()) if keep_trajectory else None
    return record, trajectory


def as_result(scenario: Scenario, trajectory: RunTrajectory, wall_time: float
              ) -> SimulationResult:
    """The checked run as a :class:`SimulationResult` (for trajectory.csv and the figures)."""
    end = trajectory.states.shape[0]
    t = np.arange(end) * scenario.dt
    return SimulationResult(
        t=readonly(t, float, copy=False), states=readonly(trajectory.states, float),
        controls=readonly(trajectory.controls, float),
        diagnostics=readonly(trajectory.diagnostics, float),
        crossings=speed_crossings(t, trajectory.states[:, :, 3]), backend="c",
        dt=scenario.dt, wall_time=wall_time, scenario=scenario.with_time(
            duration=float(t[-1])) if end > 1 else scenario)
