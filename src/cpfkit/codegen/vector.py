"""Vector code for W replicas of one fleet, translated mechanically from CasADi's C.

CasADi generates each Function as straight-line C over ``casadi_real``: one
assignment per statement, of a handful of forms. :func:`vector_function`
translates such a body, statement by statement, into code over a vector value
type ``cpfv`` of W lanes (lane k holds replica k); the type and its operations are
defined per instruction set by ``cpf_batch_kernel.c``:

* ``+ - * /`` and unary minus stay operators (GCC vector extensions);
* a comparison, ``!``, ``&&`` and ``||`` give lanes of 1.0 or 0.0 (``cpfv_le``, ...);
* ``c ? x : y`` becomes the mask select ``cpfv_select(c, x, y)``: both sides are
  already computed, as in the scalar code;
* ``sin``, ``cos``, ``atan2`` and ``hypot`` (the smooth sigma's) call the vector
  maths library (glibc's libmvec on x86-64; its hypot since glibc 2.35), ``sqrt``,
  ``ceil``, ``fabs``, ``sign`` and ``sq`` use instructions;
* a literal is broadcast (``cpfv_set``).

Any other statement (another maths function, a call to another Function, a loop)
is refused with :class:`VectorCodegenError`, naming it: the scalar kernel then
serves that fleet. Nothing here is written by hand per law: the vector code of
the paper's and of the smooth sigma come from their own CasADi code.

:func:`hoisted` splits a body into what a robot's path, gains and leader alone
give (computed once per kernel call) and the rest, which reads those values.
:func:`interleaved_function` merges several such bodies into one function,
statement by statement, each with its own variables and its own ``arg``/``res``
(the closed loops of two or three robots of one stage, or a robot's controller and
Lyapunov functions): every statement is the same as alone, so every lane's numbers
are too, but the core now has independent chains of dependent operations to
overlap, across the calls to libmvec that make each body's chain wait.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from cpfkit.errors import CodegenError

__all__ = ["MAPPED_FUNCTIONS", "VectorBody", "VectorCodegenError", "function_text", "hoisted",
           "interleaved_function", "translate", "vector_function", "worker_body"]


class VectorCodegenError(CodegenError):
    """A statement of the generated C has no vector translation."""


#: CasADi's scalar functions and their vector counterparts (``cpf_batch_kernel.c``).
MAPPED_FUNCTIONS = {"sin": "cpfv_sin", "cos": "cpfv_cos", "sqrt": "cpfv_sqrt",
                    "ceil": "cpfv_ceil", "casadi_fabs": "cpfv_fabs", "fabs": "cpfv_fabs",
                    "casadi_sq": "cpfv_sq", "casadi_sign": "cpfv_sign"}
_BINARY_FUNCTIONS = {"atan2": "cpfv_atan2", "hypot": "cpfv_hypot", "casadi_hypot": "cpfv_hypot"}
_COMPARISONS = {"<": "cpfv_lt", "<=": "cpfv_le", ">": "cpfv_gt", ">=": "cpfv_ge",
                "==": "cpfv_eq", "!=": "cpfv_ne", "&&": "cpfv_and", "||": "cpfv_or"}

_NAME = r"[A-Za-z_]\w*"
_LITERAL = r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?"
_OPERAND = rf"(?:{_NAME}|{_LITERAL})"
_DECLARATION = re.compile(rf"casadi_real ({_NAME}(?:, {_NAME})*);")
_ARG = re.compile(rf"({_NAME})=arg\[(\d+)\]\[(\d+)\];")
_RES = re.compile(rf"res\[(\d+)\]\[(\d+)\]=({_OPERAND});")
_COPY = re.compile(rf"({_NAME})=({_OPERAND});")
_ARITHMETIC = re.compile(rf"({_NAME})=\(({_OPERAND})([-+*/])({_OPERAND})\);")
_COMPARE = re.compile(rf"({_NAME})=\(({_OPERAND})(<=|>=|==|!=|&&|\|\||<|>)({_OPERAND})\);")
_NEGATE = re.compile(rf"({_NAME})=\(-({_NAME})\);")
_NOT = re.compile(rf"({_NAME})=\(!({_OPERAND})\);")
_SELECT = re.compile(rf"({_NAME})=\(({_OPERAND})\?({_OPERAND}):({_OPERAND})\);")
_CALL = re.compile(rf"({_NAME})=({_NAME})\(({_OPERAND})\);")
_CALL2 = re.compile(rf"({_NAME})=({_NAME})\(({_OPERAND}),({_OPERAND})\);")
_IGNORED = ("(void)arg; (void)res; (void)iw; (void)w; (void)mem;", "return 0;")


def worker_body(code: str, exported: str) -> list[str]:
    """The statements of the CasADi worker behind the exported function ``exported``.

    ``code`` is a ``cpf_gen.c``; ``exported`` e.g. ``"cpf_gen_rhs"``, whose body is
    ``return casadi_fK(arg, res, iw, w, mem);``. Returns the lines of ``casadi_fK``
    between its opening brace and its closing one.
    """
    call = re.search(rf"int {re.escape(exported)}\(const casadi_real\*\* arg[^{{]*\{{[^}}]*?"
                     rf"return (casadi_f\d+)\(", code)
    if call is None:
        raise VectorCodegenError(f"{exported} is not a CasADi function of this code")
    worker = call.group(1)
    body = re.search(rf"static int {worker}\(const casadi_real\*\* arg[^{{]*\{{\n(.*?)\n\}}\n",
                     code, flags=re.S)
    if body is None:
        raise VectorCodegenError(f"the worker {worker} of {exported} is not in this code")
    return [line.strip() for line in body.group(1).splitlines() if line.strip()]


def _operand(text: str) -> str:
    return f"cpfv_set({text})" if re.fullmatch(_LITERAL, text) else text


def _statement(line: str) -> str | None:
    if line in _IGNORED:
        return None
    if m := _DECLARATION.fullmatch(line):
        return f"cpfv {m.group(1)};"
    if m := _ARG.fullmatch(line):
        return f"{m.group(1)}=arg[{m.group(2)}][{m.group(3)}];"
    if m := _RES.fullmatch(line):
        return f"res[{m.group(1)}][{m.group(2)}]={_operand(m.group(3))};"
    if m := _COPY.fullmatch(line):
        return f"{m.group(1)}={_operand(m.group(2))};"
    if m := _ARITHMETIC.fullmatch(line):
        return f"{m.group(1)}=({_operand(m.group(2))}{m.group(3)}{_operand(m.group(4))});"
    if m := _COMPARE.fullmatch(line):
        op = _COMPARISONS[m.group(3)]
        return f"{m.group(1)}={op}({_operand(m.group(2))},{_operand(m.group(4))});"
    if m := _NEGATE.fullmatch(line):
        return f"{m.group(1)}=(-{m.group(2)});"
    if m := _NOT.fullmatch(line):
        return f"{m.group(1)}=cpfv_not({_operand(m.group(2))});"
    if m := _SELECT.fullmatch(line):
        cond, yes, no = (_operand(m.group(k)) for k in (2, 3, 4))
        return f"{m.group(1)}=cpfv_select({cond},{yes},{no});"
    if (m := _CALL.fullmatch(line)) and m.group(2) in MAPPED_FUNCTIONS:
        return f"{m.group(1)}={MAPPED_FUNCTIONS[m.group(2)]}({_operand(m.group(3))});"
    if (m := _CALL2.fullmatch(line)) and m.group(2) in _BINARY_FUNCTIONS:
        fn = _BINARY_FUNCTIONS[m.group(2)]
        return f"{m.group(1)}={fn}({_operand(m.group(3))},{_operand(m.group(4))});"
    return ""


@dataclass(frozen=True)
class VectorBody:
    """The vector statements of one CasADi worker, as :func:`translate` gives them:
    declarations (``cpfv a0, a1;``) and one assignment per statement."""

    name: str
    statements: tuple[str, ...]

    @property
    def variables(self) -> list[str]:
        """The declared variables."""
        return [v for s in self.statements if s.startswith("cpfv ")
                for v in s[5:-1].split(", ")]

    @property
    def reads(self) -> re.Pattern[str]:
        """A pattern matching each use of a declared variable (group 1: its name)."""
        names = sorted(self.variables, key=len, reverse=True)
        return re.compile(rf"\b({'|'.join(names)})\b" if names else r"(?!)")


def translate(lines: list[str], name: str) -> VectorBody:
    """The vector statements of CasADi ``lines`` (see :func:`vector_function`).

    Raises
    ------
    VectorCodegenError
        Naming the first statement with no vector form.
    """
    out = []
    for k, line in enumerate(lines, start=1):
        statement = _statement(line)
        if statement is None:
            continue
        if not statement:
            mapped = ", ".join(sorted([*MAPPED_FUNCTIONS, *_BINARY_FUNCTIONS]))
            raise VectorCodegenError(f"{name}, statement {k}: {line!r} has no vector form "
                                     f"(mapped: + - * /, comparisons, ! && ||, ?:, {mapped})")
        out.append(statement)
    return VectorBody(name, tuple(out))


def function_text(body: VectorBody, name: str) -> str:
    """C of ``static void name(const cpfv *const *arg, cpfv *const *res)`` running ``body``."""
    text = "".join(f"\n  {statement}" for statement in body.statements)
    unused = "".join(f"\n  (void){p};" for p in ("arg", "res") if f"{p}[" not in text)
    return f"static void {name}(const cpfv *const *arg, cpfv *const *res) {{{unused}{text}\n}}"


def vector_function(lines: list[str], name: str) -> str:
    """C of ``static void name(const cpfv *const *arg, cpfv *const *res)`` from CasADi lines.

    Raises
    ------
    VectorCodegenError
        Naming the first statement with no vector form.

    Examples
    --------
    >>> print(vector_function(["casadi_real a0, a1;", "a0=arg[0][5];", "a1=sin(a0);",
    ...                        "a1=(a1<=a0);", "res[0][0]=a1;", "return 0;"], "demo"))
    static void demo(const cpfv *const *arg, cpfv *const *res) {
      cpfv a0, a1;
      a0=arg[0][5];
      a1=cpfv_sin(a0);
      a1=cpfv_le(a1,a0);
      res[0][0]=a1;
    }
    >>> vector_function(["a0=tan(a1);"], "demo")
    Traceback (most recent call last):
    ...
    cpfkit.codegen.vector.VectorCodegenError: demo, statement 1: 'a0=tan(a1);' has no vector \
form (mapped: + - * /, comparisons, ! && ||, ?:, atan2, casadi_fabs, casadi_hypot, casadi_sign, \
casadi_sq, ceil, cos, fabs, hypot, sin, sqrt)
    """
    return function_text(translate(lines, name), name)


_ASSIGNMENT = re.compile(r"([^=]+)=(.*);")


def _assignment(name: str, statement: str) -> tuple[str, str]:
    """``(target, source)`` of a translated assignment ``target=source;``."""
    m = _ASSIGNMENT.fullmatch(statement)
    if m is None:  # translate() writes only declarations and assignments
        raise VectorCodegenError(f"{name}: {statement!r} is not an assignment")
    return m.group(1), m.group(2)
_ARG_READ = re.compile(r"arg\[(\d+)\]\[(\d+)\]")


def hoisted(body: VectorBody, fixed: Collection[int], slot: int
            ) -> tuple[VectorBody, VectorBody, int]:
    """``body`` split into what depends on the inputs ``fixed`` alone, and the rest.

    A statement is *fixed* when every value it reads comes from the inputs ``fixed``
    (a robot's path, gains and leader speed, the same at every step of a run) or from
    literals, and at least one from those inputs. Returns ``(pre, main, count)``:

    * ``pre`` runs the fixed statements (and the literals they use) and writes each
      fixed value that the rest reads to ``res[0][k]``, ``k < count``;
    * ``main`` runs every other statement in its order, reading those values from
      ``arg[slot][k]`` (and an input it reads unchanged from its input).

    Both leave out what no output of theirs reads.

    Every statement is the one of ``body``, on the same operands: ``pre`` then
    ``main`` computes bit for bit what ``body`` does, with the fixed part done once
    per run instead of at every stage of every step (loop-invariant code motion,
    which the compiler cannot do across the kernel's calls).

    Examples
    --------
    >>> body = translate(["casadi_real a0, a1;", "a0=arg[1][0];", "a0=sqrt(a0);",
    ...                   "a1=arg[0][0];", "a1=(a1*a0);", "res[0][0]=a1;"], "demo")
    >>> pre, main, count = hoisted(body, (1,), 5)
    >>> print(function_text(pre, "demo_fixed"))
    static void demo_fixed(const cpfv *const *arg, cpfv *const *res) {
      cpfv a0;
      a0=arg[1][0];
      a0=cpfv_sqrt(a0);
      res[0][0]=a0;
    }
    >>> print(function_text(main, "demo"))
    static void demo(const cpfv *const *arg, cpfv *const *res) {
      cpfv a1;
      a1=arg[0][0];
      a1=(a1*arg[5][0]);
      res[0][0]=a1;
    }
    """
    if slot in fixed or any(f"arg[{slot}][" in s for s in body.statements):
        raise VectorCodegenError(f"{body.name}: arg[{slot}], for the hoisted values, is an "
                                 f"input of the function")
    read = body.reads
    # per variable, what its current value is: ("var",), ("literal",), ("input", "arg[i][j]")
    # for a fixed input read unchanged, or ("fixed", index of its statement)
    value: dict[str, tuple[Any, ...]] = {}
    slots: dict[int, int] = {}  # a fixed statement's index -> its k in arg[slot][k]
    pre: list[tuple[int, str]] = []
    main: list[str] = []

    def operand(match: re.Match[str]) -> str:
        """A varying statement's operand: a fixed value from its slot, a fixed input as
        itself, anything else by its name."""
        held = value[match.group(1)]
        if held[0] == "input":
            return held[1]
        if held[0] == "fixed":
            return f"arg[{slot}][{slots.setdefault(held[1], len(slots))}]"
        return match.group(1)

    for index, statement in enumerate(body.statements):
        if statement.startswith("cpfv "):
            pre.append((index, statement))
            main.append(statement)
            continue
        target, source = _assignment(body.name, statement)
        kinds = {value[r][0] for r in read.findall(source)}
        if (arg := _ARG_READ.fullmatch(source)) is not None:
            kind: tuple[Any, ...] = ("input", source) if int(arg.group(1)) in fixed else ("var",)
        elif "var" in kinds or target.startswith("res["):
            kind = ("var",)
        elif kinds & {"input", "fixed"}:
            kind = ("fixed", index)
        else:
            kind = ("literal",)
        if kind[0] == "var":
            main.append(f"{target}={read.sub(operand, source)};")
        else:
            pre.append((index, statement))
            if kind[0] == "literal":
                main.append(statement)
        if not target.startswith("res["):
            value[target] = kind
    stores = {index: f"res[0][{k}]={_assignment(body.name, body.statements[index])[0]};"
              for index, k in slots.items()}
    pre_statements = [s for index, statement in pre
                      for s in (statement, stores.get(index)) if s is not None]
    return (_pruned(VectorBody(f"{body.name}_fixed", tuple(pre_statements))),
            _pruned(VectorBody(body.name, tuple(main))), len(slots))


def _pruned(body: VectorBody) -> VectorBody:
    """``body`` without the statements whose values no output reads, and declaring just
    the variables the rest uses."""
    read = body.reads
    live: set[str] = set()
    kept: list[str] = []
    for statement in reversed([s for s in body.statements if not s.startswith("cpfv ")]):
        target, source = _assignment(body.name, statement)
        if target.startswith("res[") or target in live:
            live.discard(target)
            live.update(read.findall(source))
            kept.append(statement)
    kept.reverse()
    found = {name for statement in kept for name in read.findall(statement)}
    used = [v for v in body.variables if v in found]
    declaration = (f"cpfv {', '.join(used)};",) if used else ()
    return VectorBody(body.name, declaration + tuple(kept))


def _renamed(body: VectorBody, q: int) -> list[str]:
    """Body ``q``'s statements, over its own variables (``a0`` -> ``a0_q``) and its own
    ``arg_q`` and ``res_q``."""
    rename = body.reads
    return [rename.sub(rf"\1_{q}", re.sub(r"\b(arg|res)\[", rf"\1_{q}[", statement))
            for statement in body.statements]


def interleaved_function(bodies: Sequence[VectorBody], name: str) -> str:
    """C of one function running several bodies, their statements interleaved.

    The function is ``name(arg_0, res_0, arg_1, res_1, ...)``, body ``q`` reading
    ``arg_q`` and writing ``res_q`` over variables of its own (``a5_q``). The
    statements are merged in proportion to the bodies' lengths, so that all of them
    run alongside to their ends; each body's statements keep their order. The
    function is always inlined: its one caller passes arrays the compiler then knows.

    Examples
    --------
    >>> body = translate(["casadi_real a0;", "a0=arg[0][1];", "a0=cos(a0);",
    ...                   "res[0][0]=a0;"], "rhs")
    >>> print(interleaved_function([body, body], "demo_x2"))
    static inline __attribute__((always_inline)) void demo_x2(const cpfv *const *arg_0, \
cpfv *const *res_0, const cpfv *const *arg_1, cpfv *const *res_1) {
      cpfv a0_0;
      cpfv a0_1;
      a0_0=arg_0[0][1];
      a0_1=arg_1[0][1];
      a0_0=cpfv_cos(a0_0);
      a0_1=cpfv_cos(a0_1);
      res_0[0][0]=a0_0;
      res_1[0][0]=a0_1;
    }
    """
    renamed = [_renamed(body, q) for q, body in enumerate(bodies)]
    declarations = [s for body in renamed for s in body if s.startswith("cpfv ")]
    work = [[s for s in body if not s.startswith("cpfv ")] for body in renamed]
    # statement k of a body of m runs at the fraction (k + 1) / m of the whole
    order = sorted((Fraction(k + 1, len(body)), q, k) for q, body in enumerate(work)
                   for k in range(len(body)))
    params = ", ".join(f"const cpfv *const *arg_{q}, cpfv *const *res_{q}"
                       for q in range(len(bodies)))
    lines = [f"static inline __attribute__((always_inline)) void {name}({params}) {{",
             *(f"  {d}" for d in declarations),
             *(f"  {work[q][k]}" for _, q, k in order), "}"]
    return "\n".join(lines)
