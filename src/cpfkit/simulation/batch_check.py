"""Runs of a campaign checked W at a time, in the lanes of a batched kernel: :func:`check_batch`.

It does what :func:`~cpfkit.simulation.run_check.check_run` does for each run, on
up to W runs at once: the replicas are advanced together by the batched kernel
(:mod:`cpfkit.codegen.batch`) in chunks of
:data:`~cpfkit.simulation.run_check.CHECK_INTERVAL`, their controls, errors, V and
V2 come from one call per chunk, and each run stops on its own: a run that has held
below the tolerance for T_hold, or diverged, stops counting, while the others go on
(its lane is still computed, and ignored). The buffers keep the lane last, as the
kernel does, so no chunk is copied between layouts. Each run is then judged by
:func:`~cpfkit.simulation.run_check.judge_run` on its own samples, exactly as the
scalar path judges it: the generic kernel gives the scalar records bit for bit.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from cpfkit.simulation.metrics import HOLD_RTOL, error_signals, held
from cpfkit.simulation.run_check import (
    CHECK_INTERVAL,
    RunRecord,
    RunTrajectory,
    _peak,
    judge_run,
    lyapunov_slack,
    outcome_of,
    prop2_covers,
    refined_rise,
)
from cpfkit.simulation.scenario import Scenario
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = ["check_batch"]

_LOCAL = threading.local()


def _buffers(samples: int, n: int, width: int) -> tuple[np.ndarray, ...]:
    """States, controls, diagnostics, V and V2, and whether each sample's errors are below
    the tolerance, of a batch, lane last, reused by this thread (as
    :func:`~cpfkit.simulation.run_check.check_run` reuses its own)."""
    key = (samples, n, width)
    if getattr(_LOCAL, "key", None) != key:
        _LOCAL.key = key
        _LOCAL.arrays = (*(np.empty((samples, n, f, width))
                           for f in (len(STATE_NAMES), 3, 5, 2)),
                         np.empty((samples, width), dtype=bool))
    return _LOCAL.arrays


def _below(diags: np.ndarray, edges: np.ndarray, mask: np.ndarray, tolerance: float
           ) -> np.ndarray:
    """(count, W): whether every error of each sample of each lane is below ``tolerance``,
    as ``error_signals`` sees them (x_e, y_e, psi_e, eta; xi_i - xi_j over the lane's
    edges); NaN is not below."""
    own = np.all(np.abs(diags[:, :, [0, 1, 2, 4], :]) < tolerance, axis=(1, 2))
    if edges.size == 0:
        return own
    xi = diags[:, :, 3, :]
    links = np.abs(xi[:, edges[:, 0], :] - xi[:, edges[:, 1], :]) < tolerance
    return own & np.all(links | (mask[None] == 0), axis=1)


def check_batch(scenarios: Sequence[Scenario], runs: Sequence[int], batch: Any, kernel: str,
                library: Any, keep_trajectory: bool = False
                ) -> list[tuple[RunRecord, RunTrajectory | None]]:
    """Integrate and judge up to W runs together (one lane each).

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs' scenarios (:func:`~cpfkit.simulation.montecarlo.run_scenario`); they
        share the fleet's size, paths, law and dt.
    runs : sequence of int
        Their run ids.
    batch : BatchLibrary
        The batched kernels (:func:`~cpfkit.codegen.batch.load_batch_library`).
    kernel : str
        ``"generic"``, ``"avx2"`` or ``"avx512"``.
    library : CLibrary
        The scalar library, for a refined run (see ``check_run``).
    keep_trajectory : bool
        Also return each run's samples (for ``--replay``).

    Returns
    -------
    list of (RunRecord, RunTrajectory or None)
        One per run, in order.
    """
    start = time.perf_counter()
    fleets = [s.fleet_data() for s in scenarios]
    prepared = batch.prepare(kernel, fleets)
    lanes, n, width = len(fleets), prepared.n, prepared.width
    spec = scenarios[0].campaign
    total, dt = fleets[0].steps, fleets[0].dt
    hold_steps = spec.hold_for(scenarios[0].duration) / dt * (1 - HOLD_RTOL)
    states, controls, diags, lyap, below_all = _buffers(total + 1, n, width)
    initial = np.stack([np.asarray(f.initial, dtype=float) for f in fleets])
    states[0] = np.moveaxis(np.concatenate([initial, np.repeat(initial[:1], width - lanes,
                                                               axis=0)]), 0, -1)
    edges, mask = prepared.edges, prepared.mask  # the union of the lanes' graphs, masked
    chunk = max(1, round(CHECK_INTERVAL / dt))
    done = np.zeros(lanes, dtype=np.int64)
    last_above = np.full(lanes, -1)
    diverged = np.zeros(lanes, dtype=bool)
    active = np.ones(lanes, dtype=bool)

    def outputs(lo: int, hi: int) -> None:
        """Outputs of samples lo..hi-1 of every lane; each active lane's stop and errors."""
        with np.errstate(all="ignore"):
            batch.outputs_into(prepared, states[lo:hi], controls[lo:hi], diags[lo:hi],
                               lyap[lo:hi])
            finite = (np.all(np.isfinite(states[lo:hi]), axis=(1, 2))
                      & np.all(np.isfinite(controls[lo:hi]), axis=(1, 2))
                      & np.all(np.isfinite(diags[lo:hi]), axis=(1, 2)))
            below = _below(diags[lo:hi], edges, mask, spec.tolerance)
        below_all[lo:hi] = below
        for k in np.flatnonzero(active):
            ok = finite[:, k]
            good = hi - lo if ok.all() else int(np.argmin(ok))
            above = np.flatnonzero(~below[:good, k])
            if above.size:
                last_above[k] = lo + int(above[-1])
            if lo > 0:
                done[k] += good
            if good < hi - lo:
                diverged[k], active[k] = True, False

    outputs(0, 1)
    step = 0
    current = np.ascontiguousarray(states[0])
    while step < total and active.any():
        m = min(chunk, total - step)
        with np.errstate(all="ignore"):
            batch.run_into(prepared, m, current, states[step + 1:step + 1 + m])
        outputs(step + 1, step + 1 + m)
        step += m
        if spec.early_stop:
            active &= ~(done - (last_above + 1) >= hold_steps)
    if keep_trajectory:  # the replay: one lane's samples, judged as the scalar path does
        out = []
        for k in range(lanes):
            end = int(done[k]) + 1
            out.append(judge_run(scenarios[k], library, runs[k], states[:end, :, :, k],
                                 controls[:end, :, :, k], diags[:end, :, :, k],
                                 lyap[:end, :, :, k], bool(diverged[k]), start,
                                 keep_trajectory=True))
        return out
    records = judge_lanes(scenarios, library, runs, states, controls, diags, lyap, below_all,
                          done + 1, diverged, start)
    return [(record, None) for record in records]


def judge_lanes(scenarios: Sequence[Scenario], library: Any, runs: Sequence[int],
                states: np.ndarray, controls: np.ndarray, diags: np.ndarray, lyap: np.ndarray,
                below: np.ndarray, ends: np.ndarray, diverged: np.ndarray, start: float
                ) -> list[RunRecord]:
    """:func:`~cpfkit.simulation.run_check.judge_run` for every lane at once.

    The arrays are lane last, (samples, n, fields, W), and ``below`` (samples, W) says
    whether every error of a sample is below the tolerance; lane k's run holds samples
    0 .. ``ends[k]`` - 1. Every quantity is the one ``judge_run`` computes, by the same
    floating-point operations on the same numbers (comparisons, maxima and counts), so
    the records are the same bit for bit; the runs' own loops over robots, steps and
    edges run over the lanes together.
    """
    lanes = len(scenarios)
    spec, dt = scenarios[0].campaign, scenarios[0].dt
    hold = spec.hold_for(scenarios[0].duration)
    ends = np.array(ends[:lanes], dtype=np.int64)
    diverged = np.array(diverged[:lanes], dtype=bool)
    size = int(ends.max())
    sl = (slice(0, size), Ellipsis, slice(0, lanes))
    samples = np.arange(size)[:, None]
    with np.errstate(all="ignore"):
        finite_v = np.all(np.isfinite(lyap[:size, :, :, :lanes]), axis=(1, 2)) | (
            samples >= ends[None, :])
        for k in np.flatnonzero(~np.all(finite_v, axis=0)):
            ends[k], diverged[k] = max(1, int(np.argmin(finite_v[:, k]))), True
        inside = samples < ends[None, :]                                   # (S, L)
        steps = inside[1:] & inside[:-1] if size > 1 else np.zeros((0, lanes), dtype=bool)
        v = states[sl][:, :, 3]                                            # (S, n, L)
        psi_e, y_e = diags[sl][:, :, 2], diags[sl][:, :, 1]
        sign = np.sign(v)
        wraps = np.abs(np.diff(psi_e, axis=0)) > np.pi                     # (S-1, n, L)
        keep = (sign[1:] == sign[:-1]) & (sign[1:] != 0) & ~wraps
        if scenarios[0].law.sigma_kind == "paper":
            keep &= np.sign(y_e[1:]) == np.sign(y_e[:-1])
        keep &= steps[:, None, :]
        v2_rise = _rises(lyap[sl][:, :, 1], keep)
        v_rise = _rises(lyap[sl][:, :, 0], keep)
        change = (sign[1:] != sign[:-1]) & steps[:, None, :]
        a, b = v[:-1], v[1:]
        crossings = (np.sum(sign[0] == 0, axis=0)
                     + np.sum(change & ((b == 0) | (a != 0)), axis=(0, 1)))
        wrap_count = np.sum(wraps & steps[:, None, :], axis=(0, 1))
        peak_F = _peaks(controls[sl][:, :, 0], inside)
        peak_N = _peaks(controls[sl][:, :, 1], inside)
    records = []
    for k in range(lanes):
        end = int(ends[k])
        t_end = (end - 1) * dt
        above = ~below[:end, k]
        if bool(diverged[k]) or above[-1]:
            settled = None
        elif not above.any():
            settled = 0.0
        else:
            settled = float((int(np.flatnonzero(above)[-1]) + 1) * dt)
        converged = not diverged[k] and held(float(t_end), settled, hold)
        v2_ok, v2_max = v2_rise[k] <= 1.0, min(max(float(v2_rise[k]), 0.0), sys.float_info.max)
        v_ok = v_rise[k] <= 1.0
        reachable, cond17 = prop2_covers(scenarios[k])
        refined = (refined_rise(scenarios[k], library, runs[k], end)
                   if not v2_ok and not diverged[k] else None)
        outcome = outcome_of(bool(diverged[k]), bool(v2_ok), refined, int(crossings[k]),
                             reachable and cond17, bool(converged))
        records.append(RunRecord(
            run=runs[k], outcome=outcome, converged=bool(converged), settling_time=settled,
            stop_time=float(np.arange(end)[-1] * dt), peak_F=float(peak_F[k]),
            peak_N=float(peak_N[k]), crossings=int(crossings[k]), wraps=int(wrap_count[k]),
            v2_monotone=bool(v2_ok), v2_max_rise=v2_max, refined_v2_max_rise=refined,
            v_monotone=bool(v_ok), reachable=reachable, condition17=cond17,
            final_error=_final_error(diags[end - 1, :, :, k], scenarios[k]),
            wall_time=(time.perf_counter() - start) / lanes))
    return records


def _rises(values: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Per lane, the largest rise of ``values`` (S, n, L) over the ``keep`` steps, in units
    of the slack (``-inf`` with no step), as ``run_check._monotone`` computes it."""
    if values.shape[0] < 2:
        return np.full(values.shape[-1], -np.inf)
    rise = (values[1:] - values[:-1]) / lyapunov_slack(values[:-1])
    rise = np.where(keep, np.where(np.isnan(rise), np.inf, rise), -np.inf)
    return np.max(rise, axis=(0, 1))


def _peaks(values: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Per lane, the largest finite ``|value|`` over its samples (0 when there is none)."""
    a = np.abs(values)
    a = np.where(np.isfinite(a) & inside[:, None, :], a, -np.inf)
    best = np.max(a, axis=(0, 1))
    return np.where(np.isfinite(best), best, 0.0)


def _final_error(diag: np.ndarray, scenario: Scenario) -> float:
    """``_peak`` of the error signals at one sample (diag: n, 5)."""
    return _peak(error_signals(diag[None], scenario.graph.edge_list())[0])
