"""ctypes binding of the compiled controller library (the API of ``cpf.h``)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.errors import CodegenError
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.path_family import ARC, PathFamily
from cpfkit.symbolic.robot import (
    CONTROL_NAMES,
    DIAGNOSTIC_NAMES,
    LEADER_NAMES,
    LYAPUNOV_NAMES,
    ROBOT_GAIN_NAMES,
    STATE_NAMES,
)

__all__ = ["CLibrary", "FleetSession", "load_library"]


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

    def session(self, data: FleetData) -> FleetSession:
        """``data`` set up once in C structs, for many calls (see :class:`FleetSession`)."""
        return FleetSession(self, data)

    def run(self, data: FleetData, states: np.ndarray, steps: int, out: np.ndarray) -> None:
        """Advance ``states`` (n, 7), in place, by ``steps``; states after each step to ``out``."""
        self.session(data).run(states, steps, out)

    def outputs(self, data: FleetData, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls (count, n, 3) and diagnostics (count, n, 5) at fleet states (count, n, 7)."""
        return self.session(data).outputs(states)

    def lyapunov(self, data: FleetData, states: np.ndarray) -> np.ndarray:
        """V (5) and V2 (count, n, 2) at fleet states (count, n, 7), by ``cpf_fleet_lyapunov``."""
        return self.session(data).lyapunov(states)


class FleetSession:
    """A fleet in the C structs of a :class:`CLibrary`, built once for many calls.

    A campaign calls the library a few hundred times per run (once per checked
    chunk); building the ``cpf_fleet`` and its CSR arrays each time was a fifth of
    a run's time.
    """

    def __init__(self, library: CLibrary, data: FleetData) -> None:
        self.library = library
        self.n = data.n
        self.fleet, self._keep = library.fleet(data)
        self.work = (library.Work * max(data.n, 1))()
        self.dt = library.real(data.dt)

    def _check(self, name: str, rc: int) -> None:
        if rc != 0:
            raise CodegenError(f"{name} returned {rc}")

    def _states(self, name: str, array: np.ndarray, count: int | None = None) -> None:
        """Refuse a buffer that C would read or write past its end (wrong shape or dtype)."""
        lead = array.shape[:-2] if count is None else (count,)
        if array.dtype != self.library.dtype or array.shape[-2:] != (self.n, len(STATE_NAMES)) \
                or len(lead) != (0 if count is None else 1) or (count is not None
                                                               and array.shape[0] < count):
            raise CodegenError(f"{name} must be {self.library.dtype} of shape "
                               f"{'(' + str(count) + ', ' if count is not None else '('}"
                               f"{self.n}, {len(STATE_NAMES)}), got {array.dtype} "
                               f"{array.shape}")

    def run(self, states: np.ndarray, steps: int, out: np.ndarray) -> None:
        """Advance ``states`` (n, 7), in place, by ``steps``; states after each step to ``out``."""
        lib = self.library
        self._states("states", states)
        self._states("out", out, steps)
        self._check("cpf_fleet_run", lib.lib.cpf_fleet_run(
            ctypes.byref(self.fleet), self.dt, steps, _ptr(states, lib.State), self.work,
            _ptr(out, lib.State)))

    def outputs(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Controls (count, n, 3) and diagnostics (count, n, 5) at fleet states (count, n, 7)."""
        lib = self.library
        states = np.ascontiguousarray(states, dtype=lib.dtype)
        count = states.shape[0]
        self._states("states", states, count)
        control = np.zeros((count, self.n, len(CONTROL_NAMES)), dtype=lib.dtype)
        diag = np.zeros((count, self.n, len(DIAGNOSTIC_NAMES)), dtype=lib.dtype)
        self._check("cpf_fleet_outputs", lib.lib.cpf_fleet_outputs(
            ctypes.byref(self.fleet), count, _ptr(states, lib.State), self.work,
            _ptr(control, lib.Control), _ptr(diag, lib.Diagnostics)))
        return control, diag

    def lyapunov(self, states: np.ndarray) -> np.ndarray:
        """V (5) and V2 (count, n, 2) at fleet states (count, n, 7), by ``cpf_fleet_lyapunov``."""
        lib = self.library
        states = np.ascontiguousarray(states, dtype=lib.dtype)
        count = states.shape[0]
        self._states("states", states, count)
        values = np.zeros((count, self.n, len(LYAPUNOV_NAMES)), dtype=lib.dtype)
        self._check("cpf_fleet_lyapunov", lib.lib.cpf_fleet_lyapunov(
            ctypes.byref(self.fleet), count, _ptr(states, lib.State), self.work,
            values.ctypes.data_as(ctypes.POINTER(lib.real))))
        return values


def _ptr(array: np.ndarray, struct: Any) -> Any:
    if not array.flags.c_contiguous or not array.flags.writeable:
        raise CodegenError("ctypes buffers must be C-contiguous and writeable")
    return array.ctypes.data_as(ctypes.POINTER(struct))


def load_library(path: str | Path, precision: str = "double", family: PathFamily = ARC
                 ) -> CLibrary:
    """Load a library built by :func:`~cpfkit.codegen.build.build_library`.

    Parameters
    ----------
    path : path
        The shared object.
    precision : {"double", "float"}
        The precision it was built with.
    family : ArcFamily or CurveFamily, optional
        The path family it was built for (the fields of ``cpf_path``).

    Returns
    -------
    CLibrary
    """
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    dtype = np.dtype(np.float32 if precision == "float" else np.float64)
    state = _struct("cpf_state", STATE_NAMES, real)
    path_t = _struct("cpf_path", family.names, real)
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
    lib.cpf_lyapunov.argtypes = [p(state), p(path_t), p(gains), p(leader), real, p(real)]
    lib.cpf_fleet_lyapunov.argtypes = [p(fleet), ctypes.c_long, p(state), p(work), p(real)]
    lib.cpf_xi.argtypes = [p(state), p(path_t)]
    lib.cpf_xi.restype = real
    lib.cpf_laplacian_row.argtypes = [real, p(real), ctypes.c_int]
    lib.cpf_laplacian_row.restype = real
    lib.cpf_fleet_check.argtypes = [p(fleet)]
    lib.cpf_fleet_step.argtypes = [p(fleet), real, p(state), p(work)]
    lib.cpf_fleet_run.argtypes = [p(fleet), real, ctypes.c_long, p(state), p(work), p(state)]
    lib.cpf_fleet_outputs.argtypes = [p(fleet), ctypes.c_long, p(state), p(work), p(control),
                                      p(diag)]
    for name in ("cpf_controller", "cpf_rhs", "cpf_rk4_step", "cpf_lyapunov", "cpf_fleet_check",
                 "cpf_fleet_step", "cpf_fleet_run", "cpf_fleet_outputs", "cpf_fleet_lyapunov"):
        getattr(lib, name).restype = ctypes.c_int
    return CLibrary(path=Path(path), precision=precision, lib=lib, real=real, dtype=dtype,
                    State=state, Path=path_t, Gains=gains, Leader=leader, Control=control,
                    Diagnostics=diag, Work=work, Fleet=fleet)
