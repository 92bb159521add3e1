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
"""

from __future__ import annotations

import re

from cpfkit.errors import CodegenError

__all__ = ["MAPPED_FUNCTIONS", "VectorCodegenError", "vector_function", "worker_body"]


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
    out = [f"static void {name}(const cpfv *const *arg, cpfv *const *res) {{"]
    for k, line in enumerate(lines, start=1):
        statement = _statement(line)
        if statement is None:
            continue
        if not statement:
            mapped = ", ".join(sorted([*MAPPED_FUNCTIONS, *_BINARY_FUNCTIONS]))
            raise VectorCodegenError(f"{name}, statement {k}: {line!r} has no vector form "
                                     f"(mapped: + - * /, comparisons, ! && ||, ?:, {mapped})")
        out.append(f"  {statement}")
    out.append("}")
    return "\n".join(out)
