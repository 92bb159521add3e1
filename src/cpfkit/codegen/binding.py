"""ctypes binding of the compiled controller library (the API of ``cpf.h``)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.errors import CodegenError
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.robot import (
    CONTROL_NAMES,
    DIAGNOSTIC_NAMES,
    LEADER_NAMES,
    PATH_NAMES,
    ROBOT_GAIN_NAMES,
    STATE_NAMES,
)

__all__ = ["CLibrary", "load_library"]


def _struct(name: str, fields: tuple[str, ...], real: Any) -> type[ctypes.Structure]:
    return type(name, (ctypes.Structure,), {"_fields_": [(f, real) for f in fields]})


@dataclass(frozen=True)
class CLibrary:
    """A loaded controller library and the ctypes mirrors of its structs.

    Attributes
    ----------
    path : pathlib.Path
        The shared object.
    precision : str
        ``"double"`` or ``"float"``.
    lib : ctypes.CDLL
        The library, with argument types declared.
    real : type
        ``ctypes.c_double`` or ``ctypes.c_float``.
    dtype : numpy.dtype
        The matching numpy dtype.
    State, Path, Gains, Leader, Control, Diagnostics, Work, Fleet : type
        ctypes Structures of ``cpf.h``.
    """

    path: Path
    precision: str
    lib: Any
    real: Any
    dtype: Any
    State: Any
    Path: Any
    Gains: Any
    Leader: Any
    Control: Any
    Diagnostics: Any
    Work: Any
    Fleet: Any

    def fleet(self, data: FleetData) -> tuple[Any, list[Any]]:
        """A ``cpf_fleet`` for ``data`` and the buffers it points into (keep them alive)."""
        start, index = data.csr()
        paths = np.ascontiguousarray(data.paths, dtype=self.dtype)
        start = np.ascontiguousarray(start, dtype=np.intc)
        index = np.ascontiguousarray(index if index.size else np.zeros(1), dtype=np.intc)
        fleet = self.Fleet(
            n=data.n,
            paths=paths.ctypes.data_as(ctypes.POINTER(self.Path)),
            nbr_start=start.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            nbr=index.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
            gains=self.Gains(*data.gains.tolist()), leader=self.Leader(*data.leader.tolist()))
        return fleet, [paths, start, index]

    def run(self, data: FleetData, states: np.ndarray, steps: int, out: np.ndarray) -> None:
        """Advance ``states`` (n, 6), in place, by ``steps``; states after each step to ``out``."""
        fleet, keep = self.fleet(data)
        work = (self.Work * max(data.n, 1))()
        rc = self.lib.cpf_fleet_run(ctypes.byref(fleet), self.real(data.dt), steps,
                                    _ptr(states, self.State), work, _ptr(out, self.State))
        del keep
        if rc != 0:
            raise CodegenError(f"cpf_fleet_run returned {rc}")

    def outputs(self, data: FleetData, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls (count, n, 3) and diagnostics (count, n, 5) at fleet states (count, n, 6)."""
        states = np.ascontiguousarray(states, dtype=self.dtype)
        count = states.shape[0]
        control = np.zeros((count, data.n, len(CONTROL_NAMES)), dtype=self.dtype)
        diag = np.zeros((count, data.n, len(DIAGNOSTIC_NAMES)), dtype=self.dtype)
        fleet, keep = self.fleet(data)
        work = (self.Work * max(data.n, 1))()
        rc = self.lib.cpf_fleet_outputs(ctypes.byref(fleet), count, _ptr(states, self.State),
                                        work, _ptr(control, self.Control),
                                        _ptr(diag, self.Diagnostics))
        del keep
        if rc != 0:
            raise CodegenError(f"cpf_fleet_outputs returned {rc}")
        return control, diag


def _ptr(array: np.ndarray, struct: Any) -> Any:
    if not array.flags.c_contiguous or not array.flags.writeable:
        raise CodegenError("ctypes buffers must be C-contiguous and writeable")
    return array.ctypes.data_as(ctypes.POINTER(struct))


def load_library(path: str | Path, precision: str = "double") -> CLibrary:
    """Load a library built by :func:`~cpfkit.codegen.build.build_library`.

    Parameters
    ----------
    path : path
        The shared object.
    precision : {"double", "float"}
        The precision it was built with.

    Returns
    -------
    CLibrary
    """
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    dtype = np.dtype(np.float32 if precision == "float" else np.float64)
    state = _struct("cpf_state", STATE_NAMES, real)
    path_t = _struct("cpf_path", PATH_NAMES, real)
    gains = _struct("cpf_gains", ROBOT_GAIN_NAMES, real)
    leader = _struct("cpf_leader", LEADER_NAMES, real)
    control = _struct("cpf_control", CONTROL_NAMES, real)
    diag = _struct("cpf_diagnostics", DIAGNOSTIC_NAMES, real)
    work = type("cpf_work", (ctypes.Structure,),
                {"_fields_": [("stage", state), ("acc", state), ("xi", real)]})
    fleet = type("cpf_fleet", (ctypes.Structure,), {"_fields_": [
        ("n", ctypes.c_int), ("paths", ctypes.POINTER(path_t)),
        ("nbr_start", ctypes.POINTER(ctypes.c_int)), ("nbr", ctypes.POINTER(ctypes.c_int)),
        ("gains", gains), ("leader", leader)]})
    lib = ctypes.CDLL(str(path))
    p = ctypes.POINTER
    lib.cpf_version.restype = ctypes.c_char_p
    lib.cpf_version.argtypes = []
    lib.cpf_controller.argtypes = [p(state), p(path_t), p(gains), p(leader), real, p(control),
                                   p(diag)]
    lib.cpf_rhs.argtypes = [p(state), p(path_t), p(gains), p(leader), real, p(state)]
    lib.cpf_rk4_step.argtypes = [p(state), p(path_t), p(gains), p(leader), real, real,
                                 p(state)]
    lib.cpf_xi.argtypes = [p(state), p(path_t)]
    lib.cpf_xi.restype = real
    lib.cpf_laplacian_row.argtypes = [real, p(real), ctypes.c_int]
    lib.cpf_laplacian_row.restype = real
    lib.cpf_fleet_check.argtypes = [p(fleet)]
    lib.cpf_fleet_step.argtypes = [p(fleet), real, p(state), p(work)]
    lib.cpf_fleet_run.argtypes = [p(fleet), real, ctypes.c_long, p(state), p(work), p(state)]
    lib.cpf_fleet_outputs.argtypes = [p(fleet), ctypes.c_long, p(state), p(work), p(control),
                                      p(diag)]
    for name in ("cpf_controller", "cpf_rhs", "cpf_rk4_step", "cpf_fleet_check",
                 "cpf_fleet_step", "cpf_fleet_run", "cpf_fleet_outputs"):
        getattr(lib, name).restype = ctypes.c_int
    return CLibrary(path=Path(path), precision=precision, lib=lib, real=real, dtype=dtype,
                    State=state, Path=path_t, Gains=gains, Leader=leader, Control=control,
                    Diagnostics=diag, Work=work, Fleet=fleet)
