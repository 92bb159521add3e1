"""Claim C6: the coordination loop that the simulator runs, linearised at the path, is A_cl (20).

=====  ==========  ==============================================================
id     equation    statement
=====  ==========  ==============================================================
C6     (16), (20)  the Jacobian of the fleet's coordination dynamics as the
                   simulator runs them, at the converged path state and in the
                   coordinates (eta, theta) of (12)-(15), is A_cl (20) as the
                   eigen report builds it
=====  ==========  ==============================================================

C1 compares two renderings of the law (16), (18) written side by side, and C2,
C3 and C5 reason about the ``A_cl`` that :mod:`cpfkit.coordination.closed_loop`
assembles from (20). This claim joins the two ends: it differentiates what is
integrated.

**The code side** (:func:`coordination_jacobian_function`). The fleet rate of
the CasADi simulator (:func:`~cpfkit.symbolic.fleet.casadi_fleet_rate`:
the per-robot ``rhs`` that is also compiled to C, coupled through
``(L xi)_i`` of
:meth:`~cpfkit.symbolic.coordination_law.CoordinationLaw.laplacian_row`), built
with the law of the context, is evaluated on the converged path state: robot i
on its path (``x_e = y_e = psi_e = 0``, ``r = c_c v``, ``tau = s``) at
``s_i = R_i xi_i`` with speed ``v_i = R_i v_L + eta_i``. The coordination
variables are the code's own: ``xi_i`` as the robot sends it (the ``xi``
Function) and ``eta_i`` (8) from the controller's diagnostics. Their rates are
their total time derivatives along the fleet rate (CasADi forward AD, plus
``d eta_i / d v_L`` times ``v_L_dot``), and ``J`` is the Jacobian of those rates
with respect to ``(eta, xi)`` (CasADi AD). The chart is checked too: at the
point, the code's ``(eta, xi)`` are the given ones with Jacobian ``I``, and the
code's path errors and their slopes vanish, so ``J`` is the coordination block
of the Jacobian of the whole fleet on the manifold where path following has
converged (where ``d`` of (11) vanishes).

**The reduction** (12)-(15). With ``F = [1 F1]`` and ``F^-1 = [beta^T; F2]`` of
:mod:`~cpfkit.coordination.decomposition`, the rates depend on ``xi`` only
through ``theta = F2 xi`` when ``J`` vanishes on the consensus direction
``(0, 1)``; then, since ``F1 F2 = I - 1 beta^T``,
``(eta_dot, theta_dot) = S J S^+ (eta, theta)`` with ``S = diag(I, F2)`` and
``S^+ = diag(I, F1)`` (:func:`reduced_jacobian`). The claim holds when
``J (0, 1) = 0`` and ``S J S^+ = A_cl``, with ``A_cl`` from the functions of
:mod:`cpfkit.coordination.closed_loop` that the eigen report calls:
``closed_loop_matrix`` (its dense check) and ``closed_loop_matrix_exact`` (its
exact certificate), looked up when the check runs, so that a replaced builder is
the one checked.

**Exact part.** :data:`EXACT_INSTANCES`: the CasADi graphs of ``J``, the chart
and the path errors at ``eta = 0``, ``xi = 0`` (the coordinated state) are read
back into sympy (:func:`~cpfkit.verification.exact.casadi_to_sympy`) and
compared with the rational ``A_cl`` and the exact decomposition. CasADi folds
``d(s/R)/ds = 1/R`` into a double, so the comparison is exact only where ``1/R_i``
is a double: the radii are powers of two, and the gains and speeds are dyadic
rationals, which doubles hold exactly.

**Sampled part.** The paper's Section IV (L (21), ``R = 2, 3, 4``, ``a = 2``,
``b = 1``, ``v_L = 0.1``), then random digraphs with a globally reachable vertex
(``2 <= n <= 8``, integer weights 1-3), random ``a, b``, radii, lines and
circles of either sense placed at random, ``v_L`` and ``v_L_dot``, each at
:data:`POINTS_PER_GRAPH` random path states (``xi_i`` apart, ``eta_i`` up to half
the target speed). They agree when
``|S J S^+ - A_cl|_F <= TOL (|S|_F |J|_F |S^+|_F + |A_cl|_F)`` and
``|J (0, 1)| <= TOL |J|_F``, with :data:`TOL` ``= 1e-10``, and the chart within
``TOL`` of the state's magnitude.

The fleet code carries no edge weights: ``FleetData.neighbours`` are lists and
``(L xi)_i`` sums over them. A digraph with integer weights is run as the
multigraph that lists ``j`` in ``J_i`` ``w_ij`` times (:func:`fleet_for`); other
weights cannot be run by the fleet code and are not checked here.

The fleet rate is :func:`cpfkit.symbolic.fleet.casadi_fleet_rate`, the one
Function that :func:`cpfkit.simulation.backends.casadi_fleet_rate` integrates.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import casadi as ca
import numpy as np
import sympy as sp

import cpfkit.coordination.closed_loop as closed_loop
import cpfkit.symbolic.fleet as fleet_model
from cpfkit.coordination.decomposition import decomposition, exact_decomposition
from cpfkit.errors import GraphError
from cpfkit.graph.digraph import Digraph
from cpfkit.graph.reachability import has_globally_reachable_vertex
from cpfkit.symbolic.backend import CASADI
from cpfkit.symbolic.control_law import PathFollowingLaw
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.gains import Gains
from cpfkit.symbolic.path import arc_position, arc_tangent_angle
from cpfkit.symbolic.path_family import ARC
from cpfkit.symbolic.robot import DIAGNOSTIC_NAMES, STATE_NAMES, robot_functions
from cpfkit.verification.coordination import PAPER_LAPLACIAN, random_digraph
from cpfkit.verification.exact import casadi_to_sympy
from cpfkit.verification.registry import Outcome, VerifyContext, claim

__all__ = [
    "C6_GRAPHS_PER_10K",
    "EXACT_INSTANCES",
    "JACOBIAN_OUTPUTS",
    "POINTS_PER_GRAPH",
    "TOL",
    "Instance",
    "check_closed_loop_jacobian",
    "coordination_jacobian_function",
    "fleet_for",
    "path_row",
    "reduced_jacobian",
]

#: Relative tolerance of the sampled part (see the module notes).
TOL = 1e-10
#: Random digraphs of the sampled part per 10,000 samples of the context.
C6_GRAPHS_PER_10K = 20
#: Random path states per sampled digraph.
POINTS_PER_GRAPH = 5
#: Outputs of :func:`coordination_jacobian_function`.
JACOBIAN_OUTPUTS = ("J", "coordinates", "coordinate_slopes", "path_errors",
                    "path_error_slopes")

#: A fleet rate builder: ``fleet -> Function X[7 x n] -> X_dot``, as the simulator's.
FleetRate = Callable[[FleetData], ca.Function]


def path_row(kind: str, radius: float, x0: float = 0.0, y0: float | None = None,
             h0: float = 0.0) -> tuple[float, float, float, float, float]:
    """The ``path`` input ``(x0, y0, h0, kappa, R)`` of a line or circle of the fleet.

    Parameters
    ----------
    kind : {"ccw", "cw", "line"}
        Counter-clockwise circle (``kappa = 1/R``), clockwise circle
        (``kappa = -1/R``) or line (``kappa = 0``, ``R = 1``).
    radius : float
        ``R = ds/dxi`` (the radius of a circle; 1 for a line).
    x0, y0, h0 : float, optional
        Start point and start heading. By default ``y0`` puts the start of a
        circle on a circle about the origin (``-R`` counter-clockwise, ``R``
        clockwise, heading east) and a line through ``(0, 0)``.

    Returns
    -------
    tuple of float

    Raises
    ------
    ValueError
        For an unknown kind, or a line with ``R != 1``.

    Examples
    --------
    >>> path_row("ccw", 2.0), path_row("cw", 4.0)[:4], path_row("line", 1.0, y0=3.0)
    ((0.0, -2.0, 0.0, 0.5, 2.0), (0.0, 4.0, 0.0, -0.25), (0.0, 3.0, 0.0, 0.0, 1.0))
    """
    if kind == "line":
        if radius != 1:
            raise ValueError(f"a line has R = ds/dxi = 1, got R = {radius!r}")
        return (float(x0), 0.0 if y0 is None else float(y0), float(h0), 0.0, 1.0)
    if kind not in ("ccw", "cw"):
        raise ValueError(f"kind must be 'ccw', 'cw' or 'line', got {kind!r}")
    sense = 1.0 if kind == "ccw" else -1.0
    start = -sense * radius if y0 is None else y0
    return (float(x0), float(start), float(h0), sense / radius, float(radius))


def fleet_for(graph: Digraph, paths: Sequence[Sequence[float]], a: float, b: float,
              leader: Sequence[float], law: PathFollowingLaw, gains: Gains) -> FleetData:
    """The fleet that the simulator would run for ``graph``, lines and circles and the gains.

    An edge ``[i, j]`` of integer weight ``w`` lists ``j - 1`` in
    ``neighbours[i - 1]`` ``w`` times: the fleet code has no edge weights, and
    ``(L xi)_i`` sums over the list, so this multigraph runs the weighted
    Laplacian.

    Parameters
    ----------
    graph : Digraph
        Communication graph; its weights must be integers.
    paths : sequence of rows ``(x0, y0, h0, kappa, R)``
        One per robot (:func:`path_row`).
    a, b : float
        Coordination gains of (16).
    leader : (v_L, v_L_dot)
        Leader speed and its rate.
    law : PathFollowingLaw
        The law of Proposition 1 that the fleet runs.
    gains : Gains
        ``k1, k2, k3, k4, eps0``.

    Returns
    -------
    FleetData
        With no steps (only its rate is used).

    Raises
    ------
    GraphError
        If a weight is not an integer.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2], [2, 1]], weights=[2, 1])
    >>> fleet_for(g, [path_row("ccw", 1.0)] * 2, 2.0, 1.0, (0.1, 0.0), PathFollowingLaw(),
    ...           Gains()).neighbours
    ((1, 1), (0,))
    """
    neighbours: list[list[int]] = [[] for _ in range(graph.n)]
    for (i, j), w in zip(graph.edge_list(), graph.exact_weight_values(), strict=True):
        if w.denominator != 1:
            raise GraphError(f"graph weight of edge [{i}, {j}] must be an integer to be run by "
                             f"the fleet code (as repeated links), got {w}")
        neighbours[i - 1].extend([j - 1] * int(w))
    g = gains
    return FleetData(paths=[list(p) for p in paths], initial=np.zeros((graph.n, len(STATE_NAMES))),
                     gains=[g.k1, g.k2, g.k3, g.k4, g.eps0, a, b], leader=list(leader),
                     neighbours=neighbours, dt=1.0, steps=0, law=law, family=ARC)


def _simulator_fleet_rate(fleet: FleetData) -> ca.Function:
    # The fleet model the simulator integrates, looked up at each call (a replaced one is
    # the one checked)
    return fleet_model.casadi_fleet_rate(fleet)


def _path_state(fleet: FleetData, eta: Sequence[Any], xi: Sequence[Any]) -> Any:
    """The fleet state ``X[7 x n]`` with every robot on its path at ``(eta_i, xi_i)``."""
    v_L = float(fleet.leader[0])
    columns = []
    for i, row in enumerate(fleet.paths):
        x0, y0, h0, kappa, R = (float(c) for c in row)
        s = R * xi[i]
        x, y = arc_position(s, x0, y0, h0, kappa, CASADI)
        v = R * v_L + eta[i]
        state = {"x": x, "y": y, "psi": arc_tangent_angle(s, h0, kappa), "v": v,
                 "r": kappa * v, "s": s, "tau": s}
        columns.append(ca.vertcat(*(state[name] for name in STATE_NAMES)))
    return ca.horzcat(*columns)


def coordination_jacobian_function(fleet: FleetData, fleet_rate: FleetRate | None = None
                                   ) -> ca.Function:
    """The fleet's coordination dynamics linearised on the converged path state (CasADi AD).

    Parameters
    ----------
    fleet : FleetData
        Lines and circles (the :data:`~cpfkit.symbolic.path_family.ARC` family).
    fleet_rate : callable, optional
        ``fleet -> Function X -> X_dot``; default the simulator's
        :func:`~cpfkit.symbolic.fleet.casadi_fleet_rate`.

    Returns
    -------
    casadi.Function
        Input ``p = (eta_1..eta_n, xi_1..xi_n)``; outputs
        :data:`JACOBIAN_OUTPUTS`: ``J`` (2n x 2n), the Jacobian of the code's
        ``(eta_dot, xi_dot)`` with respect to ``p``; ``coordinates``, the code's
        ``(eta, xi)`` at the path state of ``p`` (equal to ``p``), and their
        Jacobian ``coordinate_slopes`` (``I``); ``path_errors``, the code's
        ``(x_e, y_e, psi_e)`` of each robot there (zero), and their Jacobian
        ``path_error_slopes`` (zero).

    Raises
    ------
    ValueError
        If the fleet's paths are not lines and circles.

    Examples
    --------
    >>> g = Digraph.from_edges([[1, 2]])
    >>> fleet = fleet_for(g, [path_row("ccw", 2.0), path_row("ccw", 4.0)], 2.0, 1.0,
    ...                   (0.5, 0.0), PathFollowingLaw(), Gains())
    >>> J = coordination_jacobian_function(fleet)(p=[0, 0, 0, 0])["J"]
    >>> np.asarray(J).tolist()  # eta_dot = -a eta - b R_1 (xi_1 - xi_2); xi_dot = eta / R
    [[-2.0, 0.0, -2.0, 2.0], [0.0, -2.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.25, 0.0, 0.0]]
    """
    if fleet.family != ARC:
        raise ValueError("coordination_jacobian_function takes lines and circles (the ARC "
                         f"family), got {fleet.family.describe()['kind']!r}")
    rate_of = _simulator_fleet_rate if fleet_rate is None else fleet_rate
    n = fleet.n
    funcs = robot_functions(fleet.law, family=ARC)
    X = ca.SX.sym("X", len(STATE_NAMES), n)
    leader = ca.SX.sym("leader", 2)
    rate = rate_of(fleet)(X)
    gains = ca.DM(fleet.gains)
    eta, xi, errors = [], [], []
    for i in range(n):
        path = ca.DM(fleet.paths[i])
        xi.append(funcs["xi"](X[:, i], path))
        _, diagnostics = funcs["controller"](X[:, i], path, gains, leader, 0)
        named = dict(zip(DIAGNOSTIC_NAMES, ca.vertsplit(diagnostics), strict=True))
        eta.append(named["eta"])
        errors += [named["x_e"], named["y_e"], named["psi_e"]]
    coordinates = ca.vertcat(*eta, *xi)
    leader_rate = ca.vertcat(float(fleet.leader[1]), 0.0)
    rates = (ca.jtimes(coordinates, ca.vec(X), ca.vec(rate))
             + ca.jtimes(coordinates, leader, leader_rate))
    p = ca.SX.sym("p", 2 * n)
    at_path = _path_state(fleet, ca.vertsplit(p)[:n], ca.vertsplit(p)[n:])
    rates, coordinates, path_errors = ca.substitute(
        [rates, coordinates, ca.vertcat(*errors)], [X, leader], [at_path, ca.DM(fleet.leader)])
    outputs = [ca.jacobian(rates, p), coordinates, ca.jacobian(coordinates, p), path_errors,
               ca.jacobian(path_errors, p)]
    return ca.Function("cpf_coordination_jacobian", [p], outputs, ["p"], list(JACOBIAN_OUTPUTS))


def reduced_jacobian(J: Any, F1: Any, F2: Any) -> Any:
    """``S J S^+`` with ``S = diag(I, F2)``, ``S^+ = diag(I, F1)``: ``J`` in ``(eta, theta)`` (15).

    ``J`` is the Jacobian in ``(eta, xi)``; numpy arrays or sympy matrices.

    Examples
    --------
    >>> from cpfkit.coordination.decomposition import decomposition
    >>> d = decomposition(Digraph.from_edges([[1, 2]]))  # R = 2, 4; a = 2, b = 1
    >>> J = np.array([[-2, 0, -2, 2], [0, -2, 0, 0], [0.5, 0, 0, 0], [0, 0.25, 0, 0]])
    >>> (reduced_jacobian(J, d.F1, d.F2) + 0.0).tolist()
    [[-2.0, 0.0, -2.0], [0.0, -2.0, 0.0], [0.5, -0.25, 0.0]]
    """
    n = F1.shape[0]
    top = [J[:n, :n], J[:n, n:] @ F1]
    bottom = [F2 @ J[n:, :n], F2 @ J[n:, n:] @ F1]
    if isinstance(J, np.ndarray):
        return np.block([top, bottom])
    return sp.Matrix.vstack(sp.Matrix.hstack(*top), sp.Matrix.hstack(*bottom))


@dataclass(frozen=True)
class Instance:
    """A fleet of the exact part: graph, paths, gains and leader, in dyadic rationals.

    Attributes
    ----------
    name : str
    graph : Digraph
    kinds : tuple of str
        ``"ccw"``, ``"cw"`` or ``"line"`` per robot (:func:`path_row`).
    radii : tuple of Fraction
        ``R_i``, powers of two (so that doubles hold ``R_i`` and ``1/R_i``).
    a, b : Fraction
    leader : (Fraction, Fraction)
        ``v_L, v_L_dot``.
    """

    name: str
    graph: Digraph
    kinds: tuple[str, ...]
    radii: tuple[Fraction, ...]
    a: Fraction
    b: Fraction
    leader: tuple[Fraction, Fraction]

    def paths(self) -> list[tuple[float, ...]]:
        """The rows of :func:`path_row`, lines through ``(0, i)``."""
        return [path_row(k, float(R), y0=float(i + 1) if k == "line" else None)
                for i, (k, R) in enumerate(zip(self.kinds, self.radii, strict=True))]


def _instance(name: str, graph: Digraph, kinds: Sequence[str], radii: str, a: str, b: str,
              leader: str) -> Instance:
    """An :class:`Instance` from its numbers written as fractions, ``"1/2 2 4"``."""
    v_L, v_L_dot = (Fraction(x) for x in leader.split())
    return Instance(name, graph, tuple(kinds), tuple(Fraction(r) for r in radii.split()),
                    Fraction(a), Fraction(b), (v_L, v_L_dot))


#: The rational fleets of the exact part.
EXACT_INSTANCES = (
    _instance("L (21)", Digraph.from_laplacian([list(r) for r in PAPER_LAPLACIAN]),
              ["ccw"] * 3, "1/2 2 4", "2", "1", "1/8 0"),
    _instance("three SCCs {1, 2} <- {3, 4} <- {5}",
              Digraph.from_edges([[1, 2], [2, 1], [3, 4], [4, 3], [3, 1], [5, 3], [5, 2]]),
              ["ccw", "cw", "ccw", "cw", "ccw"], "1 2 4 1/4 8", "3/2", "5/4", "1/4 1/16"),
    _instance("weights 1-3",
              Digraph.from_edges([[1, 2], [2, 3], [3, 1], [4, 1], [4, 3], [2, 4]],
                                 weights=[2, 1, 3, 2, 1, 1]),
              ["ccw"] * 4, "1/2 1 2 4", "1/2", "3/4", "1/2 0"),
    _instance("parallel lines, chain 3 -> 2 -> 1", Digraph.from_edges([[2, 1], [3, 2]]),
              ["line"] * 3, "1 1 1", "1", "2", "1 -1/8"),
)


def _entries(M: Any) -> list[Any]:
    return [M[i, j] for i in range(M.shape[0]) for j in range(M.shape[1])]


def _exact_outcome(instance: Instance, law: PathFollowingLaw, gains: Gains,
                   exact_builder: Callable[..., sp.Matrix],
                   fleet_rate: FleetRate | None) -> str | None:
    """Why the exact identity fails for ``instance`` (None when it holds)."""
    fleet = fleet_for(instance.graph, instance.paths(), float(instance.a), float(instance.b),
                      [float(x) for x in instance.leader], law, gains)
    n = fleet.n
    f = coordination_jacobian_function(fleet, fleet_rate)
    p = ca.SX.sym("p", 2 * n)
    outputs = f(p=p)
    shapes = [outputs[name].shape for name in JACOBIAN_OUTPUTS]
    flat = [e for name in JACOBIAN_OUTPUTS for e in _entries(outputs[name])]
    values = iter(casadi_to_sympy(flat, {p[k].name(): sp.Integer(0) for k in range(2 * n)}))
    J, coords, slopes, errors, error_slopes = (
        sp.Matrix(r, c, [next(values) for _ in range(r * c)]) for r, c in shapes)
    if coords != sp.zeros(2 * n, 1) or slopes != sp.eye(2 * n):
        return (f"the code's (eta, xi) at the path state of (eta, xi) = 0 are {list(coords)}, "
                f"with Jacobian {slopes.tolist()}, not 0 and I")
    if errors != sp.zeros(3 * n, 1) or error_slopes != sp.zeros(3 * n, 2 * n):
        return f"the code's path errors there are {list(errors)}, not zero (or their slopes)"
    consensus = J[:, n:] * sp.ones(n, 1)
    if consensus != sp.zeros(2 * n, 1):
        return (f"the rates change when every xi_i moves alike: J (0, 1) = {list(consensus)}, "
                "so they do not depend on xi through theta = F2 xi alone")
    d = exact_decomposition(instance.graph)
    reduced = reduced_jacobian(J, d.F1.to_Matrix(), d.F2.to_Matrix())
    A = exact_builder(d, instance.a, instance.b, list(instance.radii))
    gap = reduced - A
    if gap != sp.zeros(*gap.shape):
        r, c = next((i, j) for i in range(gap.rows) for j in range(gap.cols) if gap[i, j] != 0)
        return (f"S J S^+ (the code, in (eta, theta)) differs from A_cl (20): entry ({r + 1}, "
                f"{c + 1}) is {reduced[r, c]}, A_cl has {A[r, c]}")
    return None


def _sampled_fleets(rng: np.random.Generator, count: int, law: PathFollowingLaw, gains: Gains
                    ) -> list[tuple[str, Digraph, FleetData, list[float]]]:
    """The paper's Section IV and ``count`` random fleets: (name, graph, fleet, radii)."""
    paper = Digraph.from_laplacian([list(r) for r in PAPER_LAPLACIAN])
    radii = [2.0, 3.0, 4.0]
    fleets = [("L (21), R = 2, 3, 4", paper,
               fleet_for(paper, [path_row("ccw", r) for r in radii], 2.0, 1.0, (0.1, 0.0),
                         law, gains), radii)]
    while len(fleets) < count + 1:
        g = random_digraph(rng, int(rng.integers(2, 9)), integer=True)
        if not has_globally_reachable_vertex(g):
            continue
        kinds = rng.choice(["ccw", "cw", "line"], g.n)
        R = [1.0 if k == "line" else float(rng.uniform(0.5, 5.0)) for k in kinds]
        x0, y0 = rng.uniform(-5, 5, (2, g.n))
        h0 = rng.uniform(-np.pi, np.pi, g.n)
        paths = [path_row(str(kinds[i]), R[i], x0=float(x0[i]), y0=float(y0[i]), h0=float(h0[i]))
                 for i in range(g.n)]
        leader = (float(rng.uniform(0.05, 2.0)), float(rng.uniform(-1.0, 1.0)))
        fleet = fleet_for(g, paths, float(rng.uniform(0.2, 4.0)), float(rng.uniform(0.2, 4.0)),
                          leader, law, gains)
        fleets.append((repr(g), g, fleet, R))
    return fleets


def _fro(M: np.ndarray) -> float:
    return float(np.linalg.norm(M)) if M.size else 0.0


def check_closed_loop_jacobian(context: VerifyContext,
                               builder: Callable[..., np.ndarray] | None = None,
                               exact_builder: Callable[..., sp.Matrix] | None = None,
                               fleet_rate: FleetRate | None = None) -> Outcome:
    """C6: the simulated coordination loop, linearised at the path, is A_cl (20).

    Parameters
    ----------
    context : VerifyContext
        The law under test (``context.law``), the gains k1..eps0, the number
        of samples (``samples * C6_GRAPHS_PER_10K / 10,000`` random digraphs)
        and the seed.
    builder, exact_builder : callable, optional
        ``A_cl`` in floating point and in rationals; by default
        ``closed_loop_matrix`` and ``closed_loop_matrix_exact`` of
        :mod:`cpfkit.coordination.closed_loop` (those the eigen report calls),
        looked up now.
    fleet_rate : callable, optional
        The fleet rate under test; default the simulator's.

    Returns
    -------
    Outcome
        Failures name their part first (``exact:`` or ``sampled:``).
    """
    builder = closed_loop.closed_loop_matrix if builder is None else builder
    exact_builder = (closed_loop.closed_loop_matrix_exact if exact_builder is None
                     else exact_builder)
    law, gains = context.law, context.gains
    for instance in EXACT_INSTANCES:
        why = _exact_outcome(instance, law, gains, exact_builder, fleet_rate)
        if why is not None:
            return Outcome(False, f"exact: {instance.name}: {why}")
    rng = np.random.default_rng(context.seed + 6)
    count = max(1, context.samples * C6_GRAPHS_PER_10K // 10_000)
    worst = 0.0
    for name, g, fleet, radii in _sampled_fleets(rng, count, law, gains):
        n = g.n
        f = coordination_jacobian_function(fleet, fleet_rate)
        d = decomposition(g)
        a, b = float(fleet.gains[-2]), float(fleet.gains[-1])
        A = builder(d, a, b, radii)
        target = np.array(radii) * float(fleet.leader[0])
        for _ in range(POINTS_PER_GRAPH):
            p = np.concatenate([rng.uniform(-0.5, 0.5, n) * target, rng.uniform(-np.pi, np.pi, n)])
            out = {k: np.asarray(v, dtype=float) for k, v in f(p=p).items()}
            J = out["J"]
            # |X| of the path state is at most |x0|, |y0| plus 2 R; eta and xi are in p.
            scale = 1.0 + 3.0 * float(np.max(np.abs(fleet.paths))) + float(np.max(np.abs(p)))
            chart = max(float(np.max(np.abs(out["coordinates"].ravel() - p))),
                        float(np.max(np.abs(out["coordinate_slopes"] - np.eye(2 * n)))),
                        float(np.max(np.abs(out["path_errors"]))),
                        float(np.max(np.abs(out["path_error_slopes"])))) / scale
            if not chart <= TOL:
                return Outcome(False, f"sampled: {name}: the path state of (eta, xi) is off the "
                                      f"code's chart or path by {chart:.2e} (relative)")
            consensus = _fro(J[:, n:] @ np.ones(n)) / max(_fro(J), 1.0)
            if not consensus <= TOL:
                return Outcome(False, f"sampled: {name}: the rates change when every xi_i moves "
                                      f"alike: |J (0, 1)| = {consensus:.2e} |J|")
            reduced = reduced_jacobian(J, d.F1, d.F2)
            if reduced.shape != A.shape:
                return Outcome(False, f"sampled: {name}: S J S^+ is {reduced.shape}, A_cl (20) "
                                      f"is {A.shape}")
            S, S_plus = np.hypot(n ** 0.5, _fro(d.F2)), np.hypot(n ** 0.5, _fro(d.F1))
            deviation = _fro(reduced - A) / (S * _fro(J) * S_plus + _fro(A))
            if not deviation <= TOL:
                return Outcome(False, f"sampled: {name}, a = {a:.3g}, b = {b:.3g}: S J S^+ (the "
                                      f"code, in (eta, theta)) differs from A_cl (20) by "
                                      f"{deviation:.2e} (relative)")
            worst = max(worst, deviation, consensus, chart)
    names = "; ".join(i.name for i in EXACT_INSTANCES)
    return Outcome(True, f"exact on {len(EXACT_INSTANCES)} rational fleets ({names}): the code's "
                         f"coordination rates at the path, read back from CasADi, depend on xi "
                         f"only through theta = F2 xi and S J S^+ = A_cl (20); sampled: L (21) "
                         f"with R = 2, 3, 4 and {count} random digraphs (2 <= n <= 8, integer "
                         f"weights), {POINTS_PER_GRAPH} path states each, agree to {worst:.1e} "
                         f"(relative, tolerance {TOL:.0e})")


@claim("C6", "(16), (20)", "exact+sampled",
       "the coordination dynamics that the simulator runs (its fleet rate: the per-robot rhs "
       "that is also compiled to C, coupled through (L xi)_i, with the law in use), linearised "
       "by CasADi AD at the converged path state (x_e = y_e = psi_e = 0) in the code's own xi "
       "and eta (8), depend on xi only through theta = F2 xi, and in the coordinates "
       "(eta, theta) of (12)-(15) their Jacobian is A_cl (20) as the eigen report builds it",
       cost=1.0)
def _check_c6(ctx: VerifyContext) -> Outcome:
    return check_closed_loop_jacobian(ctx)
