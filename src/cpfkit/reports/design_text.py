"""The text and JSON forms of a :class:`~cpfkit.reports.design.DesignResult`."""

from __future__ import annotations

import json
import math

from cpfkit.reports.design import DesignResult
from cpfkit.reports.rate_table import rate_table

__all__ = ["DESIGN_FORMATS", "format_design"]

DESIGN_FORMATS = ("text", "json")


def _g(x: float | None, digits: int = 4) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isinf(x)) else f"{x:.{digits}g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()
            for r in [header, *rows]]


def _aim(result: DesignResult, loop: str) -> str:
    aim = result.aims[loop]
    if aim is None:
        return "the fastest within the bounds"
    if result.target is None:
        return (f"{aim:.4g} 1/s with the least gain (1.25 x the slower loop's best: the errors "
                "decay at the slower rate anyway)")
    return f"the target {aim:.4g} 1/s with the least gain"


def _text(result: DesignResult) -> str:
    sc, c, pf, b = result.scenario, result.coordination, result.path_following, result.bounds
    before, after = result.before, result.predicted
    gains = result.gains
    lines = [f"cpfkit design: {sc.name} ({sc.n} robots)"]
    if result.target is None:
        lines.append("aim: the fastest rates within the bounds")
    else:
        lines.append(f"aim: every error decaying at >= {result.target:g} 1/s, with the least "
                     "gain")
    eps0 = (f"eps0 = {b['eps0'][0]:g} m (fixed)" if b["eps0"][0] == b["eps0"][1]
            else f"eps0 in [{b['eps0'][0]:g}, {b['eps0'][1]:g}] m")
    lines += [
        f"bounds: a <= {b['a_max']:g}, b <= {b['b_max']:g}"
        + ("" if b["force_max"] is None else f", force <= {b['force_max']:g} N per unit error")
        + f"; k1, k3, k4 in [{b['k_min']:g}, {b['k_max']:g}] 1/s, k2 in [{b['k_min']:g}, "
          f"{b['k2_max']:g}], {eps0}"
        + ("" if b["torque_max"] is None else f", torque <= {b['torque_max']:g} N m per unit "
                                              "error"),
        "",
        "coordination loop, A_cl (20) (claims C2, C5):",
        f"  designed for {_aim(result, 'coordination')} [{c.method}]",
        f"  a = {_g(gains['a'], 10)}, b = {_g(gains['b'], 10)}: rate "
        f"{_g(after.coordination_loop.rate if after.coordination_loop else None)} 1/s "
        f"(before: a = {sc.coordination.a:g}, b = {sc.coordination.b:g}, rate "
        f"{_g(before.coordination_loop.rate if before.coordination_loop else None)}); best "
        f"within the bounds {_g(c.best_rate)}",
        f"  search: {c.search.statement()}",
        f"  force per unit coordination error b max R_i d_i = {_g(c.force)} N"
        + (" (b capped by --force-max)" if c.b_limit == "force_max" else ""),
        "",
        "path-following loop, linearised at the path (claim L1):",
        f"  designed for {_aim(result, 'path_following')} [{pf.method}]",
        "  " + ", ".join(f"{k} = {_g(gains[k], 10)}" for k in ("k1", "k2", "k3", "k4", "eps0")),
        "  local rate per robot: "
        + ", ".join(f"{i} {_g(p.rate)}" for i, p in enumerate(after.path_following, start=1))
        + " 1/s (before: "
        + ", ".join(_g(p.rate) for p in before.path_following) + f"); best within the bounds "
          f"{_g(pf.best_rate)}",
        f"  search: {pf.search.statement()}",
        f"  torque per unit error max |dN/dz| = {_g(pf.torque)} N m",
        "",
        "the fleet: coordination errors driven by path following through s_dot (4) decay at "
        f"{_g(after.coordination.rate if after.coordination else None)} 1/s",
    ]
    if result.comparison is not None:
        header, rows, notes = rate_table(result.comparison)
        lines += ["", f"measured: one simulation of the designed scenario, "
                      f"{result.duration:g} s at dt = {result.designed.dt:g} s, generated C; "
                      "the rate fitted to the tail of each error:"]
        lines += _table(header, rows)
        lines += [f"  [{k}] {note}" for k, note in enumerate(notes, start=1)]
        lines.append(f"  peaks over the run: |F| <= {_g(result.peaks['F'])} N, |N| <= "
                     f"{_g(result.peaks['N'])} N m (the limits above are per unit error; "
                     "the start's errors are larger)")
    lines += [n if n.startswith("WARNING") else f"note: {n}" for n in result.notes]
    lines.append("")
    if result.met:
        verdict = ("verdict: the design meets the target" if result.target is not None
                   else "verdict: designed")
        if result.warnings:
            verdict += f", with {len(result.warnings)} warning" + (
                "s" if len(result.warnings) > 1 else "") + " above"
        lines.append(verdict)
    else:
        loops = {"coordination": c.met, "path-following": pf.met}
        short = " and the ".join(name for name, met in loops.items() if not met)
        meets = [name for name, met in loops.items() if met]
        lines.append(f"verdict: NO design within the bounds meets the target "
                     f"{result.target:g} 1/s: the best reachable rates are "
                     f"{_g(c.best_rate)} 1/s (coordination) and {_g(pf.best_rate)} 1/s "
                     f"(path following); the {short} loop{'s' if not meets else ''} fall"
                     f"{'' if not meets else 's'} short"
                     + (f", the {meets[0]} loop meets it" if meets else ""))
    return "\n".join(lines)


def format_design(result: DesignResult, fmt: str = "text") -> str:
    """The report of a design, ``"text"`` or ``"json"``."""
    if fmt == "json":
        return json.dumps(result.summary(), indent=2, allow_nan=False)
    return _text(result)
