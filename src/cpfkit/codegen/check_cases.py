"""The fixed inputs at which the firmware checks its controller, and their double references.

:func:`check_cases` draws :data:`CHECK_COUNT` controller inputs (seeded, so the
generated files are byte-identical) and evaluates the CasADi controller Function
of the package's law at them in double: the references that the firmware's
harness embeds as constant arrays and compares its own results with.

The inputs are those of a robot on a line or circle (:data:`RANGES`), and they
include the edges of the law:

- ``y_e = 0`` exactly (sigma(0) = 0, and with psi = 0 also psi_e = sigma = 0);
- ``psi_e = sigma``, where the law's (psi_e - sigma) quotient is 0/0 and takes its
  limit (exact in a double package; in a float one, psi is sigma rounded to float);
- ``|y_e|`` from 1e3 to 1e6 m (the largest position, ``limits.MAX_LENGTH``), where
  sigma saturates, on the heading-0 line, whose frame float computes exactly;
- ``|y_e|`` from 1e2 to 1e3 m off lines of any heading. Farther out the float error of
  s_dot grows with |y_e| (x - p_x is rounded to about 6e-8 of |y_e|, and the frame's
  rotation does not cancel it): about 2e-4 up to 1e3 m, 1.2e-3 up to 1e4 m, 2e-2 up to
  1e5 m and 0.18 up to 1e6 m relative to max(|s_dot|, 1), measured on random lines, which
  is why the float bound is checked only to 1e3 m there. On a circle the heading of the
  target, h0 + kappa s, adds its own rounding, times |y_e| (2.6e-3 at 537 m from a circle
  of radius 0.57 m with |kappa s| = 25), so far rows are drawn on lines;
- ``psi_e = +-pi``, the ends of the wrap to (-pi, pi]: the number of the package's
  precision nearest to pi from inside. Exactly at the wrap the law jumps (psi_e = pi
  and -pi are the same heading), and a float pi (3.14159274 > pi) is wrapped by the
  double reference and not by the float code: N then differs by the jump, about 9
  times its size, which is the wrap's discontinuity, not an error of the arithmetic;
- ``v = 0`` (sign(0) = 0) and ``k2 = 1``, the edge of its range.

In a float package every input is first rounded to float, so the references are
the double results at exactly the inputs the firmware sees, and the error
measured is that of the float arithmetic alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cpfkit.errors import CodegenError
from cpfkit.limits import MAX_LENGTH
from cpfkit.symbolic.control_law import PathFollowingLaw, law_options
from cpfkit.symbolic.functions import controller_function, evaluate
from cpfkit.symbolic.path_family import ARC, PathFamily
from cpfkit.symbolic.robot import CONTROL_NAMES, robot_functions

__all__ = ["BOUNDS", "CHECK_COUNT", "KINDS", "RANGES", "CheckCases", "check_cases"]

#: Bound on each output's error ``|c - ref| / max(|ref|, 1)`` by precision: the float
#: bound of ``tests/test_codegen_compiled.py`` (measured there at most 3.1e-4 on
#: 4,000 random inputs) and the double one (C against CasADi, both double).
BOUNDS = {"float": 1e-3, "double": 1e-12}
CHECK_COUNT = 1200
_SEED = 14
#: Uniform ranges of the random inputs (SI units: m, rad, m/s, rad/s; gains as in
#: ``Gains``); circles have radius in ``radius`` and either direction, lines R = 1.
RANGES = {"x, y": (-10.0, 10.0), "psi": (-10.0, 10.0), "v": (-2.0, 2.0), "r": (-3.0, 3.0),
          "s": (-20.0, 20.0), "x0, y0": (-5.0, 5.0), "h0": (-math.pi, math.pi),
          "radius": (0.5, 10.0), "k1, k3, k4, a, b": (0.1, 5.0), "k2": (0.05, 1.0),
          "eps0": (0.05, 2.0), "v_L, v_L_dot": (-1.0, 1.0), "lxi": (-5.0, 5.0)}
#: The kinds of input, in the order of :attr:`CheckCases.kind`.
KINDS = ("random", "y_e = 0", "psi_e = sigma", "large |y_e|", "large |y_e|, psi_e = sigma",
         "psi_e = +-pi, inside", "|y_e| to 1e3 m, line of any heading")
_LARGE = (3.0, math.log10(MAX_LENGTH))
#: Decades of |y_e| of the rows off paths of any heading (see the module).
_FAR = (2.0, 3.0)


@dataclass(frozen=True)
class CheckCases:
    """Controller inputs, one per row, and the double controller outputs at them.

    Attributes
    ----------
    state, path, gains, leader : numpy.ndarray
        (count, 7), (count, 5), (count, 7), (count, 2): the inputs of ``cpf_controller``.
    lxi : numpy.ndarray
        (count,): (L xi)_i.
    reference : numpy.ndarray
        (count, 3): F, N, s_dot of the CasADi controller in double at these inputs.
    kind : numpy.ndarray
        (count,) indices into :data:`KINDS`.
    precision : str
        ``"float"`` (inputs rounded to float) or ``"double"``.
    """

    state: np.ndarray
    path: np.ndarray
    gains: np.ndarray
    leader: np.ndarray
    lxi: np.ndarray
    reference: np.ndarray
    kind: np.ndarray
    precision: str

    @property
    def count(self) -> int:
        """Number of inputs."""
        return int(self.lxi.size)

    @property
    def bound(self) -> float:
        """The error bound of the package's precision (:data:`BOUNDS`)."""
        return BOUNDS[self.precision]


def _draw(rng: np.random.Generator, count: int, law: PathFollowingLaw) -> dict[str, np.ndarray]:
    def u(key: str, size: int | tuple[int, ...] = count) -> np.ndarray:
        lo, hi = RANGES[key]
        return rng.uniform(lo, hi, size)

    state = np.column_stack([u("x, y", (count, 2)), u("psi"), u("v"), u("r"), u("s")])
    state = np.column_stack([state, state[:, 5]])  # tau = s on lines and circles
    radius = u("radius")
    kind = rng.integers(0, 3, count)  # line, counter-clockwise circle, clockwise circle
    kappa = np.where(kind == 0, 0.0, np.where(kind == 1, 1.0, -1.0) / radius)
    path = np.column_stack([u("x0, y0", (count, 2)), u("h0"), kappa,
                            np.where(kind == 0, 1.0, radius)])
    delta = law_options(law)["delta"]
    eps0 = u("eps0") if delta is None else rng.uniform(max(0.05, 2 * delta),
                                                       max(2.0, 4 * delta), count)
    g = u("k1, k3, k4, a, b", (count, 5))
    gains = np.column_stack([g[:, 0], u("k2"), g[:, 1], g[:, 2], eps0, g[:, 3], g[:, 4]])
    gains[::7, 1] = 1.0
    state[::11, 3] = 0.0
    return {"state": state, "path": path, "gains": gains,
            "leader": u("v_L, v_L_dot", (count, 2)), "lxi": u("lxi")}


def _edges(rng: np.random.Generator, inputs: dict[str, np.ndarray], rows: slice,
           law: PathFollowingLaw, rounded: Callable[[np.ndarray], np.ndarray],
           below_pi: float) -> np.ndarray:
    """Give the rows the edge kinds 1.. in turn; returns their kinds. Kinds 1-5 lie on the
    line y = y0 with heading 0 (so y_e = y - y0 and psi_e = psi exactly); kind 6 on a line
    of its own heading, the robot at y_e along the normal of its target point."""
    state, path, gains = inputs["state"], inputs["path"], inputs["gains"]
    m = rows.stop - rows.start
    kinds = 1 + np.arange(m) % (len(KINDS) - 1)
    far = np.flatnonzero(kinds == 6) + rows.start
    path[far, 3:] = (0.0, 1.0)  # lines, of the heading h0 they drew
    heading = path[far, 2]
    px = path[far, 0] + state[far, 5] * np.cos(heading)
    py = path[far, 1] + state[far, 5] * np.sin(heading)
    offset = rng.choice([-1.0, 1.0], far.size) * 10.0 ** rng.uniform(*_FAR, far.size)
    state[far, 0] = px - offset * np.sin(heading)
    state[far, 1] = py + offset * np.cos(heading)
    on_line = np.flatnonzero(kinds != 6) + rows.start
    path[on_line, 2:] = (0.0, 0.0, 1.0)
    sign = rng.choice([-1.0, 1.0], m)
    y_e = np.select([kinds == 1, (kinds == 3) | (kinds == 4)],
                    [0.0, sign * 10.0 ** rng.uniform(*_LARGE, m)], rng.uniform(-3, 3, m))
    state[rows, 1] = np.where(kinds == 6, state[rows, 1], rounded(path[rows, 1] + y_e))
    y_e = state[rows, 1] - path[rows, 1]  # what the frame errors compute, in double
    sigma = evaluate(controller_function(law), x=state[rows, 0], y=state[rows, 1], psi=0.0,
                     v=state[rows, 3], r=0.0, s=state[rows, 5], x0=path[rows, 0],
                     y0=path[rows, 1], h0=0.0, kappa=0.0, F=0.0, k1=gains[rows, 0],
                     k2=gains[rows, 1], k3=gains[rows, 2], k4=gains[rows, 3],
                     eps0=gains[rows, 4])["sigma"]
    psi = np.select([kinds == 1, (kinds == 2) | (kinds == 4), kinds == 5],
                    [np.where(np.arange(m) % 2 == 0, 0.0, state[rows, 2]), sigma,
                     sign * below_pi], state[rows, 2])
    state[rows, 2] = psi
    return kinds


def check_cases(law: PathFollowingLaw | None = None, precision: str = "float",
                family: PathFamily = ARC, count: int = CHECK_COUNT) -> CheckCases:
    """The firmware's check inputs and their double references.

    Parameters
    ----------
    law : PathFollowingLaw, optional
        The law baked into the package (default: the paper's).
    precision : {"float", "double"}
        The package's arithmetic; float rounds every input to float first.
    family : PathFamily
        The paths' family; only lines and circles (:data:`~cpfkit.symbolic.path_family.ARC`).
    count : int
        Number of inputs; half are random, half are the edges.

    Returns
    -------
    CheckCases
        The same for the same arguments, bit for bit.

    Raises
    ------
    CodegenError
        For curve paths, an unknown precision, ``count < 10``, or a non-finite reference.
    """
    law = law if law is not None else PathFollowingLaw()
    if family is not ARC:
        raise CodegenError("the firmware's check inputs are drawn for lines and circles: "
                           "a package of curve paths has no board harness yet")
    if precision not in BOUNDS:
        raise CodegenError(f"precision must be one of {sorted(BOUNDS)}, got {precision!r}")
    if count < 10:
        raise CodegenError(f"count must be >= 10, got {count}")

    def rounded(values: np.ndarray) -> np.ndarray:
        if precision == "double":
            return values
        with np.errstate(over="raise"):
            return np.asarray(values, dtype=np.float32).astype(np.float64)

    rng = np.random.default_rng(_SEED)
    inputs = {k: rounded(v) for k, v in _draw(rng, count, law).items()}
    kind = np.zeros(count, dtype=np.int64)
    edges = slice(count // 2, count)
    below_pi = (float(np.nextafter(np.float32(math.pi), np.float32(0)))
                if precision == "float" else math.pi)
    kind[edges] = _edges(rng, inputs, edges, law, rounded, below_pi)
    inputs = {k: rounded(v) for k, v in inputs.items()}
    controller = robot_functions(law, family=family)["controller"].map(count)
    control, _ = controller(*(inputs[k].T for k in ("state", "path", "gains", "leader")),
                            inputs["lxi"][None])
    reference = np.asarray(control).T.copy()
    if reference.shape != (count, len(CONTROL_NAMES)) or not np.all(np.isfinite(reference)):
        raise CodegenError("a reference output of the check inputs is not finite")
    return CheckCases(reference=reference, kind=kind, precision=precision, **inputs)
