"""The ``board/`` folder of a C package: a self-checking firmware of the controller.

:func:`board_sources` writes, for one :class:`~cpfkit.codegen.board.Board`:

- ``cpf_board.ld``, the linker script of its memory map;
- ``cpf_board.h``, its name, FPU and vector table;
- ``cpf_check_data.[ch]``, the inputs of :func:`~cpfkit.codegen.check_cases.check_cases`
  and their double references, as constant arrays;
- ``board.mk``, the ``make board``, ``make qemu`` and ``make icount`` targets that
  the package's Makefile includes;
- and, from the package-data templates, the startup (vector table, reset handler
  that enables the FPU first), the semihosting I/O, the markers and stack probe, the
  harness
  ``cpf_board_check.c``, the instruction counter ``cpf_board_icount.awk`` and the
  size report ``cpf_board_size.awk``.

The files are pure functions of their inputs, like the rest of the package.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from cpfkit.codegen.board import Board
from cpfkit.codegen.check_cases import KINDS, CheckCases
from cpfkit.symbolic.path_family import PathFamily

__all__ = ["BOARD_FOLDER", "BOARD_TEMPLATES", "board_sources", "board_template_texts"]

BOARD_FOLDER = "board"
BOARD_TEMPLATES = ("cpf_board_io.h", "cpf_board_semihost.c", "cpf_board_probe.c",
                   "cpf_board_startup.c",
                   "cpf_board_check.c", "cpf_board_icount.awk", "cpf_board_size.awk",
                   "board.mk")
#: The system exceptions of an ARMv7-M vector table after its initial stack pointer.
SYSTEM_HANDLERS = 15


def board_template_texts() -> dict[str, str]:
    """The board templates' texts, by file name (an input of the package's hash)."""
    folder = resources.files("cpfkit.codegen").joinpath("templates", BOARD_FOLDER)
    return {name: folder.joinpath(name).read_text("utf-8") for name in BOARD_TEMPLATES}


def _real(value: float, precision: str) -> str:
    """A C literal of ``value``: shortest float literal (``f``) that gives the same float,
    or the shortest double one."""
    if precision == "float":
        text = str(np.float32(value))
    else:
        text = repr(float(value))
    if "." not in text and "e" not in text:
        text += ".0"
    return text + ("f" if precision == "float" else "")


def _linker_script(board: Board) -> str:
    code, data = board.code, board.data
    return (
        f"/* cpf_board.ld - memory map of {board.name}: {board.summary}. */\n"
        "ENTRY(cpf_board_reset)\n\n"
        "MEMORY\n{\n"
        f"  CODE (rx)  : ORIGIN = {code.origin:#010x}, LENGTH = {code.length:#010x}\n"
        f"  DATA (rwx) : ORIGIN = {data.origin:#010x}, LENGTH = {data.length:#010x}\n"
        "}\n\n"
        "SECTIONS\n{\n"
        "  .text :\n  {\n    KEEP(*(.cpf_vectors))\n    *(.text .text.*)\n"
        "    *(.rodata .rodata.*)\n    . = ALIGN(4);\n  } > CODE\n"
        "  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE\n"
        "  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE\n"
        "  .data :\n  {\n    . = ALIGN(4);\n    cpf_board_data_start = .;\n"
        "    *(.data .data.*)\n    . = ALIGN(4);\n    cpf_board_data_end = .;\n"
        "  } > DATA AT > CODE\n"
        "  cpf_board_data_load = LOADADDR(.data);\n"
        "  .bss (NOLOAD) :\n  {\n    . = ALIGN(4);\n    cpf_board_bss_start = .;\n"
        "    *(.bss .bss.* COMMON)\n    . = ALIGN(4);\n    cpf_board_bss_end = .;\n"
        "  } > DATA\n"
        "  PROVIDE(end = cpf_board_bss_end);\n"
        "  cpf_board_stack_top = ORIGIN(DATA) + LENGTH(DATA);\n"
        f"  cpf_board_stack_bottom = cpf_board_stack_top - {board.stack_bytes:#x};\n"
        "  ASSERT(cpf_board_bss_end <= cpf_board_stack_bottom,\n"
        f"         \"cpf_board.ld: .data, .bss and the {board.stack_bytes}-byte stack do not "
        "fit in DATA\")\n"
        "}\n")


def _board_header(board: Board) -> str:
    count = SYSTEM_HANDLERS + board.interrupts
    handlers = ["reset"] + ["fault"] * (count - 1)
    rows = [", ".join(handlers[k:k + 12]) for k in range(0, count, 12)]
    body = ", \\\n  ".join(rows)
    return (
        f"/* cpf_board.h - the board of this firmware: {board.summary}. */\n"
        "#ifndef CPF_BOARD_H\n#define CPF_BOARD_H\n\n"
        f"#define CPF_BOARD_NAME \"{board.name}\"\n"
        f"/* 1: the reset handler enables the FPU (CPACR) before any float instruction. */\n"
        f"#define CPF_BOARD_FPU {int(board.fpu)}\n"
        f"/* Vector table: the initial stack pointer, then {SYSTEM_HANDLERS} system "
        f"exceptions and {board.interrupts} interrupts. */\n"
        f"#define CPF_BOARD_HANDLER_COUNT {count}\n"
        "/* The word the reset handler fills the reserved stack with (cpf_board_probe.c). */\n"
        "#define CPF_BOARD_STACK_FILL 0xC5C5C5C5u\n"
        f"#define CPF_BOARD_HANDLERS(reset, fault) \\\n  {body}\n\n"
        "#endif /* CPF_BOARD_H */\n")


def _check_data(cases: CheckCases, family: PathFamily) -> dict[str, str]:
    precision = cases.precision
    fields = family.names
    values = ", ".join(f"(p).{name}" for name in fields)
    header = (
        "/* cpf_check_data.h - the inputs of the board's check and their references. */\n"
        "#ifndef CPF_CHECK_DATA_H\n#define CPF_CHECK_DATA_H\n\n#include \"cpf.h\"\n\n"
        f"#define CPF_CHECK_COUNT {cases.count}\n"
        f"/* The bound on |c - ref| / max(|ref|, 1) of each output ({precision} package). */\n"
        f"#define CPF_CHECK_BOUND {cases.bound!r}\n"
        f"#define CPF_CHECK_PRECISION \"{precision}\"\n"
        f"#define CPF_CHECK_PATH_FIELDS {len(fields)}\n"
        f"#define CPF_CHECK_PATH_VALUES(p) {{{values}}}\n\n"
        "/**\n * One input of cpf_controller() and the references F, N, s_dot: the CasADi\n"
        " * controller in double at exactly this input. kind indexes cpf_check_kinds.\n */\n"
        "typedef struct {\n  cpf_state state;\n  cpf_path path;\n  cpf_gains gains;\n"
        "  cpf_leader leader;\n  cpf_real lxi;\n  int kind;\n  double reference[3];\n"
        "} cpf_check_case;\n\n"
        "extern const cpf_check_case cpf_check_cases[CPF_CHECK_COUNT];\n"
        f"extern const char *const cpf_check_kinds[{len(KINDS)}];\n\n"
        "#endif /* CPF_CHECK_DATA_H */\n")

    def group(row: np.ndarray, kind: str) -> str:
        return "{" + ", ".join(_real(v, kind) for v in row) + "}"

    lines = []
    for k in range(cases.count):
        parts = [group(cases.state[k], precision), group(cases.path[k], precision),
                 group(cases.gains[k], precision), group(cases.leader[k], precision),
                 _real(cases.lxi[k], precision), str(int(cases.kind[k])),
                 group(cases.reference[k], "double")]
        lines.append(f"  /* {k} */ {{{', '.join(parts)}}}")
    kinds = ", ".join(f"\"{name}\"" for name in KINDS)
    source = (
        "/* cpf_check_data.c - inputs (state, path, gains, leader, lxi, kind) and the double\n"
        " * references (F, N, s_dot), computed when the package was generated. */\n"
        "#include \"cpf_check_data.h\"\n\n"
        f"const char *const cpf_check_kinds[{len(KINDS)}] = {{{kinds}}};\n\n"
        "const cpf_check_case cpf_check_cases[CPF_CHECK_COUNT] = {\n"
        + ",\n".join(lines) + "\n};\n")
    return {"cpf_check_data.h": header, "cpf_check_data.c": source}


def _makefile(board: Board, template: str, precision: str) -> str:
    warnings = " -Wdouble-promotion" if precision == "float" else ""
    for key, value in (("@BOARD@", board.name), ("@SUMMARY@", board.summary),
                       ("@QEMU_MACHINE@", board.qemu_machine),
                       ("@CPU_FLAGS@", " ".join(board.cpu_flags)), ("@WARNINGS@", warnings)):
        template = template.replace(key, value)
    return template


def board_sources(board: Board, cases: CheckCases, family: PathFamily,
                  templates: dict[str, str]) -> dict[str, str]:
    """The files of ``board/`` (names relative to the package, ``board/...``), unbannered.

    Parameters
    ----------
    board : Board
        The target.
    cases : CheckCases
        The inputs and references of the harness (their precision is the package's).
    family : PathFamily
        The paths' family of the package (the fields of ``cpf_path``).
    templates : dict of str to str
        :func:`board_template_texts`, as the package's hash read them.
    """
    files = {name: text for name, text in templates.items() if name != "board.mk"}
    files["board.mk"] = _makefile(board, templates["board.mk"], cases.precision)
    files["cpf_board.ld"] = _linker_script(board)
    files["cpf_board.h"] = _board_header(board)
    files.update(_check_data(cases, family))
    return {f"{BOARD_FOLDER}/{name}": text for name, text in files.items()}
