"""What a Monte Carlo campaign draws and how it judges each run: the ``[montecarlo]`` table.

Schema (every key optional; the defaults are those of :class:`CampaignSpec`)::

    [montecarlo]
    distance = 10.0            # D [m]: robot i starts uniformly in the disc of radius D
                               # about its path point p_i(s_i) at its drawn abscissa s_i
    speed = [0.1, 0.5]         # [v_min, v_max] [m/s], 0 < v_min <= v_max
    speed_sign = "positive"    # or "both": each robot's sign is drawn, + or - equally likely
    yaw_rate = [-0.5, 0.5]     # r [rad/s]
    abscissa = [-5.0, 5.0]     # s [m], the virtual target's start on the path
    link_drop = 0.0            # probability that each edge of [graph] is dropped in a run
    tolerance = 1e-3           # bound on every error (m, rad, m/s, rad of xi) for convergence
    hold = 20.0                # T_hold [s]; default: 10 % of simulation.duration
    early_stop = true          # stop a run once it has converged and held (see below)

    [montecarlo.gains]         # optional: ranges [lo, hi] drawn uniformly, one value per run
    k1 = [0.5, 2.0]            # for the whole fleet; any of k1..k4, eps0, a, b

The heading is always uniform in (-pi, pi]. Run k draws from
``numpy.random.default_rng([seed, k])`` only, in a fixed order (see
:func:`cpfkit.simulation.montecarlo.draw_run`), so its numbers do not depend on
the workers, the batches or the scheduler.

The checks (:mod:`cpfkit.simulation.run_check`): a run has *converged* when
every error (x_e, y_e, psi_e, eta of each robot, xi_i - xi_j over the run's
edges) stays below ``tolerance`` for the last ``hold`` seconds of the
simulated horizon. With ``early_stop`` the run stops at the first check (every
simulated second) at which that is already true: the errors have stayed below
the tolerance for ``hold`` seconds. That is the convergence test of the full
horizon applied at the first time it can pass; only an error that left the
band again after a whole hold could change the verdict, and a test compares
both modes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from cpfkit.errors import ScenarioError
from cpfkit.limits import GAIN_RANGE, MAX_LENGTH, MAX_RATE, SPEED_RANGE, TIME_RANGE
from cpfkit.symbolic.robot import ROBOT_GAIN_NAMES

__all__ = ["SPEED_SIGNS", "CampaignSpec"]

#: ``speed_sign`` choices: speeds drawn positive only, or with a random sign per robot.
SPEED_SIGNS = ("positive", "both")
#: Fraction of the horizon that is the default hold T_hold.
DEFAULT_HOLD_FRACTION = 0.1


def _range(name: str, value: tuple[float, float], low: float, high: float, limit: str,
           positive: bool = False) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    for end, v in (("[0]", lo), ("[1]", hi)):
        if not math.isfinite(v):
            raise ScenarioError(f"montecarlo.{name}{end} must be finite, got {v!r}")
        if positive and not v > 0:
            raise ScenarioError(f"montecarlo.{name}{end} must be > 0, got {v!r}")
        if not low <= v <= high:
            raise ScenarioError(f"montecarlo.{name}{end} must be between {low:g} and {high:g} "
                                f"({limit}), got {v!r}")
    if lo > hi:
        raise ScenarioError(f"montecarlo.{name} must be [lo, hi] with lo <= hi, got "
                            f"[{lo!r}, {hi!r}]")
    return (lo, hi)


@dataclass(frozen=True)
class CampaignSpec:
    """The ranges a campaign draws from and the tolerances it judges by (see the module).

    Raises
    ------
    ScenarioError
        Naming the ``montecarlo.`` key, the rule and the value.

    Examples
    --------
    >>> spec = CampaignSpec(gains={"k1": (0.5, 2.0)})
    >>> spec.distance, spec.speed, spec.hold_for(200.0), dict(spec.gains)
    (10.0, (0.1, 0.5), 20.0, {'k1': (0.5, 2.0)})
    >>> CampaignSpec(speed=(0.5, 0.1))
    Traceback (most recent call last):
    ...
    cpfkit.errors.ScenarioError: montecarlo.speed must be [lo, hi] with lo <= hi, got [0.5, 0.1]
    """

    distance: float = 10.0
    speed: tuple[float, float] = (0.1, 0.5)
    speed_sign: str = "positive"
    yaw_rate: tuple[float, float] = (-0.5, 0.5)
    abscissa: tuple[float, float] = (-5.0, 5.0)
    gains: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    link_drop: float = 0.0
    tolerance: float = 1e-3
    hold: float | None = None
    early_stop: bool = True

    def __post_init__(self) -> None:
        d = float(self.distance)
        if not (math.isfinite(d) and 0 <= d <= MAX_LENGTH):
            raise ScenarioError(f"montecarlo.distance must be between 0 and {MAX_LENGTH:g} "
                                f"(limits.MAX_LENGTH), got {self.distance!r}")
        object.__setattr__(self, "distance", d)
        object.__setattr__(self, "speed", _range("speed", self.speed, SPEED_RANGE[0],
                                                 SPEED_RANGE[1], "limits.SPEED_RANGE", True))
        if self.speed_sign not in SPEED_SIGNS:
            raise ScenarioError(f"montecarlo.speed_sign must be one of "
                                f"{', '.join(repr(s) for s in SPEED_SIGNS)}, "
                                f"got {self.speed_sign!r}")
        object.__setattr__(self, "yaw_rate", _range("yaw_rate", self.yaw_rate, -MAX_RATE,
                                                    MAX_RATE, "limits.MAX_RATE"))
        object.__setattr__(self, "abscissa", _range("abscissa", self.abscissa, -MAX_LENGTH,
                                                    MAX_LENGTH, "limits.MAX_LENGTH"))
        gains = {}
        for key, bounds in dict(self.gains).items():
            if key not in ROBOT_GAIN_NAMES:
                raise ScenarioError(f"montecarlo.gains.{key} is not a known key (allowed: "
                                    f"{', '.join(ROBOT_GAIN_NAMES)})")
            high = 1.0 if key == "k2" else GAIN_RANGE[1]
            limit = "0 < k2 <= 1" if key == "k2" else "limits.GAIN_RANGE"
            gains[key] = _range(f"gains.{key}", bounds, GAIN_RANGE[0], high, limit, True)
        object.__setattr__(self, "gains", MappingProxyType(gains))
        p = float(self.link_drop)
        if not 0 <= p <= 1:
            raise ScenarioError(f"montecarlo.link_drop must be a probability in [0, 1], "
                                f"got {self.link_drop!r}")
        object.__setattr__(self, "link_drop", p)
        tol = float(self.tolerance)
        if not (math.isfinite(tol) and tol > 0):
            raise ScenarioError(f"montecarlo.tolerance must be > 0 and finite, "
                                f"got {self.tolerance!r}")
        object.__setattr__(self, "tolerance", tol)
        if self.hold is not None:
            hold = float(self.hold)
            if not (math.isfinite(hold) and TIME_RANGE[0] <= hold <= TIME_RANGE[1]):
                raise ScenarioError(f"montecarlo.hold must be between {TIME_RANGE[0]:g} and "
                                    f"{TIME_RANGE[1]:g} s (limits.TIME_RANGE), got {self.hold!r}")
            object.__setattr__(self, "hold", hold)
        if not isinstance(self.early_stop, bool):
            raise ScenarioError(f"montecarlo.early_stop must be true or false, "
                                f"got {self.early_stop!r}")

    def hold_for(self, duration: float) -> float:
        """T_hold [s] for a horizon of ``duration``: ``hold``, or 10 % of the horizon."""
        return DEFAULT_HOLD_FRACTION * duration if self.hold is None else self.hold

    def check_horizon(self, duration: float) -> None:
        """Refuse a hold that leaves no time to converge within ``duration``.

        Raises
        ------
        ScenarioError
            If ``hold >= duration``.
        """
        hold = self.hold_for(duration)
        if not hold < duration:
            raise ScenarioError(f"montecarlo.hold must be < simulation.duration ({duration:g} s),"
                                f" got {hold:g}")

    def as_dict(self) -> dict[str, object]:
        """The spec as plain data (for ``summary.json``)."""
        return {"distance": self.distance, "speed": list(self.speed),
                "speed_sign": self.speed_sign, "yaw_rate": list(self.yaw_rate),
                "abscissa": list(self.abscissa),
                "gains": {k: list(v) for k, v in self.gains.items()},
                "link_drop": self.link_drop, "tolerance": self.tolerance, "hold": self.hold,
                "early_stop": self.early_stop}
