"""Python printed from a CasADi graph: the NumPy backend of models too large for SymPy.

A spatial robot's model comes from recursions in CasADi (:mod:`symbolic.spatial.recursive`);
SymPy would take minutes to differentiate it at 10 joints. Its NumPy module is therefore
printed from the very CasADi functions the C file is generated from, instruction by
instruction (``Function.instruction_id`` and friends), so the two backends run the same
operations in the same order and give the same doubles up to the libm's sin and cos. Only
numbers (``repr`` of floats) and the printer's own names reach the text.
"""

from __future__ import annotations

from typing import Sequence

import casadi as ca

from .codegen import FunctionSpec

__all__ = ["python_function"]

_BINARY = {
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
    ca.OP_ATAN2: "atan2({0}, {1})",
    ca.OP_POW: "{0} ** {1}",
    ca.OP_CONSTPOW: "{0} ** {1}",
    ca.OP_HYPOT: "hypot({0}, {1})",
    ca.OP_FMIN: "min({0}, {1})",
    ca.OP_FMAX: "max({0}, {1})",
    # Comparisons and logic are 0.0 or 1.0, as C's (x<y), (x&&y) are 0 or 1 in a double; any
    # non-zero (NaN included) is true in both languages.
    ca.OP_LT: "float({0} < {1})",
    ca.OP_LE: "float({0} <= {1})",
    ca.OP_EQ: "float({0} == {1})",
    ca.OP_NE: "float({0} != {1})",
    ca.OP_AND: "float(bool({0}) and bool({1}))",
    ca.OP_OR: "float(bool({0}) or bool({1}))",
    # C's (c?x:0): the unselected x is computed all the same (an SX graph has no jumps), so it
    # must be finite in Python, which raises on 1/0 where C returns inf.
    ca.OP_IF_ELSE_ZERO: "({1} if {0} else 0.0)",
}
_UNARY = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_NEG: "-{0}",
    ca.OP_SIN: "sin({0})",
    ca.OP_COS: "cos({0})",
    ca.OP_TAN: "tan({0})",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_TWICE: "2.0 * {0}",
    ca.OP_SQRT: "sqrt({0})",
    ca.OP_INV: "1.0 / {0}",
    ca.OP_FABS: "abs({0})",
    ca.OP_ACOS: "acos({0})",
    ca.OP_ASIN: "asin({0})",
    ca.OP_ATAN: "atan({0})",
    ca.OP_EXP: "exp({0})",
    ca.OP_LOG: "log({0})",
    ca.OP_NOT: "float(not {0})",
    ca.OP_SIGN: "(-1.0 if {0} < 0 else 1.0 if {0} > 0 else {0})",
}
#: What a printed module must import from math.
MATH_NAMES = ("acos", "asin", "atan", "atan2", "cos", "exp", "hypot", "log", "sin", "sqrt", "tan")


def python_function(fn: ca.Function, spec: FunctionSpec) -> list[str]:
    """The lines of ``def <spec.name>(<inputs>)``: ``fn``'s instructions, outputs as NumPy arrays.

    ``fn``'s outputs are row-major flattenings (as :func:`symbolic.codegen.model_casadi_functions`
    makes them); each is returned with the shape ``spec`` gives it.
    """
    args = ", ".join(spec.inputs)
    lines = [f"def {spec.name}({args}):", f'    """{", ".join(o for o, _, _ in spec.outputs)} at ({args})."""']
    sizes = [r * c for _, r, c in spec.outputs]
    lines += [f"    o{i} = np.empty({size})" for i, size in enumerate(sizes)]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins: Sequence[int] = fn.instruction_input(k)
        outs: Sequence[int] = fn.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{outs[0]} = float({spec.inputs[ins[0]]}[{ins[1]}])")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    o{outs[0]}[{outs[1]}] = w{ins[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{outs[0]} = {float(fn.instruction_constant(k))!r}")
        elif op in _BINARY:
            lines.append(f"    w{outs[0]} = " + _BINARY[op].format(f"w{ins[0]}", f"w{ins[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{outs[0]} = " + _UNARY[op].format(f"w{ins[0]}"))
        else:
            raise ValueError(f"the Python printer has no rule for CasADi operation {op} in {fn.name()}")
    results = []
    for i, (_, r, c) in enumerate(spec.outputs):
        results.append(f"o{i}" if c == 1 else f"o{i}.reshape({r}, {c})")
    lines.append(f"    return {', '.join(results)}")
    return lines
