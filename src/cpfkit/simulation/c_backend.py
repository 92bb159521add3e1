"""The generated-C fixed-step RK4 integrator of a fleet (see :mod:`cpfkit.simulation.backends`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.codegen.binding import load_library
from cpfkit.codegen.build import build_library
from cpfkit.limits import CHUNK
from cpfkit.simulation.backends import Progress, check_finite
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.path_family import ARC, PathFamily
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = ["fleet_library", "run_c"]

_LIBRARIES: dict[tuple[PathFollowingLaw, PathFamily, str], Any] = {}


def fleet_library(law: PathFollowingLaw, family: PathFamily = ARC,
                  cache: str | Path | None = None) -> Any:
    """The double library of ``law`` and ``family``, built or found in the cache once per process.

    Returns
    -------
    cpfkit.codegen.binding.CLibrary
    """
    key = (law, family, str(cache))
    if key not in _LIBRARIES:
        _LIBRARIES[key] = load_library(
            build_library("double", cache=cache, law=law, family=family), "double", family)
    return _LIBRARIES[key]


def run_c(fleet: FleetData, progress: Progress | None = None, cache: str | Path | None = None
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate with the generated C of ``fleet.law`` and ``fleet.family`` (:func:`fleet_library`).

    Same returns as :func:`run_casadi`.
    """
    lib = fleet_library(fleet.law, fleet.family, cache)
    total = fleet.steps
    states = np.empty((total + 1, fleet.n, len(STATE_NAMES)))
    states[0] = fleet.initial
    current = np.array(fleet.initial, dtype=float)
    done = 0
    while done < total:
        m = min(CHUNK, total - done)
        lib.run(fleet, current, m, states[done + 1:done + 1 + m])
        check_finite(states[done + 1:done + 1 + m], done + 1, fleet.dt)
        done += m
        if progress is not None:
            progress(done, total)
    control, diag = lib.outputs(fleet, states)
    return states, control, diag
