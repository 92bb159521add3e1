"""Runs of a campaign checked W at a time, in the lanes of a batched kernel: :func:`check_batch`.

It does what :func:`~cpfkit.simulation.run_check.check_run` does for each run, on
up to W runs at once: the replicas are advanced together by the batched kernel
(:mod:`cpfkit.codegen.batch`) in chunks of
:data:`~cpfkit.simulation.run_check.CHECK_INTERVAL`, their controls, errors, V and
V2, and whether each sample is finite and below the tolerance, come from one call per
chunk, and each run stops on its own: a run that has held below the tolerance for
T_hold, or diverged, stops counting, while the others go on (its lane is still
computed, and ignored). The buffers keep the lane last, as the kernel does, so no chunk
is copied between layouts. The runs are then judged together (:func:`judge_lanes`),
exactly as :func:`~cpfkit.simulation.run_check.judge_run` judges each on the scalar
path: the generic kernel gives the scalar records bit for bit.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from cpfkit.simulation.metrics import HOLD_RTOL, error_signals, held
from cpfkit.simulation.run_check import (
    CHECK_INTERVAL,
    LYAPUNOV_ATOL,
    LYAPUNOV_RTOL,
    RunRecord,
    RunTrajectory,
    _peak,
    judge_run,
    outcome_of,
    prop2_covers,
    refined_rise,
)
from cpfkit.simulation.scenario import Scenario
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = ["check_batch"]

_LOCAL = threading.local()
#: Rows of a block that :func:`_reduce_rows` reduces at once.
_BLOCK = 64


def _buffers(samples: int, n: int, width: int) -> tuple[np.ndarray, ...]:
    """States, controls, diagnostics, V and V2 of a batch, lane last, and whether each sample
    is finite, its V and V2 finite and its errors below the tolerance; reused by this thread
    (as :func:`~cpfkit.simulation.run_check.check_run` reuses its own)."""
    key = (samples, n, width)
    if getattr(_LOCAL, "key", None) != key:
        _LOCAL.key = key
        _LOCAL.arrays = (*(np.empty((samples, n, f, width))
                           for f in (len(STATE_NAMES), 3, 5, 2)),
                         *(np.empty((samples, width), dtype=bool) for _ in range(3)))
    return _LOCAL.arrays


def _last(flags: np.ndarray) -> np.ndarray:
    """Per column of ``flags`` (count, L), the index of its last True row (-1 with none)."""
    last = flags.shape[0] - 1 - np.argmax(flags[::-1], axis=0)
    return np.where(flags.any(axis=0), last, -1)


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
    states, controls, diags, lyap, finite, finite_v, below = _buffers(total + 1, n, width)
    initial = np.stack([np.asarray(f.initial, dtype=float) for f in fleets])
    states[0] = np.moveaxis(np.concatenate([initial, np.repeat(initial[:1], width - lanes,
                                                               axis=0)]), 0, -1)
    chunk = max(1, round(CHECK_INTERVAL / dt))
    rows = np.arange(chunk)[:, None]
    done = np.zeros(lanes, dtype=np.int64)
    last_above = np.full(lanes, -1)
    diverged = np.zeros(lanes, dtype=bool)
    active = np.ones(lanes, dtype=bool)

    def outputs(lo: int, hi: int) -> None:
        """Outputs of samples lo..hi-1 of every lane; each active lane's stop and errors."""
        with np.errstate(all="ignore"):
            batch.checked_outputs_into(prepared, states[lo:hi], controls[lo:hi],
                                       diags[lo:hi], lyap[lo:hi], spec.tolerance,
                                       finite[lo:hi], finite_v[lo:hi], below[lo:hi])
        count = hi - lo
        ok = finite[lo:hi, :lanes]
        good = np.where(ok.all(axis=0), count, np.argmin(ok, axis=0))  # finite samples
        last = _last(~below[lo:hi, :lanes] & (rows[:count] < good))
        last_above[:] = np.where(active & (last >= 0), lo + last, last_above)
        if lo > 0:
            done[:] += np.where(active, good, 0)
        stopped = active & (good < count)
        diverged[stopped], active[stopped] = True, False

    outputs(0, 1)
    step = 0
    current = states[0].copy()  # the kernel advances it in place; sample 0 stays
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
    records = judge_lanes(scenarios, batch, kernel, library, runs, states, controls, diags,
                          lyap, below, finite_v, done + 1, diverged, start)
    return [(record, None) for record in records]


def judge_lanes(scenarios: Sequence[Scenario], batch: Any, kernel: str, library: Any,
                runs: Sequence[int], states: np.ndarray, controls: np.ndarray,
                diags: np.ndarray, lyap: np.ndarray, below: np.ndarray, finite_v: np.ndarray,
                ends: np.ndarray, diverged: np.ndarray, start: float) -> list[RunRecord]:
    """:func:`~cpfkit.simulation.run_check.judge_run` for every lane at once.

    The arrays are lane last, (samples, n, fields, W); ``below`` and ``finite_v``
    (samples, W) say whether every error of a sample is below the tolerance and whether
    its V and V2 are finite; lane k's run holds samples 0 .. ``ends[k]`` - 1. Every
    quantity is the one ``judge_run`` computes, by the same floating-point operations on
    the same numbers (comparisons, maxima and counts), so the records are the same bit
    for bit: the runs' own loops over robots and edges are reduced per step in C
    (:meth:`~cpfkit.codegen.batch.BatchLibrary.judge_steps`), and their loops over the
    steps run over the lanes together, padding lanes included (they hold no sample).
    """
    lanes = len(scenarios)
    spec, dt = scenarios[0].campaign, scenarios[0].dt
    hold = spec.hold_for(scenarios[0].duration)
    size = int(np.max(ends[:lanes]))
    stop = np.zeros(states.shape[-1], dtype=np.int64)
    stop[:lanes] = ends[:lanes]
    diverged = np.array(diverged[:lanes], dtype=bool)
    samples = np.arange(size)[:, None]
    bad_v = ~finite_v[:size] & (samples < stop)
    for k in np.flatnonzero(_reduce_rows(np.logical_or, bad_v)):
        stop[k], diverged[k] = max(1, int(np.argmax(bad_v[:, k]))), True
    rise, crossing, wrap, peak = batch.judge_steps(
        kernel, states[:size], controls[:size], diags[:size], lyap[:size],
        scenarios[0].law.sigma_kind == "paper", LYAPUNOV_ATOL, LYAPUNOV_RTOL)
    steps = samples[1:] < stop                                             # (S-1, W)
    v_rise, v2_rise = (_reduce_rows(np.maximum, np.where(steps[:, None, :], rise, -np.inf))
                       if size > 1 else np.full(rise.shape[1:], -np.inf))
    crossings = crossing[0] + _reduce_rows(np.add, np.where(steps, crossing[1:], 0))
    wrap_count = _reduce_rows(np.add, np.where(steps, wrap, 0))
    best = _reduce_rows(np.maximum, np.where((samples < stop)[:, None, :], peak, -np.inf))
    peak_F, peak_N = np.where(np.isfinite(best), best, 0.0)
    records = []
    for k in range(lanes):
        end = int(stop[k])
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


def _reduce_rows(ufunc: np.ufunc, values: np.ndarray) -> np.ndarray:
    """``ufunc.reduce`` of ``values`` (S, ...) over its first axis. By blocks of
    :data:`_BLOCK` rows side by side, since numpy reduces short rows one at a time."""
    rows = values.reshape(values.shape[0], math.prod(values.shape[1:]))
    cut = rows.shape[0] - rows.shape[0] % _BLOCK
    parts = [rows[cut:]]
    if cut:
        blocks = ufunc.reduce(rows[:cut].reshape(-1, _BLOCK * rows.shape[1]), axis=0)
        parts.insert(0, blocks.reshape(_BLOCK, -1))
    return ufunc.reduce(np.concatenate(parts), axis=0).reshape(values.shape[1:])


def _final_error(diag: np.ndarray, scenario: Scenario) -> float:
    """``_peak`` of the error signals at one sample (diag: n, 5)."""
    return _peak(error_signals(diag[None], scenario.graph.edge_list())[0])
