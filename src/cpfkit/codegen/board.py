"""Descriptions of the embedded boards the firmware of ``cpfkit codegen --board`` targets.

A board is one TOML file in ``cpfkit/codegen/boards/`` (its name is the file's
stem): the CPU flags of the cross compiler, the memory map that the linker script
is written from, whether the reset handler enables an FPU, the size of the
vector table and of the stack, and the QEMU machine that emulates it. Adding a
board is adding one such file; :func:`load_board` checks every field and names
the file, the key, the rule and the value of a bad one.

Only boards that QEMU emulates are described, so that every board's firmware is
run by the tests (``tests/test_board.py``).
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from typing import Any

from cpfkit.errors import CodegenError

__all__ = ["Board", "MemoryRegion", "board_names", "load_board", "parse_board"]

_NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")
_FLAG = re.compile(r"^-m[a-z0-9][a-z0-9=.+-]*$")
_KEYS = {"name", "summary", "cpu_flags", "fpu", "interrupts", "stack_bytes", "qemu_machine",
         "memory"}
_REGIONS = ("code", "data")
#: ARMv7-M: at most 496 external interrupts after the 16 system exceptions.
MAX_INTERRUPTS = 496
ADDRESS_SPACE = 1 << 32


@dataclass(frozen=True)
class MemoryRegion:
    """One region of the memory map [bytes]: ``origin`` and ``length``, 4-byte aligned."""

    origin: int
    length: int


@dataclass(frozen=True)
class Board:
    """An embedded target of the firmware.

    Attributes
    ----------
    name : str
        Its name, the ``--board`` value (``"mps2-an386"``).
    summary : str
        One line on the board, for reports and file headers.
    cpu_flags : tuple of str
        The CPU, instruction set and floating-point flags of ``arm-none-eabi-gcc``.
    fpu : bool
        Whether the reset handler enables the FPU (CP10 and CP11 in CPACR) before
        any float instruction.
    interrupts : int
        Interrupt vectors after the 16 system exceptions (all go to the fault handler).
    stack_bytes : int
        Stack reserved at the top of the data region; the linker fails if the
        data, the bss and the stack do not fit.
    qemu_machine : str
        The ``qemu-system-arm -M`` machine that emulates the board.
    code, data : MemoryRegion
        Where the code (vector table, text, constants) and the data (data, bss,
        stack) live.
    """

    name: str
    summary: str
    cpu_flags: tuple[str, ...]
    fpu: bool
    interrupts: int
    stack_bytes: int
    qemu_machine: str
    code: MemoryRegion
    data: MemoryRegion


def board_names() -> tuple[str, ...]:
    """Names of the described boards, sorted."""
    folder = resources.files("cpfkit.codegen").joinpath("boards")
    return tuple(sorted(p.name[:-len(".toml")] for p in folder.iterdir()
                        if p.name.endswith(".toml")))


def load_board(name: str) -> Board:
    """The board ``name`` (one of :func:`board_names`).

    Raises
    ------
    CodegenError
        If no board has that name, or its description is malformed.
    """
    names = board_names()
    if name not in names:
        raise CodegenError(f"board must be one of {list(names)}, got {name!r}")
    text = resources.files("cpfkit.codegen").joinpath("boards", f"{name}.toml").read_text(
        "utf-8")
    return parse_board(text, f"boards/{name}.toml", expect_name=name)


def parse_board(text: str, source: str = "<board>", expect_name: str | None = None) -> Board:
    """A :class:`Board` from the text of its TOML description.

    Parameters
    ----------
    text : str
        The description.
    source : str
        Where it comes from, for the messages.
    expect_name : str, optional
        The name it must have (its file's stem).

    Raises
    ------
    CodegenError
        Naming ``source``, the key, the rule and the value of the first bad field.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CodegenError(f"{source}: not valid TOML ({exc})") from None

    def bad(key: str, rule: str, value: Any) -> CodegenError:
        return CodegenError(f"{source}: {key} must be {rule}, got {value!r}")

    unknown = sorted(set(doc) - _KEYS)
    if unknown:
        raise bad(unknown[0], f"one of the keys {sorted(_KEYS)}", unknown[0])
    missing = sorted(_KEYS - set(doc))
    if missing:
        raise CodegenError(f"{source}: {missing[0]} is missing")
    name = doc["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        raise bad("name", "lower-case letters, digits and '-'", name)
    if expect_name is not None and name != expect_name:
        raise bad("name", f"the file's name {expect_name!r}", name)
    for key in ("summary", "qemu_machine"):
        if not isinstance(doc[key], str) or not doc[key].strip() or "\n" in doc[key]:
            raise bad(key, "a non-empty line of text", doc[key])
    flags = doc["cpu_flags"]
    if (not isinstance(flags, list) or not flags
            or not all(isinstance(f, str) and _FLAG.match(f) for f in flags)):
        raise bad("cpu_flags", "a non-empty list of compiler flags -m...", flags)
    if not isinstance(doc["fpu"], bool):
        raise bad("fpu", "true or false", doc["fpu"])
    interrupts = doc["interrupts"]
    if type(interrupts) is not int or not 0 <= interrupts <= MAX_INTERRUPTS:
        raise bad("interrupts", f"an integer in [0, {MAX_INTERRUPTS}]", interrupts)
    stack = doc["stack_bytes"]
    if type(stack) is not int or stack <= 0 or stack % 8:
        raise bad("stack_bytes", "a positive multiple of 8 (the AAPCS stack alignment)", stack)
    memory = doc["memory"]
    if not isinstance(memory, dict) or sorted(memory) != sorted(_REGIONS):
        raise bad("memory", f"a table of the regions {list(_REGIONS)}",
                  sorted(memory) if isinstance(memory, dict) else memory)
    regions = {}
    for region in _REGIONS:
        fields = memory[region]
        key = f"memory.{region}"
        if not isinstance(fields, dict) or sorted(fields) != ["length", "origin"]:
            raise bad(key, "a table of origin and length", fields)
        origin, length = fields["origin"], fields["length"]
        for part, value in (("origin", origin), ("length", length)):
            if type(value) is not int or value < 0 or value % 4:
                raise bad(f"{key}.{part}", "a non-negative multiple of 4 [bytes]", value)
        if length == 0 or origin + length > ADDRESS_SPACE:
            raise bad(f"{key}.length", "> 0 and end within the 32-bit address space", length)
        regions[region] = MemoryRegion(origin, length)
    code, data = regions["code"], regions["data"]
    table = 4 * (16 + interrupts)  # bytes of the vector table, at the start of the code
    align = max(128, 1 << (table - 1).bit_length())
    if code.origin % align:
        raise bad("memory.code.origin", f"a multiple of {align} (VTOR aligns the "
                  f"{table}-byte vector table to a power of two, at least 128)",
                  f"{code.origin:#x}")
    if code.origin < data.origin + data.length and data.origin < code.origin + code.length:
        raise bad("memory.data", "disjoint from memory.code", f"{data.origin:#x}")
    if stack >= data.length:
        raise bad("stack_bytes", f"< memory.data.length = {data.length}", stack)
    return Board(name=name, summary=doc["summary"].strip(), cpu_flags=tuple(flags),
                 fpu=doc["fpu"], interrupts=interrupts, stack_bytes=stack,
                 qemu_machine=doc["qemu_machine"].strip(), code=code, data=data)
