"""The board firmware of ``cpfkit codegen --board``: its description, inputs, harness and run.

The harness's logic runs on the host too (with stdio in place of semihosting), so
that PASS, FAIL and the mutations are tested on every machine. The firmware
itself is built with arm-none-eabi-gcc and run under qemu-system-arm when they are
installed (``.ci/run`` installs them and sets ``CPFKIT_REQUIRE_BOARD=1``, which
turns a missing tool into a failure instead of a skip).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cpfkit.cli.codegen import board_choices
from cpfkit.codegen.board import board_names, load_board, parse_board
from cpfkit.codegen.check_cases import BOUNDS, CHECK_COUNT, KINDS, check_cases
from cpfkit.codegen.package import generate_package, write_package
from cpfkit.errors import CodegenError
from cpfkit.simulation.scenario import default_scenario
from cpfkit.symbolic.control_law import SmoothSigmaLaw
from cpfkit.symbolic.functions import controller_function, evaluate

BOARD = "mps2-an386"
TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-objdump", "qemu-system-arm")


def _missing() -> list[str]:
    missing = [tool for tool in TOOLS if shutil.which(tool) is None]
    if "arm-none-eabi-gcc" not in missing:  # newlib is only recommended by the compiler
        libm = subprocess.run(["arm-none-eabi-gcc", *load_board(BOARD).cpu_flags,
                               "-print-file-name=libm.a"], capture_output=True, text=True)
        if not os.path.isabs(libm.stdout.strip()):
            missing.append("newlib (libm.a)")
    return missing


MISSING = _missing()
REQUIRED = os.environ.get("CPFKIT_REQUIRE_BOARD") == "1"
#: 2 pi, the period of the heading wrap in the controller (the mutated constant).
TWO_PI = "6.2831853071795862e+00f"

needs_tools = pytest.mark.skipif(
    bool(MISSING) and not REQUIRED,
    reason=f"{', '.join(MISSING)} not installed (Debian packages gcc-arm-none-eabi, "
           "libnewlib-arm-none-eabi, qemu-system-arm)")


def make(folder: Path, target: str, *extra: str, timeout: float = 300.0
         ) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["make", "-s", "-C", str(folder), target, *extra],
                          capture_output=True, text=True, timeout=timeout)


def write(tmp: Path, precision: str = "float", **kwargs: object) -> Path:
    write_package(generate_package(default_scenario(), precision, board=BOARD, **kwargs), tmp)
    return tmp


@pytest.fixture(scope="module")
def float_package(tmp_path_factory):
    return write(tmp_path_factory.mktemp("board-float"))


# --- the description ----------------------------------------------------------------------

def test_the_cli_lists_the_described_boards():
    assert board_choices() == board_names() == (BOARD,)


def test_the_board_description():
    board = load_board(BOARD)
    assert board.qemu_machine == BOARD and board.fpu
    assert "-mfpu=fpv4-sp-d16" in board.cpu_flags and "-mfloat-abi=hard" in board.cpu_flags
    assert (board.code.origin, board.code.length) == (0, 4 << 20)
    assert (board.data.origin, board.data.length) == (0x20000000, 4 << 20)


GOOD = Path(__file__).parents[1].joinpath("src/cpfkit/codegen/boards", f"{BOARD}.toml"
                                          ).read_text()


@pytest.mark.parametrize(("old", "new", "message"), [
    ('stack_bytes = 0x4000', 'stack_bytes = 12', "stack_bytes must be a positive multiple of 8"),
    ('interrupts = 32', 'interrupts = 497', "interrupts must be an integer in [0, 496]"),
    ('fpu = true', 'fpu = "yes"', "fpu must be true or false, got 'yes'"),
    ('"-mthumb"', '"thumb"', "cpu_flags must be a non-empty list of compiler flags"),
    ('origin = 0x20000000', 'origin = 0x00100000', "memory.data must be disjoint from"),
    ('length = 0x00400000\n\n[memory.data]', 'length = 0\n\n[memory.data]',
     "memory.code.length must be > 0"),
    ('qemu_machine = "mps2-an386"', 'qemu_machine = ""', "qemu_machine must be a non-empty"),
    ('origin = 0x00000000', 'origin = 0x00000040',
     "memory.code.origin must be a multiple of 256 (VTOR aligns the 192-byte vector table"),
    ('name = "mps2-an386"', 'name = "mps2-an386"\nflash = 1', "flash must be one of the keys"),
    ('name = "mps2-an386"', 'name = "stm32f4"', "name must be the file's name 'mps2-an386'"),
])
def test_a_bad_description_names_the_key_the_rule_and_the_value(old, new, message):
    assert old in GOOD
    with pytest.raises(CodegenError, match=re.escape(message)) as info:
        parse_board(GOOD.replace(old, new, 1), "boards/mps2-an386.toml", expect_name=BOARD)
    assert str(info.value).startswith("boards/mps2-an386.toml: ")


def test_an_unknown_board_is_an_error():
    with pytest.raises(CodegenError, match=r"board must be one of \['mps2-an386'\], got 'x'"):
        load_board("x")


# --- the inputs and their references ------------------------------------------------------

@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_inputs_cover_the_ranges_and_the_edges(precision):
    cases = check_cases(precision=precision)
    assert cases.count == CHECK_COUNT >= 1000
    counts = np.bincount(cases.kind, minlength=len(KINDS))
    assert counts[0] == CHECK_COUNT // 2 and np.all(counts[1:] >= 100), counts
    y_e = cases.state[:, 1] - cases.path[:, 1]  # rows of kinds 1-5 lie on y = y0, h0 = 0
    edge = (cases.kind >= 1) & (cases.kind <= 5)
    assert np.all(cases.path[edge, 2:] == (0.0, 0.0, 1.0))
    far = cases.kind == 6  # lines of any heading, the robot off the target along the normal
    from cpfkit.symbolic.robot import robot_functions

    _, diag = robot_functions()["controller"].map(int(far.sum()))(
        cases.state[far].T, cases.path[far].T, cases.gains[far].T, cases.leader[far].T,
        cases.lxi[far][None])
    diag = np.asarray(diag).T
    assert np.all(cases.path[far, 3:] == (0.0, 1.0)) and np.ptp(cases.path[far, 2]) > 5
    assert np.all((np.abs(diag[:, 1]) >= 100) & (np.abs(diag[:, 1]) <= 1000))
    assert np.all(np.abs(diag[:, 0]) < 1e-3)
    assert np.all(y_e[cases.kind == 1] == 0.0)
    large = np.abs(y_e[(cases.kind == 3) | (cases.kind == 4)])
    assert large.min() >= 1e3 and large.max() >= 5e5 and large.max() <= 1e6
    assert np.sum(cases.state[:, 3] == 0.0) >= 100 and np.sum(cases.gains[:, 1] == 1.0) >= 100
    rows = (cases.kind == 2) | (cases.kind == 4)
    g = cases.gains[rows]
    sigma = evaluate(controller_function(), x=cases.state[rows, 0], y=cases.state[rows, 1],
                     psi=0.0, v=cases.state[rows, 3], r=0.0, s=cases.state[rows, 5],
                     x0=cases.path[rows, 0], y0=cases.path[rows, 1], h0=0.0, kappa=0.0,
                     F=0.0, k1=g[:, 0], k2=g[:, 1], k3=g[:, 2], k4=g[:, 3],
                     eps0=g[:, 4])["sigma"]
    gap = np.abs(cases.state[rows, 2] - sigma)
    if precision == "double":
        assert np.all(gap == 0.0)  # psi_e = sigma exactly
    else:  # psi is sigma rounded to float
        assert np.all(gap <= np.spacing(np.abs(sigma).astype(np.float32)).astype(float))
    wrap = np.abs(cases.state[cases.kind == 5, 2])
    assert np.all((wrap <= math.pi) & (wrap > math.pi - 1e-6))  # math.pi < pi
    if precision == "float":
        for key in ("state", "path", "gains", "leader", "lxi"):
            values = getattr(cases, key)
            assert np.array_equal(values.astype(np.float32).astype(float), values), key


def test_the_references_are_the_double_controller_at_the_inputs():
    """A second evaluation, one input at a time, of the controller Function of eq. (3, 4, 9)."""
    from cpfkit.symbolic.robot import robot_functions

    cases = check_cases()
    f = robot_functions()["controller"]
    for k in range(0, cases.count, 37):
        control, _ = f(cases.state[k], cases.path[k], cases.gains[k], cases.leader[k],
                       cases.lxi[k])
        assert np.array_equal(np.asarray(control).ravel(), cases.reference[k]), k


def test_the_smooth_law_gets_gains_in_its_domain():
    law = SmoothSigmaLaw(0.4)
    cases = check_cases(law)
    assert np.all(cases.gains[:, 4] > 0.4)


def test_curve_paths_have_no_harness():
    from cpfkit.simulation.scenario import load_scenario

    scenario = load_scenario(Path(__file__).parents[1] / "examples" / "figure_eight.toml")
    with pytest.raises(CodegenError, match="lines and circles"):
        generate_package(scenario, "float", board=BOARD)


# --- the generated files ------------------------------------------------------------------

def test_the_package_with_a_board_is_deterministic_and_complete():
    a = generate_package(default_scenario(), "float", board=BOARD)
    b = generate_package(default_scenario(), "float", board=BOARD)
    plain = generate_package(default_scenario(), "float")
    assert a.files == b.files and a.input_hash == b.input_hash != plain.input_hash
    board_files = {n for n in a.files if n.startswith("board/")}
    assert {"board/cpf_board.ld", "board/cpf_board_startup.c", "board/cpf_board_check.c",
            "board/cpf_check_data.c", "board/board.mk"} <= board_files
    assert set(a.files) - board_files == set(plain.files)
    assert a.files["Makefile"].rstrip().endswith("include board/board.mk")
    for name in board_files:
        assert a.input_hash in a.files[name], name
    script = a.files["board/cpf_board.ld"]
    assert "ORIGIN = 0x00000000, LENGTH = 0x00400000" in script
    assert "ORIGIN = 0x20000000, LENGTH = 0x00400000" in script


_LITERAL = re.compile(r"-?(?:\d+\.\d*|\.\d+|\d+)(?:e[+-]?\d+)?f?")


def test_the_data_file_holds_the_cases_bit_for_bit():
    cases = check_cases()
    text = generate_package(default_scenario(), "float", board=BOARD
                            ).files["board/cpf_check_data.c"]
    rows = re.findall(r"/\* (\d+) \*/ \{(.*)\}", text)
    assert len(rows) == cases.count
    for k, body in rows[::53]:
        numbers = _LITERAL.findall(body)
        inputs = np.array([float(np.float32(t.rstrip("f"))) for t in numbers[:22]])
        assert int(numbers[22]) == cases.kind[int(k)]
        assert not numbers[23].endswith("f")  # references are double literals
        expected = np.concatenate([cases.state[int(k)], cases.path[int(k)],
                                   cases.gains[int(k)], cases.leader[int(k)],
                                   [cases.lxi[int(k)]]])
        assert np.array_equal(inputs, expected), k
        assert np.array_equal([float(t) for t in numbers[23:]], cases.reference[int(k)]), k


# --- the harness on the host --------------------------------------------------------------

HOST_IO = """\
#include <stdio.h>
#include <stdlib.h>
#include "cpf_board_io.h"
void cpf_board_write(const char *text) { fputs(text, stdout); }
void cpf_board_exit(int status) { exit(status); }
long cpf_board_stack_used(void) { return -1; }
long cpf_board_call_stack(void) { return -1; }
long cpf_board_stack_reserved(void) { return -1; }
void cpf_board_begin(void) {}
void cpf_board_end(void) {}
"""

RESULT = re.compile(r"^(F|N|s_dot)\s+max error (\S+) at input (\d+)$", re.MULTILINE)


def host_check(folder: Path) -> subprocess.CompletedProcess[str]:
    """The harness built for this machine with gcc, stdio in place of semihosting."""
    (folder / "host_io.c").write_text(HOST_IO)
    sources = ["cpf_gen.c", "cpf.c", "board/cpf_board_check.c", "board/cpf_check_data.c",
               "host_io.c"]
    build = subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
                            "-pedantic", "-I.", "-Iboard", "-o", "host_check", *sources, "-lm"],
                           cwd=folder, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    return subprocess.run([str(folder / "host_check")], capture_output=True, text=True,
                          timeout=60)


def errors_of(output: str) -> dict[str, tuple[float, int]]:
    return {name: (float(value), int(where)) for name, value, where in RESULT.findall(output)}


@pytest.fixture()
def package_copy(float_package, tmp_path):
    target = tmp_path / "package"
    shutil.copytree(float_package, target, ignore=shutil.ignore_patterns("build"))
    return target


def test_the_harness_passes_on_the_host(package_copy):
    run = host_check(package_copy)
    assert run.returncode == 0, run.stdout + run.stderr
    errors = errors_of(run.stdout)
    assert set(errors) == {"F", "N", "s_dot"}
    assert all(1e-9 < e <= BOUNDS["float"] for e, _ in errors.values()), errors
    assert run.stdout.rstrip().endswith("PASS") and "worst input" in run.stdout
    assert "stack:" not in run.stdout  # not measured on the host


def test_the_harness_fails_on_a_changed_constant(package_copy):
    """Mutation: 2 pi of the heading wrap, in the generated controller, off by 1.6e-4."""
    source = package_copy / "cpf_gen.c"
    text = source.read_text()
    assert TWO_PI in text
    source.write_text(text.replace(TWO_PI, "6.2841853071795862e+00f", 1))
    run = host_check(package_copy)
    assert run.returncode == 1 and run.stdout.rstrip().endswith("FAIL"), run.stdout
    assert max(e for e, _ in errors_of(run.stdout).values()) > BOUNDS["float"]


def mutate_gain(text: str, row: int, gain: int, factor: float) -> str:
    """The data file with gain ``gain`` (0 = k1) of input ``row`` times ``factor``."""
    value = float(check_cases().gains[row, gain])
    found = re.search(rf"/\* {row} \*/ \{{\{{[^}}]*\}}, \{{[^}}]*\}}, \{{([^}}]*)\}}", text)
    values = found.group(1).split(", ")
    assert float(values[gain].rstrip("f")) == pytest.approx(value, rel=1e-7)
    values[gain] = f"{value * factor!r}f"
    start, end = found.span(1)
    return text[:start] + ", ".join(values) + text[end:]


def test_the_harness_fails_on_a_gain_other_than_its_references(package_copy):
    """Mutation: input 5 calls the controller with k3 (the torque gain of eq. 3) 1 % off
    the k3 of its references."""
    data = package_copy / "board" / "cpf_check_data.c"
    data.write_text(mutate_gain(data.read_text(), 5, 2, 1.01))
    run = host_check(package_copy)
    assert run.returncode == 1 and run.stdout.rstrip().endswith("FAIL"), run.stdout
    assert "worst input 5 " in run.stdout


@pytest.mark.parametrize("compiler", ["/nonexistent/arm-none-eabi-gcc", ""])
def test_make_names_the_missing_packages(package_copy, compiler):
    run = make(package_copy, "board", f"ARM_CC={compiler}")
    assert run.returncode != 0
    assert "gcc-arm-none-eabi" in run.stderr and "libnewlib-arm-none-eabi" in run.stderr
    for target in ("qemu", "icount"):
        emulator = compiler.replace("arm-none-eabi-gcc", "qemu-system-arm")
        run = make(package_copy, target, f"QEMU={emulator}")
        assert run.returncode != 0 and "qemu-system-arm" in run.stderr, run
    assert not (package_copy / "board" / "build").exists()


# --- the firmware under QEMU --------------------------------------------------------------

@pytest.fixture(scope="module")
def firmware(float_package):
    run = make(float_package, "board")
    assert run.returncode == 0, run.stdout + run.stderr
    return float_package, run.stdout


@needs_tools
def test_the_firmware_passes_under_qemu(firmware):
    folder, sizes = firmware
    run = make(folder, "qemu", timeout=120)
    print(sizes + run.stdout)
    assert run.returncode == 0, run.stdout + run.stderr
    errors = errors_of(run.stdout)
    assert set(errors) == {"F", "N", "s_dot"}
    assert all(1e-9 < e <= BOUNDS["float"] for e, _ in errors.values()), errors
    assert f"{CHECK_COUNT} inputs" in run.stdout and run.stdout.rstrip().endswith("PASS")
    parts = dict(re.findall(r"^(controller|libm)[^:]*: (\d+) bytes", sizes, re.MULTILINE))
    assert int(parts["controller"]) > 1000 and int(parts["libm"]) > 1000, sizes


@needs_tools
def test_the_stack_of_a_call_is_measured(firmware):
    """The measured stack of cpf_controller() against the static one of its call chain
    (gcc -fstack-usage) and libm's: at least the first, at most both."""
    folder, _ = firmware
    run = make(folder, "qemu", timeout=120)
    stack = re.search(r"stack: cpf_controller\(\) used at most (\d+) bytes below its caller's "
                      r"stack pointer; the firmware (\d+) of its (\d+) reserved\n", run.stdout)
    assert stack, run.stdout
    own, used, reserved = (int(g) for g in stack.groups())
    assert reserved == load_board(BOARD).stack_bytes and own < used < reserved
    usage = {}
    for su in (folder / "board" / "build").glob("cpf*.su"):
        for line in su.read_text().splitlines():
            where, size, _ = line.split("\t")
            usage[where.rsplit(":", 1)[1]] = int(size)
    chain = usage["cpf_controller"] + usage["cpf_call.isra"] + usage["cpf_gen_controller"]
    assert chain <= own <= chain + 256, (own, chain)


@needs_tools
def test_the_double_firmware_passes_under_qemu(tmp_path):
    folder = write(tmp_path, "double")
    run = make(folder, "qemu", timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    errors = errors_of(run.stdout)
    assert max(e for e, _ in errors.values()) <= BOUNDS["double"], errors


@needs_tools
def test_the_firmware_fails_on_a_changed_constant(package_copy):
    source = package_copy / "cpf_gen.c"
    source.write_text(source.read_text().replace(TWO_PI, "6.2841853071795862e+00f", 1))
    run = make(package_copy, "qemu", timeout=120)
    assert run.returncode != 0 and run.stdout.rstrip().endswith("FAIL"), run.stdout
    run = make(package_copy, "icount", timeout=300)  # the count does not hide a FAIL
    assert run.returncode != 0 and "did not pass" in run.stderr, run


@needs_tools
def test_the_firmware_fails_on_a_gain_other_than_its_references(package_copy):
    data = package_copy / "board" / "cpf_check_data.c"
    data.write_text(mutate_gain(data.read_text(), 5, 2, 1.01))
    run = make(package_copy, "qemu", timeout=120)
    assert run.returncode != 0 and run.stdout.rstrip().endswith("FAIL"), run.stdout
    assert "worst input 5 " in run.stdout


@needs_tools
def test_a_firmware_without_the_fpu_enabled_faults_and_fails(package_copy):
    """Without the CPACR write the first float instruction faults: FAIL, not a hang."""
    header = package_copy / "board" / "cpf_board.h"
    header.write_text(header.read_text().replace("#define CPF_BOARD_FPU 1",
                                                 "#define CPF_BOARD_FPU 0"))
    run = make(package_copy, "qemu", timeout=120)
    assert run.returncode != 0 and "FAIL: fault exception" in run.stdout, run.stdout


@needs_tools
def test_the_reset_handler_uses_no_float_register(firmware):
    folder, _ = firmware
    listing = subprocess.run(
        ["arm-none-eabi-objdump", "-d", "--disassemble=cpf_board_reset",
         str(folder / "board" / "build" / "cpf_board_check.elf")],
        capture_output=True, text=True, check=True).stdout
    body = [line.split("\t") for line in listing.splitlines() if re.match(r"\s+[0-9a-f]+:\t",
                                                                          line)]
    mnemonics = [parts[2].split()[0] for parts in body if len(parts) > 2]
    assert mnemonics and "dsb" in mnemonics and "isb" in mnemonics
    assert not [m for m in mnemonics if m.startswith("v")], mnemonics
    calls = [parts[-1] for parts in body
             if len(parts) > 2 and parts[2].split()[0] in ("bl", "blx")]
    assert calls and all("<main>" in c or "<cpf_board_exit>" in c for c in calls), calls


@needs_tools
def test_the_controller_needs_no_software_double(firmware):
    folder, _ = firmware
    build = folder / "board" / "build"
    table = subprocess.run(["arm-none-eabi-nm", str(build / "cpf_gen.o"), str(build / "cpf.o")],
                           capture_output=True, text=True, check=True).stdout
    symbols = [line.split() for line in table.splitlines() if line.strip()
               and not line.endswith(":")]
    defined = {parts[-1] for parts in symbols if len(parts) == 3}
    names = {parts[1] for parts in symbols if parts[0] == "U"} - defined
    assert names <= {"sinf", "cosf", "atan2f", "sqrtf", "ceilf", "hypotf", "memcpy",
                     "memset"}, names
    assert {"sinf", "cosf", "atan2f"} <= names


@needs_tools
def test_instructions_per_call_are_counted(firmware):
    folder, _ = firmware
    run = make(folder, "icount", timeout=300)
    assert run.returncode == 0, run.stderr
    found = re.search(r"mean ([\d.]+), min (\d+), max (\d+) over (\d+) calls", run.stdout)
    print(run.stdout)
    assert found and int(found.group(4)) == CHECK_COUNT
    mean, least, most = float(found.group(1)), int(found.group(2)), int(found.group(3))
    assert 100 < least <= mean <= most < 100_000


# --- the command line ---------------------------------------------------------------------

def test_codegen_board_writes_the_folder(tmp_path, capsys):
    import json

    from cpfkit.cli.main import main

    out = tmp_path / "pkg"
    assert main(["codegen", "--precision", "float", "--board", BOARD, "--out", str(out),
                 "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["board"] == BOARD and "board/cpf_board_check.c" in report["files"]
    assert (out / "board" / "cpf_board.ld").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pkg"]


def test_codegen_board_with_curves_exits_2_and_writes_nothing(tmp_path, capsys):
    from cpfkit.cli.main import main

    out = tmp_path / "pkg"
    scenario = Path(__file__).parents[1] / "examples" / "figure_eight.toml"
    assert main(["codegen", "--board", BOARD, "--scenario", str(scenario), "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err
    assert "cpfkit codegen: error:" in err and "lines and circles" in err
    assert "Traceback" not in err and list(tmp_path.iterdir()) == []


def test_codegen_board_in_double_notes_the_software_double(tmp_path, capsys):
    from cpfkit.cli.main import main

    assert main(["codegen", "--board", BOARD, "--out", str(tmp_path / "pkg")]) == 0
    assert "software double" in capsys.readouterr().err
    assert (tmp_path / "pkg" / "board" / "cpf_check_data.c").is_file()
