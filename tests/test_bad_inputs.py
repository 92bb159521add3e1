"""Bad input never crashes a loader: one documented error, one line, exit 2, no traceback.

Each case runs the real CLI (:func:`cpfkit.cli.main.main`) on a broken scenario, graph
file or command-line value and checks the exit code, that the one-line message names
the field and the value as written (shortened when long), that there is no traceback
and that the ``--out`` directory was not created. The cases are grouped by the kind of
breakage: encodings, numbers out of range, structure, resources. A hypothesis test then
feeds random documents and bytes to the loaders: only CpfkitError subclasses may escape.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cpfkit.cli.main import main
from cpfkit.errors import CpfkitError, GraphError, ScenarioError
from cpfkit.graph.io import load_graph, parse_edges, parse_laplacian
from cpfkit.limits import MAX_INPUT_BYTES
from cpfkit.simulation.scenario import load_scenario, parse_scenario

BASE = "".join(line for line in resources.files("cpfkit.simulation").joinpath("scenarios")
               .joinpath("paper_section4.toml").read_text("utf-8").splitlines(keepends=True)
               if not line.startswith("#"))
DIGITS_401 = "9" * 401
EIGEN = ["-a", "2", "-b", "1"]


def _scenario(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


# --------------------------------------------------------------------------- the cases
# id -> (kind of input, content, extra argv, fragments of the message)
#   kind "scenario": a scenario TOML (text or bytes), run through `cpfkit simulate` / `run`
#   kind "graph.json" / "graph.toml": a graph file for `cpfkit eigen --graph`
#   kind "argv": the argv itself (content unused)
CIRCLE_1 = ('path = { type = "circle", center = [0.0, 0.0], radius = 2.0, direction = "ccw", '
            'start_angle = -1.5707963267948966 }')


def _curve(path: str, templates: str = "") -> str:
    """BASE with robot 1 on ``path`` (and ``[paths]`` tables before the robots)."""
    text = _scenario(CIRCLE_1, f"path = {path}")
    return text.replace("[[robots]]", templates + "\n[[robots]]", 1) if templates else text


SCENARIO_CASES = {
    # ---- general paths (curves)
    "curve-too-few-waypoints": (_curve('{ type = "waypoints", points = [[0.0, 0.0]] }'),
                                ["robots[0].path.points must list at least 2 points, got 1"]),
    "curve-too-few-closed": (_curve('{ type = "waypoints", points = [[0, 0], [1, 0]], '
                                    'closed = true }'),
                             ["robots[0].path.points must list at least 3 points, got 2"]),
    "curve-repeated-point": (_curve('{ type = "waypoints", points = [[0, 0], [1, 2], [1, 2], '
                                    '[3, 0]] }'),
                             ["robots[0].path.points[2] must differ from "
                              "robots[0].path.points[1]", "[1.0, 2.0] twice"]),
    "curve-zero-length": (_curve('{ type = "bspline", degree = 4, knots = [0, 0, 0, 0, 0, 1, '
                                 '1, 1, 1, 1], coefficients = [[2, 2], [2, 2], [2, 2], [2, 2], '
                                 '[2, 2]] }'),
                          ["robots[0].path must have a length > 0", "length 0 m"]),
    "curve-nan-coordinate": (_curve('{ type = "waypoints", points = [[0, 0], [1, nan], '
                                    '[2, 0]] }'),
                             ["robots[0].path.points[1][1] must be finite", "nan"]),
    "curve-inf-coordinate": (_curve('{ type = "waypoints", points = [[0, 0], [inf, 1]] }'),
                             ["robots[0].path.points[1][0] must be finite", "inf"]),
    "curve-degree-too-low": (_curve('{ type = "bspline", degree = 3, points = [[0, 0], [1, 1], '
                                    '[2, 0], [3, 1]] }'),
                             ["robots[0].path.degree must be >= 4 so that the path is C^3",
                              "got 3"]),
    "curve-scale-zero": (_curve('{ template = "eight", scale = 0.0 }',
                                '[paths.eight]\ntype = "waypoints"\nclosed = true\n'
                                'points = [[0, 0], [2, 1], [4, 0], [2, -1]]\n'),
                         ["robots[0].path.scale must be > 0, got 0.0"]),
    "curve-scale-negative": (_curve('{ template = "eight", scale = -2 }',
                                    '[paths.eight]\ntype = "waypoints"\nclosed = true\n'
                                    'points = [[0, 0], [2, 1], [4, 0], [2, -1]]\n'),
                             ["robots[0].path.scale must be > 0, got -2"]),
    "curve-unknown-template": (_curve('{ template = "nine" }'),
                               ["robots[0].path.template must name a table [paths.NAME]",
                                "got 'nine'"]),
    "curve-template-bad-type": (_curve('{ template = "eight" }',
                                       '[paths.eight]\ntype = "circle"\n'),
                                ["paths.eight.type must be one of 'waypoints', 'bspline', "
                                 "'composite'",
                                 "got 'circle'"]),
    # the quartic ((t - 1/2)^2, (t - 1/2)^3) in Bernstein form: q'(1/2) = 0
    "curve-cusp": (_curve('{ type = "bspline", degree = 4, knots = [0, 0, 0, 0, 0, 1, 1, 1, 1, '
                          '1], coefficients = [[0.25, -0.125], [0.0, 0.0625], '
                          '[-0.08333333333333333, 0.0], [0.0, -0.0625], [0.25, 0.125]] }'),
                   ["robots[0].path must be a regular curve", "a cusp"]),
    # ---- encodings
    "enc-scenario-latin1": (("# caf\xe9\n" + BASE).encode("latin-1"),
                            ["not UTF-8", "byte 0xe9 at offset 5"]),
    "enc-scenario-utf16": (BASE.encode("utf-16"), ["not UTF-8", "offset 0"]),
    "enc-scenario-binary": (b"\x00\xff\xfe\x80", ["not UTF-8", "byte 0xff at offset 1"]),
    # ---- numbers out of range
    "num-k1-401-digits": (_scenario("k1 = 1.0", f"k1 = {DIGITS_401}"),
                          ["gains.k1", "999999999999...999999999999 (401 digits)"]),
    "num-k1-subnormal": (_scenario("k1 = 1.0", "k1 = 1e-320"),
                         ["gains.k1", "limits.GAIN_RANGE", "got 1e-320"]),
    "num-k1-huge-exponent": (_scenario("k1 = 1.0", "k1 = 1e999999999"),
                             ["gains.k1", "decimal exponent", "got 1e999999999"]),
    "num-k4-too-large": (_scenario("k4 = 2.0", "k4 = 1e300"),
                         ["gains.k4", "limits.GAIN_RANGE", "got 1e300"]),
    "num-eps0-int-overflow": (_scenario("eps0 = 0.5", f"eps0 = {DIGITS_401}"),
                              ["gains.eps0", "(401 digits)"]),
    "num-a-401-digits": (_scenario("a = 2.0", f"a = {DIGITS_401}"),
                         ["gains.a", "(401 digits)"]),
    "num-a-huge-exponent": (_scenario("a = 2.0", "a = 1e999999999"),
                            ["gains.a", "decimal exponent", "got 1e999999999"]),
    "num-b-tiny-exponent": (_scenario("b = 1.0", "b = 1e-999999999"),
                            ["gains.b", "decimal exponent", "got 1e-999999999"]),
    "num-b-too-small": (_scenario("b = 1.0", "b = 1e-300"),
                        ["gains.b", "limits.GAIN_RANGE", "got 1e-300"]),
    "num-delta-subnormal": (_scenario("eps0 = 0.5", 'eps0 = 0.5\nsigma = "smooth"\n'
                                      "delta = 1e-320"),
                            ["gains.delta", "limits.GAIN_RANGE", "got 1e-320"]),
    "num-dt-401-digits": (_scenario("dt = 0.01", f"dt = {DIGITS_401}"),
                          ["simulation.dt", "(401 digits)"]),
    "num-dt-too-small": (_scenario("dt = 0.01", "dt = 1e-12"),
                         ["simulation.dt", "limits.TIME_RANGE", "got 1e-12"]),
    "num-duration-huge-exponent": (_scenario("duration = 200.0", "duration = 1e999999999"),
                                   ["simulation.duration", "decimal exponent"]),
    "num-duration-int-overflow": (_scenario("duration = 200.0", f"duration = {DIGITS_401}"),
                                  ["simulation.duration", "(401 digits)"]),
    "num-leader-speed-too-large": (_scenario("speed = 0.1", "speed = 1e300"),
                                   ["leader.speed", "limits.SPEED_RANGE", "got 1e300"]),
    "num-radius-1e300": (_scenario("radius = 2.0", "radius = 1e300"),
                         ["robots[0].path.radius", "limits.RADIUS_RANGE", "got 1e300"]),
    "num-radius-subnormal": (_scenario("radius = 2.0", "radius = 5e-324"),
                             ["robots[0].path.radius", "limits.RADIUS_RANGE", "got 5e-324"]),
    "num-center-1e300": (_scenario("center = [0.0, 0.0]", "center = [1e300, 0.0]"),
                         ["robots[0].path.center[0]", "limits.MAX_LENGTH", "got 1e300"]),
    "num-position-1e300": (_scenario("x = 0.0", "x = 1e300"),
                           ["robots[0].initial.x", "limits.MAX_LENGTH", "got 1e300"]),
    "num-position-int-overflow": (_scenario("y = -5.0", f"y = -{DIGITS_401}"),
                                  ["robots[0].initial.y", "(402 digits)"]),
    "num-speed-too-large": (_scenario("v = 0.2", "v = 1e20"),
                            ["robots[0].initial.v", "limits.SPEED_RANGE", "got 1e20"]),
    "num-angle-too-large": (_scenario("start_angle = -1.5707963267948966", "start_angle = 1e30"),
                            ["robots[0].path.start_angle", "limits.MAX_ANGLE", "got 1e30"]),
    "num-label-c-long": (_scenario("edges = [[1, 2]", "edges = [[1, 99999999999999999999999]"),
                         ["graph.edges[0] label", "limits.MAX_VEHICLES",
                          "99999999999999999999999"]),
    "num-label-5000-digits": (_scenario("edges = [[1, 2]", f"edges = [[1, {'9' * 5000}]"),
                              ["scenario", "4300 digits", "limits.MAX_DIGITS"]),
    "num-label-too-large": (_scenario("edges = [[1, 2]", "edges = [[1, 200000]"),
                            ["graph.edges[0] label", "limits.MAX_VEHICLES", "200000"]),
    # ---- structure
    "struct-duplicate-toml-key": (_scenario("k1 = 1.0", "k1 = 1.0\nk1 = 2.0"),
                                  ["not valid TOML", "Cannot overwrite a value"]),
    "struct-deeply-nested-array": (_scenario("k1 = 1.0", "k1 = " + "[" * 100_000),
                                   ["not valid TOML"]),
    "struct-nested-number": (_scenario("k1 = 1.0", "k1 = [[[1.0]]]"),
                             ["gains.k1 must be a number", "[[[1.0]]]"]),
    "struct-long-unknown-key": (_scenario("k1 = 1.0", "k1 = 1.0\n" + "k" * 5000 + " = 1"),
                                ["is not a known key", "(5000 characters)"]),
}

GRAPH_CASES = {
    # ---- encodings
    "enc-graph-json-latin1": (".json", b'{"edges": [[1, 2], [2, 1]], "description": "\xe9"}',
                              ["not UTF-8", "byte 0xe9 at offset 44"]),
    "enc-graph-toml-latin1": (".toml", b'description = "\xe9"\nedges = [[1, 2]]\n',
                              ["not UTF-8", "byte 0xe9 at offset 15"]),
    # ---- numbers
    "num-graph-json-int-5000-digits": (".json", ('{"edges": [[1, 2, ' + "9" * 5000 + "]]}"
                                                 ).encode(),
                                       ["at most 1000 digits", "(5000 digits)"]),
    "num-graph-json-weight-exponent": (".json", b'{"edges": [[1, 2, 1e999999999]]}',
                                       ["graph.edges[0] weight", "decimal exponent",
                                        "1e999999999"]),
    "num-graph-json-n-too-large": (".json", b'{"n": 100000000000000000000, "edges": [[1, 2]]}',
                                   ["graph.n", "limits.MAX_VEHICLES", "100000000000000000000"]),
    "num-graph-toml-label-c-long": (".toml", b"edges = [[1, 99999999999999999999999]]\n",
                                    ["graph.edges[0] label", "99999999999999999999999"]),
    "num-graph-json-laplacian-exponent": (".json", b'{"laplacian": [[1e999999999, 0], [0, 0]]}',
                                          ["graph.laplacian entry (1, 1)", "1e999999999"]),
    # ---- structure
    "struct-graph-json-deep": (".json", b"[" * 100_000, ["nested too deeply"]),
    "struct-graph-json-deep-object": (".json", b'{"edges": ' + b'{"a": ' * 100_000,
                                      ["nested too deeply"]),
    "struct-graph-json-duplicate-key": (".json", b'{"edges": [[1, 2]], "edges": [[2, 1]]}',
                                        ["duplicate key 'edges'"]),
    "struct-graph-json-nested-duplicate": (".json", b'{"edges": [[1, 2]], "n": 2, "x": '
                                                    b'{"a": 1, "a": 2}}',
                                           ["duplicate key 'a'"]),
    "struct-graph-toml-duplicate-key": (".toml", b"edges = [[1, 2]]\nedges = [[2, 1]]\n",
                                        ["not valid TOML", "Cannot overwrite a value"]),
}

ARGV_CASES = {
    "num-target-rate-zero": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--target-rate", "0"],
                             ["--target-rate must be finite and > 0, got 0.0"]),
    "num-target-rate-negative": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--target-rate",
                                  "-0.5"], ["--target-rate must be finite and > 0, got -0.5"]),
    "num-target-rate-inf": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--target-rate", "inf"],
                            ["--target-rate must be finite and > 0, got inf"]),
    "num-edges-label-c-long": (["eigen", "--edges", "1:99999999999999999999999", *EIGEN],
                               ["--edges item 1", "limits.MAX_VEHICLES",
                                "99999999999999999999999"]),
    "num-edges-label-5000-digits": (["eigen", "--edges", "1:" + "9" * 5000, *EIGEN],
                                    ["--edges item 1", "(5000 digits)"]),
    "num-edges-n-1e9": (["eigen", "--edges", "1:1000000000", *EIGEN],
                        ["--edges item 1", "limits.MAX_VEHICLES", "1000000000"]),
    "num-edges-weight-exponent": (["eigen", "--edges", "1:2:1e999999999,2:1", *EIGEN],
                                  ["graph.edges[0] weight", "decimal exponent", "1e999999999"]),
    "num-edges-weight-fraction-exponent": (["eigen", "--edges", "1:2:1/1e999999,2:1", *EIGEN],
                                           ["graph.edges[0] weight", "'1/1e999999'"]),
    "num-edges-weight-5000-digits": (["eigen", "--edges", "1:2:" + "9" * 5000 + ",2:1", *EIGEN],
                                     ["graph.edges[0] weight", "at most 1000 digits",
                                      "(5002 digits)"]),
    "num-edges-weight-fraction-digits": (["eigen", "--edges", "1:2:1/" + "7" * 1500 + ",2:1",
                                          *EIGEN],
                                         ["graph.edges[0] weight", "at most 1000 digits"]),
    "num-gain-a-exponent": (["eigen", "--edges", "1:2,2:1", "-a", "1e999999999", "-b", "1"],
                            ["gains.a", "decimal exponent", "1e999999999"]),
    "num-gain-a-401-digits": (["eigen", "--edges", "1:2,2:1", "-a", DIGITS_401, "-b", "1"],
                              ["gains.a", "(401 digits)"]),
    "num-gain-b-underflow": (["eigen", "--edges", "1:2,2:1", "-a", "2", "-b", "1e-400"],
                             ["gains.b", "representable in float64", "got 1e-400"]),
    "num-radii-exponent": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--radii", "1e999999999,1"],
                           ["radii[1]", "decimal exponent", "1e999999999"]),
    "num-radii-401-digits": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--radii", f"{DIGITS_401},1"],
                             ["radii[1]", "finite in float64", "(401 digits)"]),
    "num-radii-1e300": (["eigen", "--edges", "1:2,2:1", *EIGEN, "--radii", "1e300,1"],
                        ["radii[1]", "limits.RADIUS_RANGE", "1e300"]),
    "num-laplacian-exponent": (["eigen", "--laplacian", "[[1e999999999, 0], [0, 0]]", *EIGEN],
                               ["graph.laplacian entry (1, 1)", "1e999999999"]),
    "num-laplacian-5000-digits": (["eigen", "--laplacian", "[[" + "9" * 5000 + ", 0], [0, 0]]",
                                   *EIGEN],
                                  ["--laplacian", "(5000 digits)"]),
    "struct-laplacian-deep": (["eigen", "--laplacian", "[" * 100_000, *EIGEN],
                              ["--laplacian", "nested too deeply"]),
    "struct-laplacian-duplicate-key": (["eigen", "--laplacian", '{"a": 1, "a": 2}', *EIGEN],
                                       ["--laplacian", "duplicate key 'a'"]),
}


def _check(capsys: pytest.CaptureFixture[str], argv: list[str], fragments: list[str],
           out: Path | None = None) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert "Traceback" not in captured.err + captured.out
    assert len(err.splitlines()) == 1, err
    assert len(err) < 1000, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)
    assert "np.float64" not in err and "Fraction(" not in err and "Decimal(" not in err
    if out is not None:
        assert not out.exists()


def _write(path: Path, content: str | bytes) -> Path:
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


#: The arguments each command needs besides --scenario and --out.
COMMAND_ARGS = {"simulate": [], "run": [], "montecarlo": ["--runs", "2", "--seed", "0"]}


@pytest.mark.parametrize("command", list(COMMAND_ARGS))
@pytest.mark.parametrize(("content", "fragments"), list(SCENARIO_CASES.values()),
                         ids=list(SCENARIO_CASES))
def test_bad_scenario(tmp_path, capsys, command, content, fragments):
    path = _write(tmp_path / "bad.toml", content)
    out = tmp_path / "out"
    _check(capsys, [command, "--scenario", str(path), "--out", str(out),
                    *COMMAND_ARGS[command]], fragments, out)


#: A [montecarlo] table (appended to the scenario) -> fragments of the message.
MONTECARLO_CASES = {
    "mc-distance-huge": ("distance = 1e300", ["montecarlo.distance", "limits.MAX_LENGTH",
                                              "1e+300"]),
    "mc-distance-401-digits": (f"distance = {DIGITS_401}", ["montecarlo.distance",
                                                           "(401 digits)"]),
    "mc-speed-exponent": ("speed = [0.1, 1e999999999]", ["montecarlo.speed[1]",
                                                          "decimal exponent"]),
    "mc-speed-not-pair": ("speed = [0.1]", ["montecarlo.speed", "range [lo, hi]"]),
    "mc-speed-reversed": ("speed = [0.5, 0.1]", ["montecarlo.speed", "lo <= hi"]),
    "mc-yaw-rate-huge": ("yaw_rate = [-1e9, 1]", ["montecarlo.yaw_rate[0]", "limits.MAX_RATE"]),
    "mc-abscissa-string": ("abscissa = ['a', 'b']", ["montecarlo.abscissa[0]",
                                                      "must be a number", "'a'"]),
    "mc-link-drop-negative": ("link_drop = -0.5", ["montecarlo.link_drop", "[0, 1]", "-0.5"]),
    "mc-tolerance-inf": ("tolerance = inf", ["montecarlo.tolerance", "finite"]),
    "mc-hold-too-long": ("hold = 300.0", ["montecarlo.hold", "simulation.duration", "300"]),
    "mc-speed-sign-unknown": ("speed_sign = 'negative'", ["montecarlo.speed_sign",
                                                          "'negative'"]),
    "mc-early-stop-string": ("early_stop = 'yes'", ["montecarlo.early_stop", "boolean"]),
    "mc-gains-k2-above-1": ("gains = { k2 = [0.5, 1.5] }", ["montecarlo.gains.k2[1]",
                                                             "0 < k2 <= 1", "1.5"]),
    "mc-gains-unknown": ("gains = { k9 = [1, 2] }", ["montecarlo.gains.k9",
                                                      "not a known key"]),
    "mc-gains-a-zero": ("gains = { a = [0, 2] }", ["montecarlo.gains.a[0]", "> 0"]),
    "mc-unknown-key": ("runs = 10", ["montecarlo.runs", "not a known key"]),
}


@pytest.mark.parametrize("command", ["simulate", "montecarlo"])
@pytest.mark.parametrize(("table", "fragments"), list(MONTECARLO_CASES.values()),
                         ids=list(MONTECARLO_CASES))
def test_bad_montecarlo_table(tmp_path, capsys, command, table, fragments):
    path = _write(tmp_path / "bad.toml", f"{BASE}\n[montecarlo]\n{table}\n")
    out = tmp_path / "out"
    _check(capsys, [command, "--scenario", str(path), "--out", str(out),
                    *COMMAND_ARGS[command]], fragments, out)


@pytest.mark.parametrize(("suffix", "content", "fragments"), list(GRAPH_CASES.values()),
                         ids=list(GRAPH_CASES))
def test_bad_graph_file(tmp_path, capsys, suffix, content, fragments):
    path = _write(tmp_path / f"g{suffix}", content)
    _check(capsys, ["eigen", "--graph", str(path), *EIGEN], [str(path), *fragments])


@pytest.mark.parametrize(("argv", "fragments"), list(ARGV_CASES.values()), ids=list(ARGV_CASES))
def test_bad_argument(capsys, argv, fragments):
    _check(capsys, argv, fragments)


# --------------------------------------------------------------------------- resources
def test_res_dev_zero_is_refused_without_reading_it_all(tmp_path, capsys):
    out = tmp_path / "out"
    _check(capsys, ["simulate", "--scenario", "/dev/zero", "--out", str(out)],
           ["'/dev/zero'", "limits.MAX_INPUT_BYTES"], out)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_res_a_huge_sparse_file_is_refused(tmp_path, capsys, suffix):
    path = tmp_path / f"huge{suffix}"
    with open(path, "wb") as stream:  # 1 GiB, sparse: no disk and nothing read
        stream.truncate(2**30)
    out = tmp_path / "out"
    if suffix == ".toml":
        _check(capsys, ["run", "--scenario", str(path), "--out", str(out)],
               [str(path), f"larger than {MAX_INPUT_BYTES} bytes", "1073741824 bytes"], out)
    else:
        _check(capsys, ["eigen", "--graph", str(path), *EIGEN],
               [str(path), "limits.MAX_INPUT_BYTES"])


def test_res_too_many_robots(tmp_path, monkeypatch, capsys):
    from cpfkit.simulation import scenario

    monkeypatch.setattr(scenario, "MAX_VEHICLES", 2)
    path = _write(tmp_path / "three.toml", BASE)
    out = tmp_path / "out"
    _check(capsys, ["simulate", "--scenario", str(path), "--out", str(out)],
           ["robots must list at most 2 robots", "limits.MAX_VEHICLES", "got 3"], out)


def test_res_graph_n_too_large(tmp_path, capsys):
    path = _write(tmp_path / "g.json", json.dumps({"n": 10**6, "edges": [[1, 2]]}))
    _check(capsys, ["eigen", "--graph", str(path), *EIGEN],
           ["graph.n", "limits.MAX_VEHICLES", "1000000"])


def test_res_laplacian_rows_bounded(monkeypatch):
    from cpfkit.graph import entries

    monkeypatch.setattr(entries, "MAX_VEHICLES", 2)
    with pytest.raises(GraphError, match=r"at most 2 rows \(limits.MAX_VEHICLES\), got 3"):
        parse_laplacian("[[0, 0, 0], [0, 0, 0], [0, 0, 0]]")


def test_res_directory_is_not_a_scenario(tmp_path, capsys):
    _check(capsys, ["simulate", "--scenario", str(tmp_path), "--out", str(tmp_path / "o")],
           ["cannot read scenario", str(tmp_path)], tmp_path / "o")


# --------------------------------------------------------------------------- properties
SCALARS = (st.none() | st.booleans() | st.integers() | st.integers(-10**500, 10**500)
           | st.floats() | st.text(max_size=20)
           | st.decimals(allow_nan=True, allow_infinity=True)
           | st.sampled_from(["1e999999999", "1/0", "-0", "1/1e999999", "9" * 600, "nan",
                              "circle", "line", "ccw", "paper", "smooth"]))
KEYS = st.sampled_from(["leader", "speed", "gains", "k1", "k2", "a", "b", "sigma", "delta",
                        "graph", "edges", "robots", "path", "type", "center", "radius",
                        "initial", "x", "v", "simulation", "dt", "duration", "n",
                        "adjacency", "laplacian", "description", "point", "heading",
                        "montecarlo", "distance", "yaw_rate", "abscissa", "link_drop",
                        "hold", "early_stop", "speed_sign", "tolerance"]) \
    | st.text(max_size=8)
DOCUMENTS = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=5)
                         | st.dictionaries(KEYS, inner, max_size=6), max_leaves=30)
ROOTS = st.dictionaries(KEYS, DOCUMENTS, max_size=6)
FAST = settings(max_examples=200, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def _only_documented(call, *args) -> None:
    try:
        call(*args)
    except CpfkitError:
        pass


def _scenario_from(doc: dict) -> None:
    base = {"leader": {"speed": 0.1}, "graph": {"edges": [[1, 2], [2, 1]]},
            "robots": [{"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
                        "initial": {"x": 0.0, "y": 1.0, "psi": 0.0, "v": 0.2}}] * 2,
            "simulation": {"dt": 0.01, "duration": 1.0}}
    parse_scenario({**base, **doc})


@FAST
@given(ROOTS)
def test_prop_random_documents_raise_only_documented_errors(doc):
    _only_documented(parse_scenario, doc)
    _only_documented(_scenario_from, doc)
    from cpfkit.graph.io import graph_from_document
    _only_documented(graph_from_document, doc)


SCENARIO_PATHS = st.sampled_from([
    ("leader", "speed"), ("gains",), ("gains", "k1"), ("gains", "k2"), ("gains", "a"),
    ("gains", "b"), ("gains", "sigma"), ("gains", "delta"), ("graph", "edges"),
    ("graph", "edges", 0), ("graph", "edges", 0, 1), ("robots",), ("robots", 0),
    ("robots", 0, "path"), ("robots", 0, "path", "type"), ("robots", 0, "path", "radius"),
    ("robots", 0, "path", "center"), ("robots", 0, "path", "direction"),
    ("robots", 0, "path", "start_angle"), ("robots", 1, "path", "heading"),
    ("robots", 1, "path", "point"), ("robots", 0, "initial", "x"), ("robots", 0, "initial", "v"),
    ("robots", 1, "initial", "s"), ("simulation", "dt"), ("simulation", "duration"),
    ("montecarlo",), ("montecarlo", "distance"), ("montecarlo", "speed"),
    ("montecarlo", "speed", 1), ("montecarlo", "speed_sign"), ("montecarlo", "yaw_rate"),
    ("montecarlo", "abscissa", 0), ("montecarlo", "link_drop"), ("montecarlo", "tolerance"),
    ("montecarlo", "hold"), ("montecarlo", "early_stop"), ("montecarlo", "gains"),
    ("montecarlo", "gains", "eps0"), ("montecarlo", "gains", "eps0", 0)])


def _valid_document() -> dict:
    return {"leader": {"speed": 0.1}, "gains": {"k1": 1.0, "sigma": "smooth", "delta": 0.05},
            "graph": {"edges": [[1, 2], [2, 1]]},
            "robots": [{"path": {"type": "circle", "center": [0.0, 0.0], "radius": 2.0},
                        "initial": {"x": 0.0, "y": -5.0, "psi": 0.0, "v": 0.2}},
                       {"path": {"type": "line", "point": [0.0, 0.0], "heading": 0.0},
                        "initial": {"x": 0.0, "y": 1.0, "psi": 0.0, "v": 0.2}}],
            "simulation": {"dt": 0.01, "duration": 1.0},
            "montecarlo": {"distance": 2.0, "speed": [0.1, 0.3], "speed_sign": "both",
                           "yaw_rate": [-0.1, 0.1], "abscissa": [0.0, 1.0], "link_drop": 0.1,
                           "tolerance": 1e-3, "hold": 0.5, "early_stop": True,
                           "gains": {"eps0": [0.1, 0.5]}}}


@FAST
@given(SCENARIO_PATHS, DOCUMENTS)
def test_prop_one_broken_value_raises_only_documented_errors(path, value):
    doc = _valid_document()
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    _only_documented(parse_scenario, doc)


@FAST
@given(DOCUMENTS)
def test_prop_random_strings_raise_only_documented_errors(doc):
    text = json.dumps(doc, default=str)
    _only_documented(parse_laplacian, text)
    _only_documented(parse_edges, text)
    _only_documented(parse_edges, ",".join(str(x) for x in (doc if isinstance(doc, list)
                                                             else [doc])))


@FAST
@given(st.binary(max_size=200) | DOCUMENTS.map(lambda d: json.dumps(d, default=str).encode()))
def test_prop_random_files_raise_only_documented_errors(tmp_path, data):
    for name, loader, error in (("s.toml", load_scenario, ScenarioError),
                                ("g.json", load_graph, GraphError),
                                ("g.toml", load_graph, GraphError)):
        path = tmp_path / name
        path.write_bytes(data)
        try:
            loader(path)
        except error:
            pass
        except CpfkitError:
            pass
