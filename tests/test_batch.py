"""Batched fleet kernels: the vector translation, agreement with the scalar C, lanes, traps.

The generic kernel runs the scalar code's arithmetic in vector lanes and must match
``cpf_fleet_run`` bit for bit; the AVX2 and AVX-512 kernels use libmvec's sin, cos and
atan2 and must stay within 1e-12 relative. A kernel this CPU lacks is skipped with
its reason.
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cpfkit.codegen.batch import (
    FIXED_INPUTS,
    FIXED_SLOT,
    KERNELS,
    WIDTHS,
    batch_sources,
    load_batch_library,
)
from cpfkit.codegen.package import library_sources
from cpfkit.codegen.vector import (
    VectorCodegenError,
    hoisted,
    interleaved_function,
    translate,
    vector_function,
    worker_body,
)
from cpfkit.errors import CodegenError
from cpfkit.simulation.c_backend import fleet_library
from cpfkit.simulation.scenario import Robot, Scenario, default_scenario, load_scenario
from cpfkit.symbolic.control_law import SmoothSigmaLaw
from cpfkit.symbolic.path import Circle, Line
from cpfkit.symbolic.path_family import CurveFamily
from cpfkit.symbolic.robot import robot_functions

STEPS = 1500

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def batch(build_cache):
    return load_batch_library(cache=str(build_cache))


def _kernel(batch, kernel):
    if not batch.supported(kernel):
        pytest.skip(f"this CPU does not run the {kernel} kernel")
    return kernel


def _replicas(count: int, seed: int = 0, scenario=None):
    scenario = scenario or default_scenario()
    fleet = scenario.fleet_data()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        initial = np.array(fleet.initial, dtype=float)
        initial[:, :2] += rng.normal(scale=1.5, size=(fleet.n, 2))
        initial[:, 2] += rng.uniform(-np.pi, np.pi, size=fleet.n)
        initial[:, 3] = rng.uniform(0.05, 0.6, size=fleet.n)
        out.append(dataclasses.replace(fleet, initial=initial))
    return scenario, out


def _scalar(scenario, fleets, steps, build_cache):
    library = fleet_library(scenario.law, scenario.fleet_data().family, build_cache)
    finals = []
    for fleet in fleets:
        session = library.session(fleet)
        out = np.empty((steps, fleet.n, 7))
        session.run(np.array(fleet.initial, dtype=float), steps, out)
        finals.append(out[-1])
    return np.array(finals)


# ------------------------------------------------------------------ the translation
def test_every_function_of_the_default_law_translates():
    code = library_sources().files["cpf_gen.c"]
    for name in ("cpf_gen_rhs", "cpf_gen_xi", "cpf_gen_controller", "cpf_gen_lyapunov"):
        text = vector_function(worker_body(code, name), "v")
        assert "casadi_" not in text.replace("casadi_real", "")  # no scalar call is left
        assert "sin(" not in text.replace("cpfv_sin(", "")


@pytest.mark.parametrize("line", ["a0=tan(a1);", "a0=casadi_f5(arg, res, iw, w, 0);",
                                  "for (i=0; i<3; ++i) a0+=a1;", "a0=fmin(a1,a2);"])
def test_the_generator_refuses_what_it_cannot_map(line):
    with pytest.raises(VectorCodegenError, match="has no vector form"):
        vector_function(["casadi_real a0, a1, a2;", line], "demo")


def test_a_curve_familys_code_is_refused_by_name():
    scenario = load_scenario(EXAMPLES / "figure_eight.toml")
    family = scenario.family
    assert isinstance(family, CurveFamily)
    with pytest.raises(VectorCodegenError, match=r"cpfv_rhs, statement .* has no vector form"):
        batch_sources(scenario.law, family)


# ------------------------------------------------------------------ agreement
def test_the_generic_kernel_is_the_scalar_code_bit_for_bit(batch, build_cache):
    scenario, fleets = _replicas(8)
    reference = _scalar(scenario, fleets, STEPS, build_cache)
    got = np.concatenate([batch.run("generic", fleets[k:k + 4], STEPS)[0] for k in (0, 4)])
    assert np.array_equal(got, reference)


@pytest.mark.parametrize("kernel", ["avx2", "avx512"])
def test_the_vector_kernels_agree_with_the_scalar_code(batch, kernel, build_cache):
    kernel = _kernel(batch, kernel)
    scenario, fleets = _replicas(8, seed=1)
    reference = _scalar(scenario, fleets, STEPS, build_cache)
    width = WIDTHS[kernel]
    got = np.concatenate([batch.run(kernel, fleets[k:k + width], STEPS)[0]
                          for k in range(0, 8, width)])
    relative = np.abs(got - reference) / np.maximum(np.abs(reference), 1.0)
    assert np.all(np.isfinite(got)) and relative.max() < 1e-12


@pytest.mark.parametrize("kernel", KERNELS)
def test_a_lane_never_changes_a_replicas_numbers(batch, kernel):
    kernel = _kernel(batch, kernel)
    width = WIDTHS[kernel]
    _scenario, fleets = _replicas(width, seed=2)
    forward = batch.run(kernel, fleets, 300)[0]
    backward = batch.run(kernel, fleets[::-1], 300)[0][::-1]
    alone = np.concatenate([batch.run(kernel, [f], 300)[0] for f in fleets[:2]])  # padded
    assert np.array_equal(forward, backward)
    assert np.array_equal(forward[:2], alone)


def test_each_lane_runs_its_own_graph(batch, build_cache):
    scenario, fleets = _replicas(4, seed=3)
    dropped = dataclasses.replace(scenario, graph=scenario.graph.without_edge(0))
    fleets[1] = dataclasses.replace(dropped.fleet_data(), initial=fleets[1].initial)
    reference = np.concatenate([_scalar(scenario, [fleets[0]], 400, build_cache),
                                _scalar(dropped, [fleets[1]], 400, build_cache)])
    assert np.array_equal(batch.run("generic", fleets[:2], 400)[0], reference)


def _mixed_fleet(n: int, seed: int):
    """n robots on lines and circles, a directed ring (none for n = 1), random starts."""
    rng = np.random.default_rng(seed)
    paths = [Line(point=(0.0, 1.5 * i), heading=0.3 * i) if i % 2 else
             Circle(radius=2.0 + 0.3 * i) for i in range(n)]
    robots = [Robot(paths[i], x=float(rng.normal()), y=float(rng.normal()) - 3.0,
                    psi=float(rng.uniform(-np.pi, np.pi)), v=float(rng.uniform(0.05, 0.6)))
              for i in range(n)]
    edges = [[i + 1, (i + 1) % n + 1] for i in range(n)] if n > 1 else []
    return Scenario(robots, edges, duration=10.0)


def _own_gains(fleets, seed: int):
    """Each replica with gains and a leader of its own, the leader accelerating (v_L_dot is
    not 0): every value the kernels hoist differs from lane to lane."""
    rng = np.random.default_rng(seed)
    low, high = [0.5, 0.3, 0.5, 1.0, 0.2, 1.0, 0.5], [2.0, 0.9, 2.0, 3.0, 0.8, 3.0, 1.5]
    return [dataclasses.replace(f, gains=rng.uniform(low, high),
                                leader=np.array([rng.uniform(0.05, 0.3), rng.uniform(-0.05, 0.05)]))
            for f in fleets]


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 7, 8])
def test_every_grouping_of_the_robots_gives_the_scalar_numbers(batch, build_cache, n):
    """The closed loops run interleaved in groups of 2 or 3 robots, the last 4 in groups
    of 2 (n = 1: one group of 1; 3: of 3; 4: 2 + 2; 5, 7, 8: both sizes; 6: 3 + 3 with
    AVX2, 2 + 2 + 2 otherwise), with gains and a leader of each replica's own: every robot
    gets the numbers of the scalar code, bit for bit in the generic kernel over 400 steps,
    and within 1e-12 relative with libmvec over 100. (libmvec's last bits grow along a run:
    on n = 5, from 3.5e-15 after 10 steps to 1.1e-13 after 100 and 1.8e-12 after 400, in a
    replica with eps0 = 0.2; a wrong grouping or hoisted value is off by far more.)"""
    scenario = _mixed_fleet(n, seed=n)
    _scenario, fleets = _replicas(8, seed=10 + n, scenario=scenario)
    fleets = _own_gains(fleets, seed=20 + n)
    for kernel in batch.kernels():
        steps = 400 if kernel == "generic" else 100
        reference = _scalar(scenario, fleets, steps, build_cache)
        width = WIDTHS[kernel]
        got = np.concatenate([batch.run(kernel, fleets[k:k + width], steps)[0]
                              for k in range(0, 8, width)])
        if kernel == "generic":
            assert np.array_equal(got, reference)
        else:
            relative = np.abs(got - reference) / np.maximum(np.abs(reference), 1.0)
            assert np.all(np.isfinite(got)) and relative.max() < 1e-12, kernel


#: The vector operations as numpy reads them, lane by lane (the kernel's definitions).
_NUMPY_OPS = {
    "cpfv_set": np.float64, "cpfv_sin": np.sin, "cpfv_cos": np.cos, "cpfv_sqrt": np.sqrt,
    "cpfv_ceil": np.ceil, "cpfv_fabs": np.abs, "cpfv_sq": lambda x: x * x,
    "cpfv_sign": np.sign, "cpfv_atan2": np.arctan2, "cpfv_hypot": np.hypot,
    "cpfv_lt": lambda a, b: (a < b) * 1.0, "cpfv_le": lambda a, b: (a <= b) * 1.0,
    "cpfv_gt": lambda a, b: (a > b) * 1.0, "cpfv_ge": lambda a, b: (a >= b) * 1.0,
    "cpfv_eq": lambda a, b: (a == b) * 1.0, "cpfv_ne": lambda a, b: (a != b) * 1.0,
    "cpfv_not": lambda a: (a == 0) * 1.0, "cpfv_and": lambda a, b: ((a != 0) & (b != 0)) * 1.0,
    "cpfv_or": lambda a, b: ((a != 0) | (b != 0)) * 1.0,
    "cpfv_select": lambda c, x, y: np.where(c != 0, x, y)}


def _evaluate(statements, **args):
    """Run translated statements in numpy: ``args`` name each ``arg_q`` (a list of input
    arrays); returns each ``res_q`` written (a dict of (i, j) -> values)."""
    space = {**_NUMPY_OPS, **args}
    out = {name.replace("arg", "res"): {} for name in args}
    for name, written in out.items():
        space[name] = _Written(written)
    with np.errstate(all="ignore"):
        for statement in statements:
            if not statement.startswith("cpfv ") and statement not in ("(void)arg;",):
                exec(statement.rstrip(";"), space)
    return out


class _Written:
    """``res[i][j] = value`` records ``(i, j) -> value``."""

    def __init__(self, into):
        self.into = into

    def __getitem__(self, i):
        into = self.into

        class _Row:
            def __setitem__(self, j, value):
                into[(i, j)] = np.broadcast_to(value, (SAMPLES,)).copy()
        return _Row()


SAMPLES = 500


def _inputs(rng):
    """M random inputs of the robot Functions: state, path, gains, leader, lxi."""
    state = [rng.uniform(-5, 5, SAMPLES), rng.uniform(-5, 5, SAMPLES),
             rng.uniform(-np.pi, np.pi, SAMPLES), rng.uniform(-1, 1, SAMPLES),
             rng.uniform(-2, 2, SAMPLES), rng.uniform(-5, 5, SAMPLES),
             rng.uniform(-5, 5, SAMPLES)]
    radius = rng.uniform(0.5, 5, SAMPLES)
    kappa = np.where(rng.random(SAMPLES) < 0.5, 0.0, rng.choice([-1, 1], SAMPLES) / radius)
    path = [rng.uniform(-2, 2, SAMPLES), rng.uniform(-2, 2, SAMPLES),
            rng.uniform(-np.pi, np.pi, SAMPLES), kappa, np.where(kappa == 0, 1.0, radius)]
    gains = [rng.uniform(lo, hi, SAMPLES) for lo, hi in
             ((0.5, 2), (0.3, 0.9), (0.5, 2), (1, 3), (0.2, 0.8), (1, 3), (0.5, 1.5))]
    leader = [rng.uniform(0.05, 0.3, SAMPLES), rng.uniform(-0.05, 0.05, SAMPLES)]
    return [state, path, gains, leader, [rng.uniform(-1, 1, SAMPLES)]]


@pytest.mark.parametrize("name", ["rhs", "controller", "lyapunov"])
def test_hoisting_and_interleaving_keep_every_value(name):
    """Run in numpy, the statements of each Function give, at 500 random inputs, the same
    bits as their fixed part then the rest (reading the fixed values from arg[5]), and as
    two of the rest interleaved; the fixed part reads the path, gains and leader alone."""
    code = library_sources().files["cpf_gen.c"]
    body = translate(worker_body(code, f"cpf_gen_{name}"), name)
    pre, main, count = hoisted(body, FIXED_INPUTS, FIXED_SLOT)
    rng = np.random.default_rng(3)
    inputs, other = _inputs(rng), _inputs(rng)
    whole = _evaluate(body.statements, arg=inputs)["res"]
    for hidden in (0, 4):  # the state and (L xi)_i: the fixed part never reads them
        blind = list(inputs)
        blind[hidden] = None
        fixed = _evaluate(pre.statements, arg=blind)["res"]
    assert sorted(fixed) == [(0, k) for k in range(count)] and count > 0
    values = [fixed[(0, k)] for k in range(count)]
    split = _evaluate(main.statements, arg=[*inputs, values])["res"]
    assert whole.keys() == split.keys() and len(main.statements) < len(body.statements)
    for key, want in whole.items():
        assert np.array_equal(split[key], want, equal_nan=True), key
    other_values = [_evaluate(pre.statements, arg=other)["res"][(0, k)] for k in range(count)]
    text = interleaved_function([main, main], "v")
    paired = _evaluate([line.strip() for line in text.splitlines()[1:-1]],
                       arg_0=[*inputs, values], arg_1=[*other, other_values])
    alone = _evaluate(body.statements, arg=other)["res"]
    for key in whole:
        assert np.array_equal(paired["res_0"][key], whole[key], equal_nan=True)
        assert np.array_equal(paired["res_1"][key], alone[key], equal_nan=True)


def test_the_hoisted_values_have_a_slot_of_their_own():
    body = translate(["casadi_real a0;", "a0=arg[5][0];", "res[0][0]=a0;"], "demo")
    with pytest.raises(VectorCodegenError, match=r"arg\[5\], for the hoisted values, is an "
                                                 "input"):
        hoisted(body, FIXED_INPUTS, FIXED_SLOT)


def test_interleaving_keeps_each_bodys_statements_in_order():
    code = library_sources().files["cpf_gen.c"]
    rhs = translate(worker_body(code, "cpf_gen_rhs"), "rhs")
    lyapunov = translate(worker_body(code, "cpf_gen_lyapunov"), "lyapunov")
    text = interleaved_function([rhs, lyapunov, rhs], "v")
    lines = [line.strip() for line in text.splitlines()[1:-1]]
    for q, body in enumerate((rhs, lyapunov, rhs)):
        own = [line for line in lines if re.search(rf"\b(arg|res|a\d+)_{q}\b", line)
               and not line.startswith("cpfv ")]
        assert len(own) == sum(not s.startswith("cpfv ") for s in body.statements)
        assert [re.sub(rf"_{q}\b", "", line) for line in own] == \
            [s for s in body.statements if not s.startswith("cpfv ")]


def test_the_smooth_sigma_has_its_own_vector_code(build_cache):
    law = SmoothSigmaLaw(0.05)
    scenario = default_scenario().with_law("smooth", 0.05)
    smooth = load_batch_library(law, cache=str(build_cache))
    _s, fleets = _replicas(4, seed=4, scenario=scenario)
    reference = _scalar(scenario, fleets, 400, build_cache)
    assert np.array_equal(smooth.run("generic", fleets, 400)[0], reference)


def test_the_trajectory_is_every_step(batch):
    _scenario, fleets = _replicas(2, seed=5)
    final, trajectory = batch.run("generic", fleets, 50, trajectory=True)
    assert trajectory.shape == (50, 2, 3, 7)
    assert np.array_equal(trajectory[-1], final)
    assert np.array_equal(batch.run("generic", fleets, 20)[0], trajectory[19])


# ------------------------------------------------------------------ floating-point traps
TRAPS = textwrap.dedent("""
    import ctypes, sys
    import numpy as np
    from cpfkit.codegen.batch import load_batch_library
    kernel, cache = sys.argv[1], sys.argv[2]
    lib = load_batch_library(cache=cache)
    rng = np.random.default_rng(7)
    m = 100_000
    # valid states on lines y = 0 (heading 0) and on circles, and the known edges
    states = np.zeros((m, 7))
    states[:, 0] = rng.uniform(-50, 50, m)
    states[:, 1] = rng.uniform(-20, 20, m)
    states[:, 2] = rng.uniform(-np.pi, np.pi, m)
    states[:, 3] = rng.choice([-1, 1], m) * rng.uniform(1e-3, 3, m)
    states[:, 4] = rng.uniform(-2, 2, m)
    states[:, 5] = rng.uniform(-50, 50, m)
    states[:, 6] = states[:, 5]
    paths = np.zeros((m, 5)); paths[:, 4] = 1.0
    circle = rng.random(m) < 0.5
    radius = rng.uniform(0.5, 10, m)
    paths[circle, 3] = rng.choice([-1, 1], circle.sum()) / radius[circle]
    paths[circle, 4] = radius[circle]
    edge = np.arange(m) % 10
    states[edge == 0, 1] = 0.0                      # y_e = 0
    states[edge == 1, 1] = rng.choice([-1, 1], (edge == 1).sum()) * 1e12   # huge |y_e|
    states[edge == 2, 2] = np.pi                    # psi_e = pi
    states[edge == 3, 2] = -np.pi + 1e-15
    for e in (0, 1, 2, 3):
        states[edge == e, 5] = states[edge == e, 0]  # x_e = 0 on the line
        paths[edge == e] = [0, 0, 0, 0, 1]
    gains = np.tile([1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0], (m, 1))
    leader = np.tile([0.1, 0.0], (m, 1))
    lxi = rng.uniform(-1, 1, (m, 1))
    # psi_e = sigma(y_e): the removable singularity of Delta
    from cpfkit.symbolic.functions import law_function
    ye = rng.uniform(-3, 3, 2000)
    sigma = np.asarray(law_function()(y_e=ye, x_e=0, psi_e=0, v=0.5, r=0, s=0, F=0, c_c=0,
                       k1=1, k2=0.8, k3=1, k4=2, eps0=0.5)["sigma"]).ravel()
    rows = slice(m - 2000, m)
    states[rows] = 0.0
    states[rows, 1] = ye; states[rows, 2] = sigma; states[rows, 3] = 0.5
    paths[rows] = [0, 0, 0, 0, 1]
    libm = ctypes.CDLL("libm.so.6")
    traps = 0x01 | 0x04 | 0x08  # FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW (x86-64)
    libm.feenableexcept(traps)  # the packing around the call copies, it computes nothing
    out = lib.rhs(kernel, states, paths, gains, leader, lxi)
    libm.fedisableexcept(traps)
    assert out.shape == (m, 7)
    assert np.all(np.isfinite(out)), "non-finite output"
    # a campaign's chunk: integrated, its outputs checked and its steps judged, all in C
    from cpfkit.codegen.batch import WIDTHS
    from cpfkit.simulation.scenario import default_scenario
    fleet = default_scenario().fleet_data()
    width, steps = WIDTHS[kernel], 400
    prepared = lib.prepare(kernel, [fleet] * width)
    current = np.ascontiguousarray(np.repeat(np.asarray(fleet.initial)[..., None], width, -1))
    traj = np.empty((steps, fleet.n, 7, width))
    outs = [np.empty((steps, fleet.n, f, width)) for f in (3, 5, 2)]
    flags = [np.empty((steps, width), dtype=bool) for _ in range(3)]
    libm.feenableexcept(traps)
    lib.run_into(prepared, steps, current, traj)
    lib.checked_outputs_into(prepared, traj, *outs, 1e-3, *flags)
    judged = lib.judge_steps(kernel, traj, *outs, True, 1e-12, 1e-9)
    libm.fedisableexcept(traps)
    assert flags[0].all() and flags[1].all() and np.isfinite(judged[3]).all()
    print("no trap", out.size, traj.size)
""")


@pytest.mark.parametrize("kernel", KERNELS)
def test_no_floating_point_trap_on_random_states_and_edges(batch, kernel, build_cache):
    kernel = _kernel(batch, kernel)
    run = subprocess.run([sys.executable, "-c", TRAPS, kernel, str(build_cache)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert run.stdout.startswith("no trap")


SANITIZED = textwrap.dedent("""
    import ctypes, sys
    import numpy as np
    lib = ctypes.CDLL(sys.argv[1])
    data = np.load(sys.argv[2])
    class Fleet(ctypes.Structure):
        _fields_ = [("n", ctypes.c_int), ("paths", ctypes.POINTER(ctypes.c_double)),
                    ("gains", ctypes.POINTER(ctypes.c_double)),
                    ("leader", ctypes.POINTER(ctypes.c_double)),
                    ("nbr_start", ctypes.POINTER(ctypes.c_int)),
                    ("nbr", ctypes.POINTER(ctypes.c_int)),
                    ("mask", ctypes.POINTER(ctypes.c_double))]
    d = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    i = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_int))
    lib.cpf_batch_run.argtypes = [ctypes.c_int, ctypes.POINTER(Fleet), ctypes.c_double,
                                  ctypes.c_long, ctypes.POINTER(ctypes.c_double),
                                  ctypes.POINTER(ctypes.c_double)]
    for kernel, width in ((0, 4), (1, 4), (2, 8)):
        if not lib.cpf_batch_supported(kernel):
            continue
        arrays = {k: np.ascontiguousarray(np.repeat(data[k][..., :1], width, axis=-1))
                  for k in ("paths", "gains", "leader", "mask", "states")}
        start = np.ascontiguousarray(data["start"], dtype=np.intc)
        nbr = np.ascontiguousarray(data["nbr"], dtype=np.intc)
        fleet = Fleet(int(data["n"]), d(arrays["paths"]), d(arrays["gains"]),
                      d(arrays["leader"]), i(start), i(nbr), d(arrays["mask"]))
        traj = np.empty((50,) + arrays["states"].shape)
        rc = lib.cpf_batch_run(kernel, ctypes.byref(fleet), 0.01, 50, d(arrays["states"]),
                               d(traj))
        assert rc == 0 and np.all(np.isfinite(traj))
        n = int(data["n"])
        outs = [np.empty((50, n, f, width)) for f in (3, 5, 2)]
        flags = [np.empty((50, width), dtype=np.uint8) for _ in range(3)]
        u = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_ubyte))
        rc = lib.cpf_batch_outputs_checked(kernel, ctypes.byref(fleet), ctypes.c_long(50),
                                           d(traj), *map(d, outs), ctypes.c_double(1e-3),
                                           *map(u, flags))
        assert rc == 0 and flags[0].all()
        steps = [np.empty((49, 2, width)), np.empty((50, width), dtype=np.int64),
                 np.empty((49, width), dtype=np.int64), np.empty((50, 2, width))]
        q = lambda a: a.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))
        rc = lib.cpf_batch_judge(kernel, ctypes.c_long(50), n, d(traj), *map(d, outs), 1,
                                 ctypes.c_double(1e-12), ctypes.c_double(1e-9), d(steps[0]),
                                 q(steps[1]), q(steps[2]), d(steps[3]))
        assert rc == 0 and np.all(np.isfinite(steps[3]))
    print("clean")
""")


def test_the_kernels_are_clean_under_asan_and_ubsan(tmp_path):
    import os

    from cpfkit.codegen.batch import build_batch_library

    libs = [subprocess.run(["gcc", f"-print-file-name={name}"], capture_output=True,
                           text=True).stdout.strip() for name in ("libasan.so", "libubsan.so")]
    if not all(os.path.isabs(p) and os.path.exists(p) for p in libs):
        pytest.skip("gcc has no ASan/UBSan runtime here")
    path = build_batch_library(cache=tmp_path / "cache",
                               extra_flags=("-fsanitize=address,undefined",
                                            "-fno-sanitize-recover=all", "-g"))
    fleet = default_scenario().fleet_data()
    start, index = fleet.csr()
    np.savez(tmp_path / "fleet.npz", n=fleet.n,
             paths=np.asarray(fleet.paths, dtype=float)[..., None],
             gains=np.asarray(fleet.gains, dtype=float)[..., None],
             leader=np.asarray(fleet.leader, dtype=float)[..., None],
             mask=np.ones((len(index), 1)), states=np.asarray(fleet.initial, dtype=float)[
                 ..., None], start=np.asarray(start), nbr=np.asarray(index))
    env = {**os.environ, "LD_PRELOAD": " ".join(libs), "ASAN_OPTIONS": "detect_leaks=0"}
    run = subprocess.run([sys.executable, "-c", SANITIZED, str(path), str(tmp_path / "fleet.npz")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.strip() == "clean"


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_outputs_are_those_of_the_scalar_code(batch, kernel, build_cache):
    kernel = _kernel(batch, kernel)
    width = WIDTHS[kernel]
    scenario, fleets = _replicas(width, seed=6)
    _final, trajectory = batch.run(kernel, fleets, 200, trajectory=True)
    samples = np.moveaxis(trajectory, 1, 0)  # (lanes, count, n, NX)
    control, diagnostics, lyapunov = batch.outputs(kernel, fleets, samples)
    library = fleet_library(scenario.law, scenario.fleet_data().family, build_cache)
    for lane, fleet in enumerate(fleets):
        session = library.session(fleet)
        u, d = session.outputs(np.ascontiguousarray(samples[lane]))
        v = session.lyapunov(np.ascontiguousarray(samples[lane]))
        for got, want in ((control[lane], u), (diagnostics[lane], d), (lyapunov[lane], v)):
            if kernel == "generic":
                assert np.array_equal(got, want)
            else:
                assert np.max(np.abs(got - want) / np.maximum(np.abs(want), 1.0)) < 1e-12


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_outputs_asked_alone_are_those_asked_together(batch, kernel):
    """cpf_batch_outputs with only the controls (and diagnostics), or only V and V2, gives
    the bits of the call asking for all three (which interleaves the two Functions)."""
    kernel = _kernel(batch, kernel)
    width = WIDTHS[kernel]
    _scenario, fleets = _replicas(width, seed=8)
    fleets = _own_gains(fleets, seed=9)
    prepared = batch.prepare(kernel, fleets)
    _final, trajectory = batch.run(kernel, fleets, 50, trajectory=True)
    states = _lane_last(trajectory)
    count, n = states.shape[:2]
    full = [np.zeros((count, n, k, width)) for k in (3, 5, 2)]
    batch.outputs_into(prepared, states, *full)
    alone = [np.full((count, n, k, width), np.nan) for k in (3, 5, 2)]

    def pointer(a):
        return None if a is None else a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    for asked in ((alone[0], alone[1], None), (alone[0], None, None), (None, None, alone[2])):
        rc = batch.lib.cpf_batch_outputs(prepared.kernel, ctypes.byref(prepared.fleet), count,
                                         pointer(states), *(pointer(a) for a in asked))
        assert rc == 0
    for got, want in zip(alone, full, strict=True):
        assert np.array_equal(got, want)


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_rhs_entry_point_is_casadis_closed_loop(batch, kernel):
    """cpf_batch_rhs (the closed loop at M points, its fixed part computed per point) against
    CasADi's own evaluation of the rhs Function, at random states, paths, gains and leaders."""
    kernel = _kernel(batch, kernel)
    args = [np.array(a).T for a in _inputs(np.random.default_rng(4))]  # (M, size) each
    got = batch.rhs(kernel, *args)
    rhs = robot_functions()["rhs"].map(SAMPLES)
    want = np.asarray(rhs(*(a.T for a in args))).T
    assert np.all(np.isfinite(want))
    relative = np.abs(got - want) / np.maximum(np.abs(want), 1.0)
    assert relative.max() < 1e-13


# ------------------------------------------------------------------ what check_batch reads
def _lane_last(trajectory: np.ndarray) -> np.ndarray:
    """(count, lanes, n, NX) samples as (count, n, NX, W), C-contiguous."""
    return np.ascontiguousarray(np.moveaxis(trajectory, 1, -1))


def _numpy_flags(states, control, diags, lyap, edges, mask, tolerance):
    """The flags of ``cpf_batch_outputs_checked`` as numpy computes them (lane last)."""
    finite = (np.all(np.isfinite(states), axis=(1, 2)) & np.all(np.isfinite(control), axis=(1, 2))
              & np.all(np.isfinite(diags), axis=(1, 2)))
    below = np.all(np.abs(diags[:, :, [0, 1, 2, 4], :]) < tolerance, axis=(1, 2))
    xi = diags[:, :, 3, :]
    links = np.abs(xi[:, edges[:, 0], :] - xi[:, edges[:, 1], :]) < tolerance
    return (finite, np.all(np.isfinite(lyap), axis=(1, 2)),
            below & np.all(links | (mask[None] == 0), axis=1))


@pytest.mark.parametrize("kernel", KERNELS)
def test_the_checked_outputs_flag_what_numpy_flags(batch, kernel):
    kernel = _kernel(batch, kernel)
    width = WIDTHS[kernel]
    scenario, fleets = _replicas(width, seed=8)
    dropped = dataclasses.replace(scenario, graph=scenario.graph.without_edge(0))
    fleets[1] = dataclasses.replace(dropped.fleet_data(), initial=fleets[1].initial)
    states = _lane_last(batch.run(kernel, fleets, 300, trajectory=True)[1])
    rng = np.random.default_rng(9)
    for value in (np.nan, np.inf, -np.inf):  # samples that are not finite
        at = tuple(rng.integers(0, size) for size in states.shape)
        states[at] = value
    prepared = batch.prepare(kernel, fleets)
    count, n, _, _ = states.shape
    control, diags, lyap = (np.empty((count, n, f, width)) for f in (3, 5, 2))
    with np.errstate(all="ignore"):
        batch.outputs_into(prepared, states, control, diags, lyap)
    outputs = (control.copy(), diags.copy(), lyap.copy())
    edges, mask = prepared.edges, prepared.mask
    assert np.any(mask == 0)  # a lane without an edge of the union
    xi = diags[:, :, 3, :]
    at = tuple(np.argwhere(np.all(np.isfinite(diags), axis=(1, 2)))[0])  # a finite sample
    largest = np.max(np.abs(diags[at[0], :, [0, 1, 2, 4], at[1]]))  # its largest error
    link = abs(xi[200, edges[0, 0], 3] - xi[200, edges[0, 1], 3])
    flags = {}
    for tolerance in (largest, np.nextafter(largest, np.inf), link, 0.5, 1e3):
        finite, finite_v, below = (np.empty((count, width), dtype=bool) for _ in range(3))
        with np.errstate(all="ignore"):
            batch.checked_outputs_into(prepared, states, control, diags, lyap, tolerance,
                                       finite, finite_v, below)
            want = _numpy_flags(states, control, diags, lyap, edges, mask, tolerance)
        assert all(np.array_equal(a, b, equal_nan=True)
                   for a, b in zip((control, diags, lyap), outputs, strict=True))
        for got, expected in zip((finite, finite_v, below), want, strict=True):
            assert np.array_equal(got, expected)
        flags[tolerance] = below
    # an error exactly at the tolerance is not below it, and one ulp above it is
    assert not flags[largest][at] and flags[np.nextafter(largest, np.inf)][at]
    assert flags[1e3].any() and not flags[0.5].all() and not finite.all() and finite.any()


def _numpy_steps(states, control, diags, lyap, paper):
    """What ``cpf_batch_judge`` gives, as ``run_check.judge_run`` computes it with numpy."""
    from cpfkit.simulation.run_check import judged_steps, lyapunov_slack, psi_e_wraps

    v = states[:, :, 3]
    sign = np.sign(v)
    wraps = psi_e_wraps(diags[:, :, 2])
    keep = judged_steps(v, diags[:, :, 2], diags[:, :, 1], paper)
    rise = (lyap[1:] - lyap[:-1]) / lyapunov_slack(lyap[:-1])
    rise = np.where(keep[:, :, None], np.where(np.isnan(rise), np.inf, rise), -np.inf)
    a, b = v[:-1], v[1:]
    crossings = np.concatenate([np.sum(sign[:1] == 0, axis=1),
                                np.sum((sign[1:] != sign[:-1]) & ((b == 0) | (a != 0)), axis=1)])
    peaks = np.abs(control[:, :, :2])
    return (rise.max(axis=1), crossings, np.sum(wraps, axis=1),
            np.where(np.isfinite(peaks), peaks, -np.inf).max(axis=1))


def test_the_c_judging_refuses_arrays_of_another_shape(batch):
    kernel = _kernel(batch, "generic")
    width = WIDTHS[kernel]
    arrays = [np.zeros((5, 2, f, width + 4)) for f in (7, 3, 5, 2)]
    with pytest.raises(CodegenError, match=r"samples must have 4 lanes"):
        batch.judge_steps(kernel, *arrays, True, 1e-12, 1e-9)
    arrays = [np.zeros((5, 2, f, width)) for f in (7, 3, 5, 2)]
    arrays[2] = np.zeros((5, 2, 5, 2 * width))[..., ::2]
    with pytest.raises(CodegenError, match=r"diagnostics must be a C-contiguous float64"):
        batch.judge_steps(kernel, *arrays, True, 1e-12, 1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("paper", [True, False])
def test_the_judged_steps_are_numpys(batch, kernel, paper):
    from cpfkit.simulation.run_check import LYAPUNOV_ATOL, LYAPUNOV_RTOL

    kernel = _kernel(batch, kernel)
    width = WIDTHS[kernel]
    rng = np.random.default_rng(10)
    count, n = 400, 3
    states, control, diags, lyap = (rng.normal(size=(count, n, f, width)) for f in (7, 3, 5, 2))
    odd = np.array([0.0, -0.0, np.nan, np.inf, -np.inf])
    states[:, :, 3] = rng.choice([-1.0, 1.0, 0.0, -0.0, np.nan], size=(count, n, width),
                                 p=[0.45, 0.45, 0.04, 0.03, 0.03]) * rng.uniform(0.1, 1, (
                                     count, n, width))
    diags[:, :, 2] *= 3.0  # some steps of psi_e over pi
    diags[:, :, 1] = rng.choice([-1.0, 1.0, 0.0], size=(count, n, width)) * rng.random(
        (count, n, width))
    lyap = np.abs(lyap) * 1e-10  # rises around the slack
    for a in (control, diags, lyap):
        flat = a.reshape(-1)
        flat[rng.integers(0, flat.size, 40)] = rng.choice(odd, 40)
    lyap[5:7] = lyap[4]  # steps with no rise
    got = batch.judge_steps(kernel, states, control, diags, lyap, paper, LYAPUNOV_ATOL,
                            LYAPUNOV_RTOL)
    with np.errstate(all="ignore"):
        want = _numpy_steps(states, control, diags, lyap, paper)
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape and np.array_equal(g, w)
    rise, crossings, wraps, peaks = got
    assert np.isinf(rise).any() and np.isfinite(rise).any() and crossings.any() and wraps.any()
    assert not np.isnan(peaks).any() and np.isfinite(peaks).any()
