"""Rewriting the ``[gains]`` table of a scenario file, and nothing else.

:func:`with_gains` replaces the values of the given keys in the text of a scenario,
keeping every other line (comments included) as written, then checks that the new
document is the old one with the new gains, and parses it. Values are written
with :func:`repr`, which reads back to the same float.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping

from cpfkit.errors import ScenarioError
from cpfkit.simulation.scenario import Scenario, parse_scenario_text

__all__ = ["with_gains"]

_HEADER = re.compile(r"^\s*\[\s*gains\s*\]\s*(#.*)?$")
_TABLE = re.compile(r"^\s*\[")
_KEY = re.compile(r"""^\s*["']?([A-Za-z0-9_]+)["']?\s*=""")
#: A comment line above ``[gains]`` that starts like the new comment's first line, to this
#: many characters, is an old one of the same writer and is replaced.
COMMENT_KEY = 24


def _number(value: float) -> str:
    text = repr(float(value))
    return text if any(c in text for c in ".en") else text + ".0"


def _toml(text: str, name: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {name!r}: its [gains] table cannot be rewritten: "
                            f"{exc}") from None


def with_gains(text: str, gains: Mapping[str, float], name: str = "scenario",
               comment: str = "") -> tuple[str, Scenario]:
    """The scenario ``text`` with the ``[gains]`` values of ``gains``, and its parsed scenario.

    Parameters
    ----------
    text : str
        A scenario file's TOML.
    gains : mapping
        ``k1..k4``, ``eps0``, ``a``, ``b`` (any subset).
    name : str
        The scenario's name in messages.
    comment : str
        Written as ``#`` lines just above ``[gains]``; lines there that begin as its first
        line does (a comment of an earlier rewrite) are removed.

    Raises
    ------
    ScenarioError
        When the gains are written other than as a ``[gains]`` table (inline or dotted
        keys), or the new values break a rule of the scenario.

    Examples
    --------
    >>> from cpfkit.simulation.scenario import scenario_source
    >>> new, scenario = with_gains(scenario_source()[0], {"a": 4.0, "k3": 0.5})
    >>> scenario.coordination.a, scenario.gains.k3
    (4.0, 0.5)
    >>> [line for line in new.splitlines() if line.startswith(("a =", "k3 ="))]
    ['k3 = 0.5', 'a = 4.0']
    """
    lines = text.splitlines()
    headers = [k for k, line in enumerate(lines) if _HEADER.match(line)]
    old = _toml(text, name)
    if not headers and "gains" in old:
        raise ScenarioError(f"scenario {name!r}: its gains are not a [gains] table (inline or "
                            "dotted keys), so they cannot be rewritten; write them as a "
                            "[gains] table")
    written = {key: f"{key} = {_number(value)}" for key, value in gains.items()}
    notes = [f"# {line}".rstrip() for line in comment.splitlines()]
    if headers and notes:  # a comment this function wrote before is replaced, not stacked
        while headers[0] > 0 and lines[headers[0] - 1].startswith(notes[0][:COMMENT_KEY]):
            del lines[headers[0] - 1]
            headers[0] -= 1
    if headers:
        start = headers[0]
        end = next((k for k in range(start + 1, len(lines)) if _TABLE.match(lines[k])),
                   len(lines))
        body = []
        for line in lines[start + 1:end]:
            match = _KEY.match(line)
            if match and match.group(1) in written:
                body.append(written.pop(match.group(1)))
            else:
                body.append(line)
        last = max((k for k, line in enumerate(body) if _KEY.match(line)), default=-1)
        body[last + 1:last + 1] = list(written.values())
        lines = lines[:start] + notes + [lines[start]] + body + lines[end:]
    else:
        first = next((k for k, line in enumerate(lines) if _TABLE.match(line)), len(lines))
        lines = (lines[:first] + notes + ["[gains]", *written.values(), ""] + lines[first:])
    new_text = "\n".join(lines) + "\n"
    new = _toml(new_text, name)
    same = ({k: v for k, v in new.items() if k != "gains"}
            == {k: v for k, v in old.items() if k != "gains"})
    if not same or new.get("gains") != {**old.get("gains", {}), **gains}:
        raise ScenarioError(f"scenario {name!r}: rewriting its [gains] table changed more than "
                            "the gains; write them as one [gains] table of plain keys")
    return new_text, parse_scenario_text(new_text, name)

