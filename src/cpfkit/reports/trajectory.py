"""Trajectory CSV and JSON summary of a :class:`~cpfkit.simulation.simulate.SimulationResult`.

CSV columns: ``t``, then for each robot i (1-based) ``x_i, y_i, psi_i, v_i,
r_i, s_i, tau_i, xi_i, xe_i, ye_i, psie_i, F_i, N_i`` (SI units, rad; tau is the
curve parameter, equal to s on lines and circles), one row per
step, numbers with 17 significant digits (they read back bit-exactly).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.limits import CROSSINGS_LISTED
from cpfkit.simulation.simulate import SimulationResult, table_columns

__all__ = ["format_summary", "settling_text", "summary_json", "trajectory_columns",
           "write_summary_json", "write_trajectory_csv"]


#: Column names of ``trajectory.csv`` for n robots (those of :meth:`SimulationResult.table`).
trajectory_columns = table_columns


def write_trajectory_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write ``trajectory.csv`` of ``result`` to ``path``."""
    names, table = result.table()
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt="%.17g", delimiter=",", header=",".join(names), comments="")
    out = Path(path)
    out.write_text(buffer.getvalue(), encoding="utf-8")
    return out


def summary_json(result: SimulationResult) -> str:
    """The summary (final errors, v = 0 crossings, wall time) as indented JSON."""
    return json.dumps(result.summary(), indent=2, sort_keys=True) + "\n"


def write_summary_json(result: SimulationResult, path: str | Path) -> Path:
    """Write the JSON summary of ``result`` to ``path``."""
    out = Path(path)
    out.write_text(summary_json(result), encoding="utf-8")
    return out


def settling_text(summary: dict[str, Any]) -> str:
    """One line on the settling of a run, from its summary (converged, late, or not settled).

    Examples
    --------
    >>> settling_text({"settling": {"tolerance": 1e-3, "time": 32.0, "hold": 20.0,
    ...                             "converged": True}, "duration": 200.0})
    'settled at t = 32 s: every error below 0.001 from then on (hold 20 s required)'
    """
    s = summary["settling"]
    if s["converged"]:
        return (f"settled at t = {s['time']:g} s: every error below {s['tolerance']:g} from "
                f"then on (hold {s['hold']:g} s required)")
    if s["time"] is not None:
        return (f"NOT converged: every error is below {s['tolerance']:g} only from t = "
                f"{s['time']:g} s, less than the hold of {s['hold']:g} s before the end "
                f"(t = {summary['duration']:g} s)")
    return (f"NOT settled: some error is not below {s['tolerance']:g} at the end "
            f"(t = {summary['duration']:g} s)")


def format_summary(summary: dict[str, Any]) -> str:
    """A few human-readable lines of a summary (the JSON has every number)."""
    err = summary["final_errors"]
    law = summary["law"]
    sigma = f"sigma {law['sigma']}" + ("" if law["delta"] is None else
                                       f" (delta {law['delta']!r} m)")
    lines = [f"{summary['scenario']}: {summary['robots']} robots, backend {summary['backend']}, "
             f"{sigma}, {summary['steps']} steps of {summary['dt']} s "
             f"({summary['wall_time_s']:.3f} s wall time)",
             f"final max |x_e|, |y_e|: {err['max_abs_path_error']:.3e} m; "
             f"max |xi_i - xi_j| over edges: {err['max_abs_coordination_error']:.3e}"]
    lines.append(settling_text(summary))
    lines.append("peak " + ", ".join(
        f"|{name}| {peak['value']:.3g} (robot {peak['robot']}, t = {peak['time']:g} s)"
        for name in ("F", "N")
        for peak in [max(summary["peaks"][name], key=lambda p: p["value"])]))
    crossings = summary["speed_crossings"]
    if crossings:
        shown = ", ".join(f"robot {c['robot']} at t = {c['time']:.4f} s ({c['direction']})"
                          for c in crossings[:CROSSINGS_LISTED])
        more = (f" and {len(crossings) - CROSSINGS_LISTED} more"
                if len(crossings) > CROSSINGS_LISTED else "")
        lines.append(f"v = 0 crossings (outside Proposition 1): {shown}{more}")
    else:
        lines.append("v = 0 crossings: none")
    return "\n".join(lines)
