"""The random draws of a Monte Carlo campaign: run k's starts, gains and links from (seed, k).

:func:`draw_run` draws one run from ``numpy.random.default_rng([seed, k])``
alone (:func:`draw_runs` many, each the same), in this fixed order, so that a run's
numbers never depend on which worker, batch or scheduler ran it:

1. for each robot i = 1..n: its abscissa ``s`` (uniform in ``abscissa``), its
   distance ``rho = D sqrt(u)`` and bearing ``theta`` from its path point
   ``p_i(s)`` (uniform over the disc of radius D), its heading (uniform in
   (-pi, pi]), its speed (uniform in ``speed``), the sign of its speed (only
   with ``speed_sign = "both"``) and its yaw rate (uniform in ``yaw_rate``);
2. each gain of ``[montecarlo.gains]``, in the order k1, k2, k3, k4, eps0, a, b
   (uniform in its range; the others keep the scenario's);
3. one uniform number per edge of ``[graph]``, in the graph's edge order: the
   edge is dropped when it is below ``link_drop`` (only when ``link_drop > 0``).

:func:`run_scenario` turns a draw into the :class:`~cpfkit.simulation.scenario.Scenario`
that is simulated, by the campaign and by ``--replay`` alike.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from cpfkit.coordination.gains import CoordinationGains
from cpfkit.graph.digraph import Digraph
from cpfkit.simulation.scenario import ROBOT_STATE_KEYS, Scenario
from cpfkit.symbolic.robot import ROBOT_GAIN_NAMES

__all__ = ["RunDraw", "draw_run", "draw_runs", "run_scenario"]


@dataclass(frozen=True)
class RunDraw:
    """What run ``run`` drew.

    Attributes
    ----------
    run : int
        The run id k (0-based).
    initial : tuple of tuples
        ``(x, y, psi, v, r, s)`` of each robot at t = 0.
    gains : dict
        The drawn gains (only those of ``[montecarlo.gains]``).
    dropped : tuple of (i, j)
        The 1-based edges of ``[graph]`` dropped in this run.
    """

    run: int
    initial: tuple[tuple[float, ...], ...]
    gains: dict[str, float]
    dropped: tuple[tuple[int, int], ...]


def draw_run(scenario: Scenario, seed: int, run: int) -> RunDraw:
    """Draw run ``run`` of a campaign with ``seed`` on ``scenario`` (see the module).

    Examples
    --------
    >>> from cpfkit.simulation.scenario import default_scenario
    >>> a = draw_run(default_scenario(), 7, 3)
    >>> a == draw_run(default_scenario(), 7, 3), a == draw_run(default_scenario(), 7, 4)
    (True, False)
    >>> len(a.initial), a.dropped
    (3, ())
    """
    return draw_runs(scenario, seed, [run])[0]


def draw_runs(scenario: Scenario, seed: int, runs: Iterable[int]) -> list[RunDraw]:
    """:func:`draw_run` for each of ``runs``, with one evaluation of each robot's path for
    all of them (the path points are elementwise, so each run's numbers are those it draws
    alone)."""
    spec = scenario.campaign
    runs = list(runs)
    polar, gains, dropped = [], [], []
    for run in runs:
        rng = np.random.default_rng([seed, run])
        rows = []
        for _robot in scenario.robots:
            s = float(rng.uniform(*spec.abscissa))
            rho = spec.distance * math.sqrt(float(rng.random()))
            theta = 2 * math.pi * float(rng.random())
            psi = math.pi - 2 * math.pi * float(rng.random())  # (-pi, pi]
            v = float(rng.uniform(*spec.speed))
            if spec.speed_sign == "both" and rng.random() < 0.5:
                v = -v
            rows.append((s, rho, theta, psi, v, float(rng.uniform(*spec.yaw_rate))))
        polar.append(rows)
        gains.append({key: float(rng.uniform(*spec.gains[key]))
                      for key in ROBOT_GAIN_NAMES if key in spec.gains})
        lost: tuple[tuple[int, int], ...] = ()
        if spec.link_drop > 0:
            edges = scenario.graph.edge_list()
            u = rng.random(len(edges))
            lost = tuple((int(i), int(j)) for (i, j), x in zip(edges, u, strict=True)
                         if x < spec.link_drop)
        dropped.append(lost)
    points = [robot.path.points(np.array([robot.path.parameter_at(rows[i][0])
                                          for rows in polar]))
              for i, robot in enumerate(scenario.robots)]
    draws = []
    for k, run in enumerate(runs):
        initial = []
        for i, (s, rho, theta, psi, v, r) in enumerate(polar[k]):
            px, py = float(points[i][0][k]), float(points[i][1][k])
            initial.append((px + rho * math.cos(theta), py + rho * math.sin(theta), psi, v, r,
                            s))
        draws.append(RunDraw(run=run, initial=tuple(initial), gains=gains[k],
                             dropped=dropped[k]))
    return draws


def run_scenario(scenario: Scenario, draw: RunDraw) -> Scenario:
    """The scenario of one run: ``scenario`` with the drawn starts, gains and links.

    Examples
    --------
    >>> from cpfkit.simulation.scenario import default_scenario
    >>> base = default_scenario()
    >>> s = run_scenario(base, draw_run(base, 0, 0))
    >>> s.name, s.robots[0].path == base.robots[0].path
    ('built-in paper_section4.toml, run 0', True)
    """
    robots = tuple(replace(robot, **dict(zip(ROBOT_STATE_KEYS, state, strict=True)))
                   for robot, state in zip(scenario.robots, draw.initial, strict=True))
    g = scenario.gains
    path_gains = {k: draw.gains.get(k, getattr(g, k)) for k in ("k1", "k2", "k3", "k4", "eps0")}
    c = scenario.coordination
    coordination = c if not ({"a", "b"} & set(draw.gains)) else CoordinationGains(
        draw.gains.get("a", c.a), draw.gains.get("b", c.b))
    graph = scenario.graph
    if draw.dropped:
        kept = [e for e in graph.edge_list() if e not in set(draw.dropped)]
        graph = Digraph.from_edges(kept, n=scenario.n)
    return replace(scenario, robots=robots, gains=replace(g, **path_gains),
                   coordination=coordination, graph=graph,
                   name=f"{scenario.name}, run {draw.run}")
