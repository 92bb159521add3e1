"""Batched fleet kernels: W replicas of one fleet in the lanes of the vector units.

:func:`batch_sources` translates the CasADi code of xi, the closed loop (``rhs``),
the controller and the Lyapunov functions (:mod:`cpfkit.codegen.vector`), hoists out of
the last three what a robot's path, gains and leader alone give, interleaves the closed
loops of two and of three robots and a robot's controller and Lyapunov functions, and
adds the kernel and its dispatcher (``cpf_batch_kernel.c``, ``cpf_batch.c``,
``cpf_batch.h`` from the templates).
:func:`build_batch_library` compiles the kernel once per instruction set:

* ``generic``: GCC vector extensions with libm per lane, W = 4, on every machine
  (ARM included), with the same arithmetic as the scalar ``cpf_fleet_step``;
* ``avx2`` (W = 4) and ``avx512`` (W = 8): x86-64 with glibc's vector maths library
  libmvec for sin, cos and atan2 (glibc on x86-64 only; elsewhere these two are
  not built, and SLEEF would be the portable library to add).

The kernel in use is picked at run time from what the CPU supports
(:meth:`BatchLibrary.kernels`). Floating-point contraction is off in every
translation unit (``-ffp-contract=off``): a fused multiply-add would differ from
the scalar code more than libmvec does.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from cpfkit.codegen.build import OUTPUT, _compiler, cached_build
from cpfkit.codegen.package import library_sources
from cpfkit.codegen.vector import (
    VectorCodegenError,
    function_text,
    hoisted,
    interleaved_function,
    translate,
    worker_body,
)
from cpfkit.errors import CodegenError
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.path_family import ARC, ARC_PATH_NAMES, CURVE_PATH_NAMES, PathFamily
from cpfkit.symbolic.robot import STATE_NAMES

__all__ = ["FIXED_INPUTS", "FIXED_SLOT", "KERNELS", "WIDTHS", "BatchLibrary", "PreparedBatch",
           "VectorCodegenError", "batch_sources", "build_batch_library", "load_batch_library",
           "x86_vector_kernels"]

#: The kernels, in the order of their C ids (CPF_BATCH_GENERIC, _AVX2, _AVX512).
KERNELS = ("generic", "avx2", "avx512")
#: Lanes of each kernel.
WIDTHS = {"generic": 4, "avx2": 4, "avx512": 8}
#: Compiler flags of every translation unit of the batch library.
BATCH_FLAGS = ("-std=gnu99", "-O2", "-fPIC", "-fno-semantic-interposition",
               "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-Wno-psabi")
#: The instruction-set flags of each kernel's translation unit.
ISA_FLAGS = {"generic": (), "avx2": ("-mavx2",), "avx512": ("-mavx512f", "-mavx512dq")}
_TEMPLATES = ("cpf_batch.h", "cpf_batch.c", "cpf_batch_kernel.c")
#: The inputs of the robot Functions that stay the same through a run: path, gains,
#: leader (:mod:`cpfkit.symbolic.robot`); what depends on them alone is hoisted, and the
#: kernel passes the hoisted values as the input FIXED_SLOT (``arg[5]``).
FIXED_INPUTS = (1, 2, 3)
FIXED_SLOT = 5
NX = len(STATE_NAMES)


def _template(name: str) -> str:
    return resources.files("cpfkit.codegen").joinpath("templates").joinpath(name).read_text(
        "utf-8")


def x86_vector_kernels() -> bool:
    """Whether the AVX2 and AVX-512 kernels can be built here: x86-64 with libmvec."""
    return platform.machine().lower() in ("x86_64", "amd64") and \
        ctypes.util.find_library("mvec") is not None


def batch_sources(law: PathFollowingLaw | None = None, family: PathFamily = ARC,
                  x86: bool | None = None) -> dict[str, str]:
    """The files of the batch library: the vector translation and the kernel templates.

    Raises
    ------
    VectorCodegenError
        If the law's or the family's code has a statement with no vector form (a
        curve family's baked-in curves, called through another CasADi function).
    """
    code = library_sources("double", law, family).files["cpf_gen.c"]
    np_fields = len(ARC_PATH_NAMES if family is ARC else CURVE_PATH_NAMES)
    bodies = {name: translate(worker_body(code, f"cpf_gen_{name}"), f"cpfv_{name}")
              for name in ("xi", "rhs", "controller", "lyapunov")}
    gen = [function_text(bodies["xi"], "cpfv_xi")]
    counts = {}
    for name in ("rhs", "controller", "lyapunov"):
        # what a robot's path, gains and leader give, once per call; the rest reads it
        # from arg[FIXED_SLOT] (cpf_batch_kernel.c)
        pre, bodies[name], counts[name] = hoisted(bodies[name], FIXED_INPUTS, FIXED_SLOT)
        gen += [function_text(pre, f"cpfv_{name}_fixed"),
                function_text(bodies[name], f"cpfv_{name}")]
    # the closed loops of two and three robots of one stage, and a robot's controller
    # and Lyapunov functions, interleaved
    gen += [interleaved_function([bodies["rhs"]] * m, f"cpfv_rhs_x{m}") for m in (2, 3)]
    gen.append(interleaved_function([bodies["controller"], bodies["lyapunov"]],
                                    "cpfv_controller_lyapunov"))
    fixed = "".join(f"#define CPFV_{name.upper()}_FIXED {count}\n"
                    for name, count in counts.items())
    use_x86 = x86_vector_kernels() if x86 is None else x86
    config = (f"/* Generated by cpfkit: the sizes of the batch kernels. */\n"
              f"#ifndef CPF_BATCH_CONFIG_H\n#define CPF_BATCH_CONFIG_H\n"
              f"#define CPF_BATCH_NX {NX}\n#define CPF_BATCH_NP {np_fields}\n"
              f"#define CPF_BATCH_X86 {1 if use_x86 else 0}\n#endif\n")
    banner = ("/* Generated by cpfkit from CasADi's code of xi, the closed loop, the controller"
              " and\n * the Lyapunov functions (cpf_gen_xi, _rhs, _controller, _lyapunov), "
              "statement by\n * statement; see cpfkit.codegen.vector. */\n")
    return {"cpf_batch_config.h": config,
            "cpf_batch_gen.h": banner + fixed + "\n" + "\n\n".join(gen) + "\n",
            **{name: _template(name) for name in _TEMPLATES}}


def build_batch_library(law: PathFollowingLaw | None = None, family: PathFamily = ARC, *,
                        cache: str | Path | None = None, extra_flags: Sequence[str] = ()
                        ) -> Path:
    """Compile the batch library (cached like :func:`~cpfkit.codegen.build.build_library`)."""
    law = law if law is not None else PathFollowingLaw()
    x86 = x86_vector_kernels()
    files = batch_sources(law, family, x86)
    cc = _compiler()
    flags = [*BATCH_FLAGS, *extra_flags]
    kernels = KERNELS if x86 else KERNELS[:1]
    commands = [[cc, *flags, *ISA_FLAGS[k], f"-DCPFV_ISA={KERNELS.index(k)}", "-c",
                 "cpf_batch_kernel.c", "-o", f"kernel_{k}.o"] for k in kernels]
    commands.append([cc, *flags, "-c", "cpf_batch.c", "-o", "dispatch.o"])
    commands.append([cc, *flags, "-shared", "-o", OUTPUT, "dispatch.o",
                     *(f"kernel_{k}.o" for k in kernels), *(["-lmvec"] if x86 else []),
                     "-lm"])
    return cached_build(f"libcpfbatch-{law.sigma_kind}-{family.kind}", files, commands, cache)


class _Fleet(ctypes.Structure):
    _fields_ = [("n", ctypes.c_int), ("paths", ctypes.POINTER(ctypes.c_double)),
                ("gains", ctypes.POINTER(ctypes.c_double)),
                ("leader", ctypes.POINTER(ctypes.c_double)),
                ("nbr_start", ctypes.POINTER(ctypes.c_int)),
                ("nbr", ctypes.POINTER(ctypes.c_int)),
                ("mask", ctypes.POINTER(ctypes.c_double))]


def _ptr(array: np.ndarray, kind: Any = ctypes.c_double) -> Any:
    return array.ctypes.data_as(ctypes.POINTER(kind))


def _require(name: str, array: np.ndarray, shape: tuple[int, ...], dtype: Any,
             output: bool = True) -> None:
    """``array`` as the C code reads (or, an ``output``, writes) it: this shape and dtype,
    C-contiguous (and writable)."""
    if (array.shape != shape or array.dtype != dtype or not array.flags.c_contiguous
            or (output and not array.flags.writeable)):
        raise CodegenError(f"{name} must be a{' writable' if output else ''} C-contiguous "
                           f"{np.dtype(dtype)} array of shape {shape}, got {array.dtype} "
                           f"{array.shape}")


def _lanes(values: np.ndarray, width: int) -> np.ndarray:
    """``values`` (lanes, ...) as ``(..., width)`` contiguous: lane last, padded by lane 0."""
    lanes = values.shape[0]
    if lanes < width:  # padding lanes copy lane 0: valid numbers, never read back
        values = np.concatenate([values, np.repeat(values[:1], width - lanes, axis=0)])
    return np.ascontiguousarray(np.moveaxis(values, 0, -1), dtype=np.float64)


@dataclass(frozen=True)
class PreparedBatch:
    """Replicas packed for the C kernel (:meth:`BatchLibrary.prepare`): keep it alive while
    it is used, since ``fleet`` points into ``keep``."""

    kernel: int
    width: int
    lanes: int
    n: int
    dt: float
    fleet: Any
    keep: list[Any]

    @property
    def edges(self) -> np.ndarray:
        """(nnz, 2) 0-based edges ``(i, j)`` of the union of the replicas' graphs."""
        start, nbr = self.keep[3], self.keep[4]
        rows = np.repeat(np.arange(self.n), np.diff(start))
        return np.column_stack([rows, nbr[:rows.size]]).astype(np.intp)

    @property
    def mask(self) -> np.ndarray:
        """(nnz, W): 1 where a replica has the edge (a padding lane copies lane 0)."""
        return self.keep[5][:self.edges.shape[0]]


@dataclass(frozen=True)
class BatchLibrary:
    """The loaded batch library (see :func:`load_batch_library`)."""

    path: Path
    lib: Any

    def supported(self, kernel: str) -> bool:
        """Whether this CPU runs ``kernel``."""
        return bool(self.lib.cpf_batch_supported(KERNELS.index(kernel)))

    def kernels(self) -> tuple[str, ...]:
        """The kernels this CPU runs, the widest last."""
        return tuple(k for k in KERNELS if self.supported(k))

    def best(self) -> str:
        """The kernel ``auto`` picks: AVX-512, else AVX2, else the generic one."""
        return self.kernels()[-1]

    def _kernel(self, kernel: str) -> int:
        if kernel not in KERNELS:
            raise CodegenError(f"kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
        if not self.supported(kernel):
            raise CodegenError(f"kernel {kernel!r} is not supported by this CPU (it runs "
                               f"{', '.join(self.kernels())})")
        return KERNELS.index(kernel)

    def _pack(self, kernel: str, fleets: Sequence[FleetData]) -> tuple[Any, list[Any]]:
        """The ``cpf_batch_fleet`` of up to W replicas, and the arrays it points into."""
        width = WIDTHS[kernel]
        lanes = len(fleets)
        if not 1 <= lanes <= width:
            raise CodegenError(f"a {kernel} batch holds 1 to {width} replicas, got {lanes}")
        n = fleets[0].n
        if any(f.n != n for f in fleets):
            raise CodegenError("the replicas of a batch must have the same number of robots")
        edges = sorted({(i, j) for f in fleets for i, j in _edges(f)})
        start = np.zeros(n + 1, dtype=np.intc)
        for i, _j in edges:
            start[i + 1] += 1
        start = np.cumsum(start).astype(np.intc)
        nbr = np.array([j for _i, j in edges] or [0], dtype=np.intc)
        have = [set(_edges(f)) for f in fleets]
        mask = np.array([[1.0 if e in own else 0.0 for e in edges] for own in have]
                        ).reshape(lanes, len(edges))
        paths = _lanes(np.stack([np.asarray(f.paths, dtype=float) for f in fleets]), width)
        gains = _lanes(np.stack([np.asarray(f.gains, dtype=float) for f in fleets]), width)
        leader = _lanes(np.stack([np.asarray(f.leader, dtype=float) for f in fleets]), width)
        masks = _lanes(mask if len(edges) else np.zeros((lanes, 1)), width)
        fleet = _Fleet(n, _ptr(paths), _ptr(gains), _ptr(leader), _ptr(start, ctypes.c_int),
                       _ptr(nbr, ctypes.c_int), _ptr(masks))
        return fleet, [paths, gains, leader, start, nbr, masks]

    def prepare(self, kernel: str, fleets: Sequence[FleetData]) -> PreparedBatch:
        """The replicas ``fleets`` packed once for many :meth:`run_into` and
        :meth:`outputs_into` calls (a campaign's chunks)."""
        ident = self._kernel(kernel)
        fleet, keep = self._pack(kernel, fleets)
        return PreparedBatch(ident, WIDTHS[kernel], len(fleets), fleets[0].n,
                             float(fleets[0].dt), fleet, keep)

    def run_into(self, prepared: PreparedBatch, steps: int, states: np.ndarray,
                 trajectory: np.ndarray) -> None:
        """Advance ``states`` (n, NX, W), in place, by ``steps``; each step's states into
        ``trajectory`` (steps, n, NX, W). Both C-contiguous float64 (lane last)."""
        rc = self.lib.cpf_batch_run(prepared.kernel, ctypes.byref(prepared.fleet), prepared.dt,
                                    int(steps), _ptr(states), _ptr(trajectory))
        if rc != 0:
            raise CodegenError(f"cpf_batch_run failed with code {rc}")

    def outputs_into(self, prepared: PreparedBatch, states: np.ndarray, control: np.ndarray,
                     diagnostics: np.ndarray, lyapunov: np.ndarray) -> None:
        """Controls (count, n, 3, W), diagnostics (count, n, 5, W) and V, V2 (count, n, 2, W)
        at ``states`` (count, n, NX, W); all C-contiguous float64 (lane last)."""
        rc = self.lib.cpf_batch_outputs(prepared.kernel, ctypes.byref(prepared.fleet),
                                        states.shape[0], _ptr(states), _ptr(control),
                                        _ptr(diagnostics), _ptr(lyapunov))
        if rc != 0:
            raise CodegenError(f"cpf_batch_outputs failed with code {rc}")

    def checked_outputs_into(self, prepared: PreparedBatch, states: np.ndarray,
                             control: np.ndarray, diagnostics: np.ndarray,
                             lyapunov: np.ndarray, tolerance: float, finite: np.ndarray,
                             finite_v: np.ndarray, below: np.ndarray) -> None:
        """:meth:`outputs_into`, and per sample and lane (count, W): whether every state,
        control and diagnostic is ``finite``, whether every V and V2 is (``finite_v``), and
        whether every error (x_e, y_e, psi_e, eta; xi_i - xi_j over the lane's edges) is
        ``below`` ``tolerance`` in absolute value (NaN is not); the flags C-contiguous bool."""
        count, n, width = states.shape[0], prepared.n, prepared.width
        _require("states", states, (count, n, NX, width), np.float64, output=False)
        for name, array, fields in (("control", control, 3), ("diagnostics", diagnostics, 5),
                                    ("lyapunov", lyapunov, 2)):
            _require(name, array, (count, n, fields, width), np.float64)
        for name, array in (("finite", finite), ("finite_v", finite_v), ("below", below)):
            _require(name, array, (count, width), np.bool_)
        rc = self.lib.cpf_batch_outputs_checked(
            prepared.kernel, ctypes.byref(prepared.fleet), states.shape[0], _ptr(states),
            _ptr(control), _ptr(diagnostics), _ptr(lyapunov), float(tolerance),
            *(_ptr(flags, ctypes.c_ubyte) for flags in (finite, finite_v, below)))
        if rc != 0:
            raise CodegenError(f"cpf_batch_outputs_checked failed with code {rc}")

    def judge_steps(self, kernel: str, states: np.ndarray, control: np.ndarray,
                    diagnostics: np.ndarray, lyapunov: np.ndarray, paper: bool, atol: float,
                    rtol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What judges the runs of a batch, per step or sample and lane, over the robots
        (``cpf_batch_judge``), at samples (count, n, fields, W) of ``kernel`` as
        :meth:`outputs_into` gives them (C-contiguous float64).

        Returns
        -------
        rise : ndarray (count - 1, 2, W)
            The largest rise of V and V2 over the judged robots of each step, in units of
            ``atol + rtol |V|`` (``-inf`` with none, ``inf`` for a NaN rise).
        crossings : ndarray (count, W)
            The robots with sign(v) = 0 at sample 0, then those crossing v = 0 per step.
        wraps : ndarray (count - 1, W)
            The robots whose psi_e steps by more than pi.
        peaks : ndarray (count, 2, W)
            The largest finite |F| and |N| of each sample (``-inf`` with none).
        """
        ident = self._kernel(kernel)
        count, n, _, width = states.shape
        if width != WIDTHS[kernel] or count < 1:
            raise CodegenError(f"judge_steps: {kernel} samples must have {WIDTHS[kernel]} "
                               f"lanes and at least one sample, got shape {states.shape}")
        for name, array, fields in (("states", states, NX), ("control", control, 3),
                                    ("diagnostics", diagnostics, 5), ("lyapunov", lyapunov, 2)):
            _require(name, array, (count, n, fields, width), np.float64, output=False)
        rise, wraps = np.empty((count - 1, 2, width)), np.empty((count - 1, width), np.int64)
        crossings, peaks = np.empty((count, width), np.int64), np.empty((count, 2, width))
        rc = self.lib.cpf_batch_judge(ident, count, n, _ptr(states), _ptr(control),
                                      _ptr(diagnostics), _ptr(lyapunov), int(paper),
                                      float(atol), float(rtol), _ptr(rise),
                                      _ptr(crossings, ctypes.c_longlong),
                                      _ptr(wraps, ctypes.c_longlong), _ptr(peaks))
        if rc != 0:
            raise CodegenError(f"cpf_batch_judge failed with code {rc}")
        return rise, crossings, wraps, peaks

    def run(self, kernel: str, fleets: Sequence[FleetData], steps: int,
            trajectory: bool = False, states: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray | None]:
        """Advance up to W replicas ``fleets`` (one fleet, different starts, gains or links).

        Starts from the fleets' initial states, or from ``states`` (lanes, n, NX). Returns
        the final states (lanes, n, NX) and, with ``trajectory``, the states after each
        step (steps, lanes, n, NX). Replicas must share n and dt; their graphs may differ
        (the union is run, masked per lane).
        """
        ident = self._kernel(kernel)
        width = WIDTHS[kernel]
        fleet, keep = self._pack(kernel, fleets)
        n, lanes = fleets[0].n, len(fleets)
        start = (np.stack([np.asarray(f.initial, dtype=float) for f in fleets])
                 if states is None else np.asarray(states, dtype=float))
        packed = _lanes(start, width)
        traj = np.empty((steps, n, NX, width)) if trajectory else None
        rc = self.lib.cpf_batch_run(ident, ctypes.byref(fleet), float(fleets[0].dt),
                                    int(steps), _ptr(packed),
                                    _ptr(traj) if traj is not None else None)
        del keep
        if rc != 0:
            raise CodegenError(f"cpf_batch_run failed with code {rc}")
        final = np.moveaxis(packed, -1, 0)[:lanes]
        return final, None if traj is None else np.moveaxis(traj, -1, 1)[:, :lanes]

    def outputs(self, kernel: str, fleets: Sequence[FleetData], states: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Controls, diagnostics and V, V2 at samples ``states`` (lanes, count, n, NX).

        Returns arrays (lanes, count, n, 3), (lanes, count, n, 5) and (lanes, count, n, 2),
        as ``cpf_fleet_outputs`` and ``cpf_fleet_lyapunov`` give them per replica.
        """
        ident = self._kernel(kernel)
        width = WIDTHS[kernel]
        fleet, keep = self._pack(kernel, fleets)
        lanes, count, n = states.shape[:3]
        packed = _lanes(np.asarray(states, dtype=float), width)  # (count, n, NX, W)
        control = np.empty((count, n, 3, width))
        diagnostics = np.empty((count, n, 5, width))
        lyapunov = np.empty((count, n, 2, width))
        rc = self.lib.cpf_batch_outputs(ident, ctypes.byref(fleet), count, _ptr(packed),
                                        _ptr(control), _ptr(diagnostics), _ptr(lyapunov))
        del keep
        if rc != 0:
            raise CodegenError(f"cpf_batch_outputs failed with code {rc}")
        return tuple(np.moveaxis(a, -1, 0)[:lanes] for a in (control, diagnostics, lyapunov))

    def rhs(self, kernel: str, states: np.ndarray, paths: np.ndarray, gains: np.ndarray,
            leader: np.ndarray, lxi: np.ndarray) -> np.ndarray:
        """The closed-loop rate at M points (arrays with a first axis of M, any M)."""
        ident = self._kernel(kernel)
        width = WIDTHS[kernel]
        m = states.shape[0]
        count = -(-m // width)

        def packed(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a, dtype=float).reshape(m, -1)
            a = np.concatenate([a, np.repeat(a[:1], count * width - m, axis=0)])
            return np.ascontiguousarray(a.reshape(count, width, -1).transpose(0, 2, 1))

        out = np.empty((count, NX, width))
        s, p, g, le, q = (packed(a) for a in (states, paths, gains, leader, lxi))
        rc = self.lib.cpf_batch_rhs(ident, count, _ptr(s), _ptr(p), _ptr(g), _ptr(le),
                                    _ptr(q), _ptr(out))
        if rc != 0:
            raise CodegenError(f"cpf_batch_rhs failed with code {rc}")
        return out.transpose(0, 2, 1).reshape(count * width, NX)[:m]


def _edges(fleet: FleetData) -> list[tuple[int, int]]:
    start, index = fleet.csr()
    return [(i, int(index[e])) for i in range(fleet.n) for e in range(start[i], start[i + 1])]


@lru_cache(maxsize=8)
def load_batch_library(law: PathFollowingLaw | None = None, family: PathFamily = ARC,
                       cache: str | None = None) -> BatchLibrary:
    """Build (or reuse) and load the batch library of ``law`` and ``family``.

    Raises
    ------
    VectorCodegenError
        If the code has a statement with no vector form.
    """
    path = build_batch_library(law, family, cache=cache)
    lib = ctypes.CDLL(str(path))
    lib.cpf_batch_supported.argtypes = [ctypes.c_int]
    lib.cpf_batch_run.argtypes = [ctypes.c_int, ctypes.POINTER(_Fleet), ctypes.c_double,
                                  ctypes.c_long, ctypes.POINTER(ctypes.c_double),
                                  ctypes.POINTER(ctypes.c_double)]
    lib.cpf_batch_rhs.argtypes = [ctypes.c_int, ctypes.c_long,
                                  *[ctypes.POINTER(ctypes.c_double)] * 6]
    lib.cpf_batch_outputs.argtypes = [ctypes.c_int, ctypes.POINTER(_Fleet), ctypes.c_long,
                                      *[ctypes.POINTER(ctypes.c_double)] * 4]
    lib.cpf_batch_outputs_checked.argtypes = [
        ctypes.c_int, ctypes.POINTER(_Fleet), ctypes.c_long,
        *[ctypes.POINTER(ctypes.c_double)] * 4, ctypes.c_double,
        *[ctypes.POINTER(ctypes.c_ubyte)] * 3]
    lib.cpf_batch_judge.argtypes = [
        ctypes.c_int, ctypes.c_long, ctypes.c_int, *[ctypes.POINTER(ctypes.c_double)] * 4,
        ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
        *[ctypes.POINTER(ctypes.c_longlong)] * 2, ctypes.POINTER(ctypes.c_double)]
    return BatchLibrary(path, lib)

