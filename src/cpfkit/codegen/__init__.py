"""C code generation of the coordinated path-following controller.

:mod:`~cpfkit.codegen.package` turns the per-robot CasADi Functions of
:mod:`cpfkit.symbolic.robot` (controller, closed-loop RHS, RK4 step, xi) and
the hand-written templates into a standalone C99 package;
:mod:`~cpfkit.codegen.build` compiles it (cached by hash) and
:mod:`~cpfkit.codegen.binding` loads it with ctypes. With a board,
:mod:`~cpfkit.codegen.firmware` adds a self-checking firmware of the controller
(:mod:`~cpfkit.codegen.board` describes the boards, and
:mod:`~cpfkit.codegen.check_cases` gives its inputs and references).
"""

from __future__ import annotations

from cpfkit.codegen.package import CPackage, generate_package, library_sources, write_package

__all__ = ["CPackage", "generate_package", "library_sources", "write_package"]
