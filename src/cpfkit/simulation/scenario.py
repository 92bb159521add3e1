"""Scenarios: a fleet, its paths, gains, graph and integration settings, from TOML.

Schema (every key is checked; unknown keys, wrong types and values out of
range raise :class:`~cpfkit.errors.ScenarioError` naming the key)::

    [leader]
    speed = 0.1            # v_L > 0, the rate of xi (rad/s on circles, m/s on lines)

    [gains]                # optional; defaults: Gains() and a = 2, b = 1
    k1 = 1.0               # > 0
    k2 = 0.8               # in (0, 1]
    k3 = 1.0               # > 0
    k4 = 2.0               # > 0
    eps0 = 0.5             # > 0
    a = 2.0                # > 0 (eq. 18)
    b = 1.0                # > 0 (eq. 18)
    sigma = "paper"        # approach angle: "paper" (|y_e|, the default) or "smooth"
    delta = 0.05           # only with sigma = "smooth": 0 < delta < eps0 [m]

    [graph]
    edges = [[1, 2], [2, 3], [3, 1]]   # [i, j]: robot i receives xi_j; labels 1..n

    [paths.eight]          # optional: template curves, by name, that robots copy
    type = "waypoints"     # the quintic spline through the points (C^3)
    points = [[0.0, 0.0], [4.0, 3.0], [8.0, 0.0], [4.0, -3.0]]   # >= 2 (>= 3 closed)
    closed = false         # default false: beyond the ends it goes on along the tangent
    # or type = "bspline", degree = 5 (>= 4), points = [[x, y], ...] (control points;
    #    clamped if open, periodic if closed), or knots = [...] and coefficients = [...]
    # or type = "composite", start = [x, y], heading = h, pieces = [
    #        { type = "line", length = 10.0 },
    #        { type = "transition", length = 2.0, curvature = 0.5 },  # clothoid-like
    #        { type = "arc", radius = 2.0, angle = 2.14 } ]  # angle > 0 turns left

    [[robots]]             # one table per robot, robot i is the i-th table
    path = { type = "circle", center = [0.0, 0.0], radius = 2.0,
             direction = "ccw", start_angle = -1.5707963267948966 }
    # or path = { type = "line", point = [0.0, 0.0], heading = 0.0 }
    # or path = { template = "eight", translate = [0.0, 2.0], scale = 1.0, center = [0, 0] }
    #    (a copy center + scale (q - center) + translate; R = scale), or an inline curve
    #    path = { type = "waypoints", ... } followed by this robot alone (R = 1)
    initial = { x = 0.0, y = -5.0, psi = 0.0, v = 0.2, r = 0.0, s = 0.0 }

    [simulation]
    dt = 0.01              # > 0 [s]
    duration = 200.0       # > 0 [s], a whole number of steps dt

    [montecarlo]           # optional: what `cpfkit montecarlo` draws and how it judges a run
    distance = 10.0        # see cpfkit.simulation.campaign_spec for every key

Bounds (:mod:`cpfkit.limits`; chosen so that the float32 C package neither overflows nor
underflows): gains k1..k4, eps0, a, b, delta in ``GAIN_RANGE`` = [1e-6, 1e6]; positions x, y,
abscissae s, centres and points ``|.| <= MAX_LENGTH`` = 1e6 m; a circle's radius in
``RADIUS_RANGE`` = [1e-6, 1e6] m; psi, heading and start_angle ``|.| <= MAX_ANGLE`` = 1e3 rad;
leader.speed in ``SPEED_RANGE`` = [1e-6, 1e3] and ``|v| <= 1e3``; ``|r| <= MAX_RATE`` = 1e3
rad/s; dt and duration in ``TIME_RANGE`` = [1e-6, 1e8] s; at most ``MAX_VEHICLES`` = 100000
robots; numbers of at most ``MAX_DIGITS`` = 1000 digits with a decimal exponent within
``MAX_DECIMAL_EXPONENT`` = 400; a file of at most ``MAX_INPUT_BYTES`` = 16 MiB of UTF-8.

``direction`` (default ``"ccw"``) and ``start_angle`` (default 0) of a circle,
and ``r``, ``s`` (default 0) of ``initial`` are optional; everything else is
required. On a curve, ``s`` is the arc length from the curve's first point
(the template's, times ``scale``); the curve parameter tau of the start is
found from it. The built-in :func:`default_scenario` reproduces Section IV.

Curves (:mod:`cpfkit.symbolic.curve`) are data only: a file never evaluates an
expression. Robots that copy one template (``template = ...``) keep
C = diag(1/R_i) constant, so Proposition 2 covers their formation; curves that
are not copies of one template are simulated, and every report says that
Proposition 2 does not cover them (:attr:`Scenario.formation`).

``gains.sigma`` selects the law (:attr:`Scenario.law`): ``"paper"`` is
Proposition 1 as printed, whose sigma is only C^1 at ``y_e = 0`` (the torque N
jumps there); ``"smooth"`` replaces ``|y_e|`` by
``rho(y_e) = sqrt(y_e**2 + delta**2) - delta``
(:class:`~cpfkit.symbolic.control_law.SmoothSigmaLaw`), with ``gains.delta``
(default :data:`~cpfkit.symbolic.control_law.DEFAULT_DELTA`). ``gains.delta``
without ``sigma = "smooth"`` is an error.
"""

from __future__ import annotations

import tomllib
from dataclasses import KW_ONLY, dataclass, field, fields, replace
from decimal import Decimal
from importlib import resources
from pathlib import Path
from typing import Any

from cpfkit._input import read_input_text
from cpfkit._validate import exact_number, finite_real, in_range, positive_finite, shorten, shown
from cpfkit.coordination.gains import CoordinationGains
from cpfkit.errors import CpfkitError, ScenarioError
from cpfkit.graph.digraph import Digraph
from cpfkit.limits import (
    GAIN_RANGE,
    MAX_ANGLE,
    MAX_DIGITS,
    MAX_LENGTH,
    MAX_RATE,
    MAX_STEPS,
    MAX_VEHICLES,
    RADIUS_RANGE,
    SPEED_RANGE,
    TIME_RANGE,
)
from cpfkit.simulation.campaign_spec import CampaignSpec
from cpfkit.symbolic.composite import CompositeCurve, Piece
from cpfkit.symbolic.control_law import (
    SIGMA_KINDS,
    PathFollowingLaw,
    law_options,
    path_following_law,
)
from cpfkit.symbolic.curve import Curve, CurvePath
from cpfkit.symbolic.fleet import FleetData
from cpfkit.symbolic.gains import Gains
from cpfkit.symbolic.path import Circle, Line
from cpfkit.symbolic.path_family import (
    FormationCoverage,
    PathFamily,
    formation_coverage,
    path_family,
)
from cpfkit.symbolic.robot import ROBOT_GAIN_NAMES
from cpfkit.symbolic.spline import SplineCurve, waypoint_curve

__all__ = [
    "MAX_STEPS",
    "ROBOT_STATE_KEYS",
    "Robot",
    "Scenario",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
    "parse_scenario_text",
    "scenario_source",
]

#: Relative tolerance of "duration is a whole number of steps": duration / dt is rounded in
#: floating point (0.3 / 0.1 = 2.9999999999999996), far less than this.
STEP_COUNT_RTOL = 1e-9
DEFAULT_SCENARIO = "paper_section4.toml"
#: The initial state a robot is given: its pose, speed, yaw rate and arc length s (the
#: curve parameter tau, the last entry of the state, follows from s).
ROBOT_STATE_KEYS = ("x", "y", "psi", "v", "r", "s")
_STATE_KEYS = ROBOT_STATE_KEYS
_OPTIONAL_STATE = {"r": 0.0, "s": 0.0}
#: Bound on |value| of each initial state in a scenario file, and its name in cpfkit.limits.
_STATE_BOUNDS = {"x": (MAX_LENGTH, "MAX_LENGTH"), "y": (MAX_LENGTH, "MAX_LENGTH"),
                 "psi": (MAX_ANGLE, "MAX_ANGLE"), "v": (SPEED_RANGE[1], "SPEED_RANGE"),
                 "r": (MAX_RATE, "MAX_RATE"), "s": (MAX_LENGTH, "MAX_LENGTH")}
#: Scenario attribute -> its key in scenario files (the name in error messages).
_FIELD_NAMES = {"leader_speed": "leader.speed", "dt": "simulation.dt",
                "duration": "simulation.duration"}


@dataclass(frozen=True)
class Robot:
    """One robot: the path it follows and its state at t = 0.

    Parameters
    ----------
    path : Line, Circle or CurvePath
        The path to follow.
    x, y : float
        Position [m] in the inertial frame.
    psi : float
        Heading [rad] from the x axis.
    v : float
        Speed [m/s] (a speed that reaches 0 is outside Proposition 1).
    r : float, default 0
        Yaw rate [rad/s].
    s : float, default 0
        Abscissa [m] of the virtual target on the path (its arc length).

    Raises
    ------
    ScenarioError
        If ``path`` is not a line, a circle or a curve, or a value is not finite.

    Examples
    --------
    >>> Robot(Circle(radius=2.0), x=0.0, y=-5.0, psi=0.0, v=0.2).initial
    (0.0, -5.0, 0.0, 0.2, 0.0, 0.0, 0.0)
    """

    path: Line | Circle | CurvePath
    _: KW_ONLY
    x: float
    y: float
    psi: float
    v: float
    r: float = 0.0
    s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.path, Line | Circle | CurvePath):
            raise ScenarioError(f"robot.path must be a Line, a Circle or a CurvePath, "
                                f"got {self.path!r}")
        for key in _STATE_KEYS:
            object.__setattr__(self, key, finite_real(f"robot.{key}", getattr(self, key),
                                                      ScenarioError))

    @property
    def initial(self) -> tuple[float, ...]:
        """``(x, y, psi, v, r, s, tau)`` at t = 0, tau the curve parameter at arc length s."""
        return (self.x, self.y, self.psi, self.v, self.r, self.s,
                self.path.parameter_at(self.s))


def _default_coordination() -> CoordinationGains:
    return CoordinationGains(2, 1)


@dataclass(frozen=True)
class Scenario:
    """A validated fleet scenario (see the module docstring for the TOML schema).

    Parameters
    ----------
    robots : sequence of Robot
        Robot i is the i-th entry (labels 1..n).
    graph : Digraph or sequence of [i, j]
        The communication graph on robots 1..n; an edge ``[i, j]`` means
        robot i receives xi_j from robot j.
    leader_speed : float, default 0.1
        v_L > 0, the rate of xi (rad/s on circles, m/s on lines); constant,
        so ``d/dt (R v_L) = 0`` in eq. (9).
    gains : Gains, default Gains()
        Gains of Proposition 1.
    coordination : CoordinationGains, default a = 2, b = 1
        a, b of eq. (18).
    dt, duration : float, default 0.01 and 200
        Step and length [s] of the simulation; ``duration`` is a whole number
        of steps.
    name : str
        Where the scenario came from.
    law : PathFollowingLaw, default PathFollowingLaw()
        The law of Proposition 1 that every backend, the C package, the
        metrics and the claims of ``cpfkit run`` use: the paper's sigma, or
        :class:`~cpfkit.symbolic.control_law.SmoothSigmaLaw` (see
        :meth:`with_law`). Checked against ``gains`` (``0 < delta < eps0``).
    campaign : CampaignSpec, default CampaignSpec()
        What a Monte Carlo campaign on this scenario draws (the ``[montecarlo]``
        table of the file).

    Examples
    --------
    >>> robots = [Robot(Line(point=(0.0, y)), x=-1.0, y=y + 1.0, psi=0.0, v=0.5)
    ...           for y in (0.0, 3.0)]
    >>> s = Scenario(robots, [[1, 2], [2, 1]], leader_speed=0.5, duration=20.0)
    >>> s.n, s.steps, s.coordination.a, s.gains.k2, s.law
    (2, 2000, 2.0, 0.8, PathFollowingLaw())
    >>> s.with_law("smooth").law
    SmoothSigmaLaw(width=0.05)
    """

    robots: tuple[Robot, ...]
    graph: Digraph
    leader_speed: float = 0.1
    gains: Gains = field(default_factory=Gains)
    coordination: CoordinationGains = field(default_factory=_default_coordination)
    dt: float = 0.01
    duration: float = 200.0
    name: str = "scenario"
    law: PathFollowingLaw = field(default_factory=PathFollowingLaw)
    campaign: CampaignSpec = field(default_factory=CampaignSpec)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        for k, robot in enumerate(robots):  # indexed as in scenario files (robots[0] first)
            if not isinstance(robot, Robot):
                raise ScenarioError(f"robots[{k}] must be a Robot, got {robot!r}")
        object.__setattr__(self, "robots", robots)
        if not robots:
            raise ScenarioError("robots must list at least one robot, got none")
        if not isinstance(self.graph, Digraph):
            object.__setattr__(self, "graph", Digraph.from_edges(self.graph, n=len(robots)))
        if not isinstance(self.gains, Gains):
            raise ScenarioError(f"gains must be a Gains, got {self.gains!r}")
        if not isinstance(self.coordination, CoordinationGains):
            raise ScenarioError(f"coordination must be a CoordinationGains, "
                                f"got {self.coordination!r}")
        if not isinstance(self.law, PathFollowingLaw):
            raise ScenarioError(f"law must be a PathFollowingLaw, got {self.law!r}")
        self.law.check_gains(self.gains)
        if not isinstance(self.campaign, CampaignSpec):
            raise ScenarioError(f"campaign must be a CampaignSpec, got {self.campaign!r}")
        drawn_eps0 = self.campaign.gains.get("eps0")
        if drawn_eps0 is not None and self.law.sigma_kind == "smooth":
            delta = law_options(self.law)["delta"]
            if not drawn_eps0[0] > delta:
                raise ScenarioError(f"montecarlo.gains.eps0 must be > gains.delta = {delta:g} "
                                    f"(the smooth sigma needs delta < eps0), got "
                                    f"[{drawn_eps0[0]!r}, {drawn_eps0[1]!r}]")
        for key in ("leader_speed", "dt", "duration"):
            object.__setattr__(self, key, positive_finite(_FIELD_NAMES[key], getattr(self, key),
                                                          ScenarioError))
        dt, duration = self.dt, self.duration
        if self.graph.n != len(self.robots):
            raise ScenarioError(f"graph has {self.graph.n} robots but robots lists "
                                f"{len(self.robots)}")
        steps = duration / dt
        if steps > MAX_STEPS:
            raise ScenarioError(f"simulation.duration / simulation.dt must be <= {MAX_STEPS}, "
                                f"got {steps:.6g}")
        if abs(steps - round(steps)) > STEP_COUNT_RTOL * max(1.0, steps):
            raise ScenarioError(f"simulation.duration must be a whole number of steps "
                                f"simulation.dt, got duration {duration!r} and dt {dt!r}")

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.robots)

    @property
    def steps(self) -> int:
        """Number of integration steps, ``duration / dt``."""
        return round(self.duration / self.dt)

    def with_time(self, dt: float | None = None, duration: float | None = None) -> Scenario:
        """The same scenario with another step and/or duration (validated)."""
        return replace(self, dt=self.dt if dt is None else dt,
                       duration=self.duration if duration is None else duration)

    def with_law(self, sigma: str | None = None, delta: float | None = None) -> Scenario:
        """The same scenario with another approach angle (validated against the gains).

        Parameters
        ----------
        sigma : {"paper", "smooth"}, optional
            Default: the scenario's own.
        delta : float, optional
            Width of the smooth sigma (only with ``sigma = "smooth"``). Default:
            the scenario's, if it already uses the smooth sigma, else
            :data:`~cpfkit.symbolic.control_law.DEFAULT_DELTA`.

        Raises
        ------
        GainsError
            For an unknown ``sigma``, a ``delta`` with the paper's sigma, or a
            ``delta`` outside ``(0, eps0)``.
        """
        if sigma is None and delta is None:
            return self
        current = self.law.sigma_kind
        kind = current if sigma is None else sigma
        if delta is None and kind == "smooth" and current == "smooth":
            delta = law_options(self.law)["delta"]
        return replace(self, law=path_following_law(kind, delta))

    @property
    def family(self) -> PathFamily:
        """The family of the robots' paths (:func:`~cpfkit.symbolic.path_family.path_family`)."""
        return path_family([r.path for r in self.robots])[0]

    @property
    def formation(self) -> FormationCoverage:
        """Whether Proposition 2's constant C = diag(1/R_i) covers the formation over the paths."""
        return formation_coverage([r.path for r in self.robots])

    def neighbours(self) -> tuple[tuple[int, ...], ...]:
        """0-based ``J_i`` of each robot (edge ``[i, j]``: i receives xi_j)."""
        out: list[list[int]] = [[] for _ in range(self.n)]
        for i, j in self.graph.edge_list():
            out[i - 1].append(j - 1)
        return tuple(tuple(row) for row in out)

    def fleet_data(self, v_L_dot: float = 0.0) -> FleetData:
        """The numbers the C package and the simulators use.

        Examples
        --------
        >>> default_scenario().fleet_data().paths[:, 4].tolist()  # R = radii
        [2.0, 3.0, 4.0]
        """
        g = self.gains
        family, paths = path_family([r.path for r in self.robots])
        return FleetData(
            paths=paths, initial=[r.initial for r in self.robots],
            gains=[g.k1, g.k2, g.k3, g.k4, g.eps0, self.coordination.a, self.coordination.b],
            leader=[self.leader_speed, v_L_dot], neighbours=self.neighbours(), dt=self.dt,
            steps=self.steps, law=self.law, family=family)


# ---------------------------------------------------------------------------- parsing
def _table(name: str, value: object, allowed: tuple[str, ...],
           required: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{name or 'scenario'} must be a table, got {shown(value)}")
    prefix = f"{name}." if name else ""
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise ScenarioError(f"{prefix}{shorten(str(unknown[0]))} is not a known key (allowed: "
                            f"{', '.join(allowed)})")
    for key in required:
        if key not in value:
            raise ScenarioError(f"{prefix}{key} is required")
    return value


def _exact(name: str, value: object) -> int | float | Decimal:
    """A number of a scenario file as written (TOML decimals are read as Decimal)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, Decimal)):
        raise ScenarioError(f"{name} must be a number, got {shown(value)}")
    if isinstance(value, Decimal) and not value.is_finite():
        raise ScenarioError(f"{name} must be finite, got "
                            f"{'nan' if value.is_nan() else repr(float(value))}")
    return value


def _number(name: str, value: object) -> float:
    exact = _exact(name, value)
    if isinstance(exact, Decimal):
        exact_number(name, exact, ScenarioError)  # bounds its digits and exponent
        return finite_real(name, float(exact), ScenarioError)
    return finite_real(name, exact, ScenarioError)


def _bounded(name: str, value: object, bounds: tuple[float, float], limit: str) -> float:
    """A number of the file within ``bounds`` (``limit``: its name in :mod:`cpfkit.limits`)."""
    number = _number(name, value)
    if bounds[0] > 0 and not number > 0:
        raise ScenarioError(f"{name} must be > 0, got {shown(value)}")
    return float(in_range(name, number, bounds, f"limits.{limit}", ScenarioError,
                          shown_as=value))


def _magnitude(name: str, value: object, bound: float, limit: str) -> float:
    return _bounded(name, value, (-bound, bound), limit)


def _pair(name: str, value: object) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f"{name} must be a pair [x, y], got {shown(value)}")
    return (_magnitude(f"{name}[0]", value[0], MAX_LENGTH, "MAX_LENGTH"),
            _magnitude(f"{name}[1]", value[1], MAX_LENGTH, "MAX_LENGTH"))


_PATH_TYPES = ("circle", "line", "waypoints", "bspline", "composite")
_CURVE_TYPES = ("waypoints", "bspline", "composite")
#: Keys of each kind of piece of a composite path.
_PIECE_KEYS = {"line": ("length",), "arc": ("radius", "angle"),
               "transition": ("length", "curvature")}


def _points(name: str, value: object) -> list[tuple[float, float]]:
    if not isinstance(value, list):
        raise ScenarioError(f"{name} must be a list of points [x, y], got {shown(value)}")
    return [_pair(f"{name}[{k}]", p) for k, p in enumerate(value)]


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"{name} must be true or false, got {shown(value)}")
    return value


def _composite(name: str, value: dict[str, Any]) -> Curve:
    t = _table(name, value, ("type", "start", "heading", "pieces", "closed"),
               ("start", "heading", "pieces"))
    if not isinstance(t["pieces"], list):
        raise ScenarioError(f"{name}.pieces must be a list of tables, got {shown(t['pieces'])}")
    pieces = []
    for j, raw in enumerate(t["pieces"]):
        where = f"{name}.pieces[{j}]"
        kind = raw.get("type") if isinstance(raw, dict) else None
        if kind not in _PIECE_KEYS:
            raise ScenarioError(f"{where}.type must be one of "
                                f"{', '.join(map(repr, _PIECE_KEYS))}, got {shown(kind)}")
        keys = _PIECE_KEYS[kind]
        piece = _table(where, raw, ("type", *keys), keys)
        numbers = {k: _magnitude(f"{where}.{k}", piece[k], MAX_LENGTH, "MAX_LENGTH")
                   for k in keys}
        pieces.append(Piece(kind, **numbers))
    return CompositeCurve(_pair(f"{name}.start", t["start"]),
                          _magnitude(f"{name}.heading", t["heading"], MAX_ANGLE, "MAX_ANGLE"),
                          tuple(pieces), _flag(f"{name}.closed", t.get("closed", False)), name)


def _curve(name: str, value: dict[str, Any]) -> Curve:
    """A ``waypoints``, ``bspline`` or ``composite`` table (the type already checked)."""
    if value["type"] == "composite":
        return _composite(name, value)
    if value["type"] == "waypoints":
        t = _table(name, value, ("type", "points", "closed"), ("points",))
        return waypoint_curve(_points(f"{name}.points", t["points"]),
                              _flag(f"{name}.closed", t.get("closed", False)), name)
    t = _table(name, value, ("type", "degree", "points", "closed", "knots", "coefficients"),
               ("degree",))
    degree = t["degree"]
    if isinstance(degree, bool) or not isinstance(degree, int):
        raise ScenarioError(f"{name}.degree must be an integer, got {shown(degree)}")
    closed = _flag(f"{name}.closed", t.get("closed", False))
    if "points" in t:
        if "knots" in t or "coefficients" in t:
            raise ScenarioError(f"{name} takes either points, or knots and coefficients, "
                                f"not both")
        return SplineCurve.from_control_points(_points(f"{name}.points", t["points"]), degree,
                                               closed, name)
    for key in ("knots", "coefficients"):
        if key not in t:
            raise ScenarioError(f"{name}.{key} is required (or give the control points "
                                f"{name}.points)")
    if closed:
        raise ScenarioError(f"{name}.closed = true takes control points (points), whose "
                            f"periodic knots cpfkit builds; knots and coefficients are open")
    knots = t["knots"]
    if not isinstance(knots, list):
        raise ScenarioError(f"{name}.knots must be a list of numbers, got {shown(knots)}")
    return SplineCurve(tuple(_magnitude(f"{name}.knots[{k}]", v, MAX_LENGTH, "MAX_LENGTH")
                             for k, v in enumerate(knots)),
                       tuple(_points(f"{name}.coefficients", t["coefficients"])), degree,
                       False, "bspline", name)


def _templates(value: dict[str, Any]) -> dict[str, Curve]:
    out = {}
    for key, table in value.items():
        name = f"paths.{shorten(str(key))}"
        if not isinstance(table, dict) or table.get("type") not in _CURVE_TYPES:
            got = table.get("type") if isinstance(table, dict) else table
            raise ScenarioError(f"{name}.type must be one of "
                                f"{', '.join(map(repr, _CURVE_TYPES))}, got {shown(got)}")
        out[str(key)] = _curve(name, table)
    return out


def _copy(name: str, value: dict[str, Any], templates: dict[str, Curve]) -> CurvePath:
    t = _table(name, value, ("template", "translate", "scale", "center"), ("template",))
    key = t["template"]
    if not isinstance(key, str) or key not in templates:
        known = ", ".join(map(repr, templates)) or "none: add a [paths.NAME] table"
        raise ScenarioError(f"{name}.template must name a table [paths.NAME] (known: {known}), "
                            f"got {shown(key)}")
    scale = _number(f"{name}.scale", t.get("scale", 1.0))
    if not scale > 0:
        raise ScenarioError(f"{name}.scale must be > 0, got {shown(t.get('scale'))}")
    scale = _bounded(f"{name}.scale", t.get("scale", 1.0), RADIUS_RANGE, "RADIUS_RANGE")
    return CurvePath(templates[key], translate=_pair(f"{name}.translate",
                                                     t.get("translate", [0.0, 0.0])),
                     scale=scale, center=_pair(f"{name}.center", t.get("center", [0.0, 0.0])),
                     template=key, name=name)


def _path(name: str, value: object, templates: dict[str, Curve] | None = None
          ) -> Line | Circle | CurvePath:
    if isinstance(value, dict) and "template" in value and "type" not in value:
        return _copy(name, value, templates or {})
    if not isinstance(value, dict) or "type" not in value:
        raise ScenarioError(f"{name}.type is required (one of "
                            f"{', '.join(map(repr, _PATH_TYPES))}, or a template = \"NAME\" "
                            f"of [paths]), got {shown(value)}")
    kind = value["type"]
    if kind in _CURVE_TYPES:
        return CurvePath(_curve(name, value), template="", name=name)
    if kind == "circle":
        t = _table(name, value, ("type", "center", "radius", "direction", "start_angle"),
                   ("center", "radius"))
        direction = t.get("direction", "ccw")
        if direction not in ("ccw", "cw"):
            raise ScenarioError(f"{name}.direction must be \"ccw\" or \"cw\", "
                                f"got {shown(direction)}")
        radius = _number(f"{name}.radius", t["radius"])
        if not radius > 0:
            raise ScenarioError(f"{name}.radius must be > 0, got {shown(t['radius'])}")
        radius = _bounded(f"{name}.radius", t["radius"], RADIUS_RANGE, "RADIUS_RANGE")
        return Circle(center=_pair(f"{name}.center", t["center"]), radius=radius,
                      direction=direction,
                      start_angle=_magnitude(f"{name}.start_angle", t.get("start_angle", 0.0),
                                             MAX_ANGLE, "MAX_ANGLE"))
    if kind == "line":
        t = _table(name, value, ("type", "point", "heading"), ("point", "heading"))
        return Line(point=_pair(f"{name}.point", t["point"]),
                    heading=_magnitude(f"{name}.heading", t["heading"], MAX_ANGLE, "MAX_ANGLE"))
    raise ScenarioError(f"{name}.type must be one of {', '.join(map(repr, _PATH_TYPES))}, "
                        f"got {shown(kind)}")


def _robot(k: int, value: object, templates: dict[str, Curve]) -> Robot:
    name = f"robots[{k}]"
    t = _table(name, value, ("path", "initial"), ("path", "initial"))
    init = _table(f"{name}.initial", t["initial"], _STATE_KEYS,
                  tuple(s for s in _STATE_KEYS if s not in _OPTIONAL_STATE))
    state = {s: _magnitude(f"{name}.initial.{s}", init.get(s, _OPTIONAL_STATE.get(s)),
                           *_STATE_BOUNDS[s])
             for s in _STATE_KEYS}
    return Robot(_path(f"{name}.path", t["path"], templates), **state)


def _graph(value: object, n: int) -> Digraph:
    t = _table("graph", value, ("edges",), ("edges",))
    edges = t["edges"]
    if not isinstance(edges, list):
        raise ScenarioError(f"graph.edges must be a list of pairs [i, j], got {shown(edges)}")
    for k, e in enumerate(edges):
        if not isinstance(e, list) or len(e) != 2 \
                or any(isinstance(x, bool) or not isinstance(x, int) for x in e):
            raise ScenarioError(f"graph.edges[{k}] must be a pair of integer labels [i, j], "
                                f"got {shown(e)}")
    return Digraph.from_edges(edges, n=n)


def _law(gains: dict[str, Any]) -> PathFollowingLaw:
    """The law of ``[gains]``: ``sigma`` (default ``"paper"``) and ``delta`` (smooth only)."""
    sigma = gains.get("sigma", "paper")
    if not isinstance(sigma, str) or sigma not in SIGMA_KINDS:
        raise ScenarioError(f"gains.sigma must be one of "
                            f"{', '.join(f'{k!r}' for k in SIGMA_KINDS)}, got {shown(sigma)}")
    if "delta" not in gains:
        return path_following_law(sigma)
    delta = _number("gains.delta", gains["delta"])
    if sigma != "smooth":
        given = "given" if "sigma" in gains else "the default"
        raise ScenarioError(f"gains.delta is allowed only with gains.sigma = 'smooth' "
                            f"(gains.sigma is {sigma!r}, {given}), got delta = "
                            f"{shown(gains['delta'])}")
    if delta > 0:  # delta <= 0 is reported by the law, with its rule
        in_range("gains.delta", delta, GAIN_RANGE, "limits.GAIN_RANGE", ScenarioError,
                 shown_as=gains["delta"])
    return path_following_law(sigma, delta)


_CAMPAIGN_KEYS = tuple(f.name for f in fields(CampaignSpec))


def _interval(name: str, value: object) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f"{name} must be a range [lo, hi], got {shown(value)}")
    return (_number(f"{name}[0]", value[0]), _number(f"{name}[1]", value[1]))


def _campaign(value: object, duration: float) -> CampaignSpec:
    """The ``[montecarlo]`` table (see :mod:`cpfkit.simulation.campaign_spec`)."""
    t = _table("montecarlo", value, _CAMPAIGN_KEYS)
    args: dict[str, Any] = {}
    for key in ("speed", "yaw_rate", "abscissa"):
        if key in t:
            args[key] = _interval(f"montecarlo.{key}", t[key])
    for key in ("distance", "link_drop", "tolerance", "hold"):
        if key in t:
            args[key] = _number(f"montecarlo.{key}", t[key])
    for key, kind in (("speed_sign", str), ("early_stop", bool)):
        if key in t:
            if not isinstance(t[key], kind):
                raise ScenarioError(f"montecarlo.{key} must be a "
                                    f"{'string' if kind is str else 'boolean'}, "
                                    f"got {shown(t[key])}")
            args[key] = t[key]
    if "gains" in t:
        g = _table("montecarlo.gains", t["gains"], ROBOT_GAIN_NAMES)
        args["gains"] = {k: _interval(f"montecarlo.gains.{k}", v) for k, v in g.items()}
    spec = CampaignSpec(**args)
    spec.check_horizon(duration)
    return spec


def parse_scenario(data: dict[str, Any], name: str = "scenario") -> Scenario:
    """Validate a parsed TOML document and build the :class:`Scenario`.

    Raises
    ------
    ScenarioError
        Naming the offending key, e.g. ``robots[1].path.radius must be > 0, got -3``.
    GraphError
        For a malformed edge list (label out of range, self-loop, duplicate).

    Examples
    --------
    >>> parse_scenario({"leader": {"speed": 0.1}, "colour": 1})
    Traceback (most recent call last):
    ...
    cpfkit.errors.ScenarioError: colour is not a known key (allowed: leader, gains, graph, \
paths, robots, simulation, montecarlo)
    """
    doc = _table("", data, ("leader", "gains", "graph", "paths", "robots", "simulation",
                            "montecarlo"), ("leader", "graph", "robots", "simulation"))
    leader = _table("leader", doc["leader"], ("speed",), ("speed",))
    gains_in = _table("gains", doc.get("gains", {}),
                      (*ROBOT_GAIN_NAMES, "sigma", "delta"))
    numbers = {k: _exact(f"gains.{k}", v) for k, v in gains_in.items()
               if k not in ("sigma", "delta")}
    robots_in = doc["robots"]
    if not isinstance(robots_in, list) or not robots_in:
        raise ScenarioError(f"robots must be a non-empty array of tables [[robots]], "
                            f"got {shown(robots_in)}")
    if len(robots_in) > MAX_VEHICLES:
        raise ScenarioError(f"robots must list at most {MAX_VEHICLES} robots "
                            f"(limits.MAX_VEHICLES), got {len(robots_in)}")
    paths_in = doc.get("paths", {})
    if not isinstance(paths_in, dict):
        raise ScenarioError(f"paths must be a table of named curves [paths.NAME], "
                            f"got {shown(paths_in)}")
    templates = _templates(paths_in)
    robots = tuple(_robot(k, r, templates) for k, r in enumerate(robots_in))
    sim = _table("simulation", doc["simulation"], ("dt", "duration"), ("dt", "duration"))
    try:
        gains = Gains(**{k: _bounded(f"gains.{k}", v, GAIN_RANGE, "GAIN_RANGE")
                         for k, v in numbers.items() if k not in ("a", "b")})
        # a and b stay as written (0.1 is 1/10), as in `cpfkit eigen -a 2 -b 0.1`.
        coordination = CoordinationGains(numbers.get("a", 2), numbers.get("b", 1))
        for key in ("a", "b"):
            in_range(f"gains.{key}", getattr(coordination, f"{key}_exact"), GAIN_RANGE,
                     "limits.GAIN_RANGE", ScenarioError, shown_as=numbers.get(key))
        law = _law(gains_in)
        law.check_gains(gains)
    except CpfkitError as exc:
        raise ScenarioError(str(exc)) from None
    duration = _bounded("simulation.duration", sim["duration"], TIME_RANGE, "TIME_RANGE")
    campaign = _campaign(doc.get("montecarlo", {}), duration)
    return Scenario(leader_speed=_bounded("leader.speed", leader["speed"], SPEED_RANGE,
                                          "SPEED_RANGE"), gains=gains,
                    coordination=coordination, graph=_graph(doc["graph"], len(robots)),
                    robots=robots,
                    dt=_bounded("simulation.dt", sim["dt"], TIME_RANGE, "TIME_RANGE"),
                    duration=duration, name=name, law=law, campaign=campaign)


def scenario_source(path: str | Path | None = None) -> tuple[str, str]:
    """The TOML text of a scenario file (the built-in default when ``path`` is None) and its
    name in messages.

    Raises
    ------
    ScenarioError
        If the file cannot be read.
    """
    if path is None:
        text = resources.files("cpfkit.simulation").joinpath("scenarios").joinpath(
            DEFAULT_SCENARIO).read_text("utf-8")
        return text, f"built-in {DEFAULT_SCENARIO}"
    p = Path(path)
    try:
        return read_input_text(p, "scenario", ScenarioError), str(p)
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {str(p)!r}: {exc.strerror}") from None


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Load a scenario TOML file, or the built-in default when ``path`` is None.

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed, or violates the schema.
    """
    return parse_scenario_text(*scenario_source(path))


def parse_scenario_text(text: str, name: str = "scenario") -> Scenario:
    """Parse and validate the TOML ``text`` of a scenario (``name`` is used in messages)."""
    try:
        data = tomllib.loads(text, parse_float=Decimal)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {name!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"scenario {name!r} is not valid TOML: nested too deeply") from None
    except ValueError as exc:  # an integer beyond Python's 4300-digit str limit
        raise ScenarioError(f"scenario {name!r} has a number that cannot be read (at most "
                            f"{MAX_DIGITS} digits, limits.MAX_DIGITS): "
                            f"{str(exc).split(';')[0]}") from None
    return parse_scenario(data, name=name)


def default_scenario() -> Scenario:
    """The scenario of Section IV (see ``scenarios/paper_section4.toml``).

    Three robots on counter-clockwise circles of radii 2, 3 and 4 m about the
    origin, L of eq. (21) (edges [1, 2], [2, 3], [3, 1]), a = 2, b = 1,
    v_L = 0.1. The paper gives neither k1..k4, eps0 nor the start point; the
    file uses :class:`~cpfkit.symbolic.gains.Gains` defaults and starts all
    robots at (0, -5) heading +x at 0.2 m/s, 1 to 3 m outside their circles.

    Examples
    --------
    >>> s = default_scenario()
    >>> s.n, s.graph.edge_list(), s.coordination.a, s.leader_speed, s.steps
    (3, [(1, 2), (2, 3), (3, 1)], 2.0, 0.1, 20000)
    """
    return load_scenario(None)


