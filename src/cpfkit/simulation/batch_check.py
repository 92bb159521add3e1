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

import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from cpfkit.simulation.metrics import HOLD_RTOL
from cpfkit.simulation.run_check import CHECK_INTERVAL, RunRecord, RunTrajectory, judge_run
from cpfkit.simulation.scenario import Scenario
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = ["check_batch"]

_LOCAL = threading.local()


def _buffers(samples: int, n: int, width: int) -> tuple[np.ndarray, ...]:
    """States, controls, diagnostics and V, V2 of a batch, lane last, reused by this thread
    (as :func:`~cpfkit.simulation.run_check.check_run` reuses its own)."""
    key = (samples, n, width)
    if getattr(_LOCAL, "key", None) != key:
        _LOCAL.key = key
        _LOCAL.arrays = tuple(np.empty((samples, n, f, width))
                              for f in (len(STATE_NAMES), 3, 5, 2))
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
    states, controls, diags, lyap = _buffers(total + 1, n, width)
    initial = np.stack([np.asarray(f.initial, dtype=float) for f in fleets])
    states[0] = np.moveaxis(np.concatenate([initial, np.repeat(initial[:1], width - lanes,
                                                               axis=0)]), 0, -1)
    union = sorted({e for s in scenarios for e in s.graph.edge_list()})
    edges = np.array([(i - 1, j - 1) for i, j in union], dtype=np.intp).reshape(-1, 2)
    mask = np.zeros((len(union), width))
    for k, s in enumerate(scenarios):
        own = set(s.graph.edge_list())
        mask[:, k] = [1.0 if e in own else 0.0 for e in union]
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
    out = []
    for k in range(lanes):
        end = int(done[k]) + 1
        out.append(judge_run(scenarios[k], library, runs[k], states[:end, :, :, k],
                             controls[:end, :, :, k], diags[:end, :, :, k],
                             lyap[:end, :, :, k], bool(diverged[k]), start,
                             keep_trajectory=keep_trajectory))
    return out
