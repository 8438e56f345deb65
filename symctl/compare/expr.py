"""Safe translation of a closed-form expression string into a CasADi SX expression.

The string is parsed with :func:`ast.parse` and only a whitelist of node types is translated
(numbers, names bound in the spec, + - * / **, unary minus and a fixed set of functions).
Nothing is ever passed to ``eval``; anything outside the whitelist is a
:class:`~symctl.errors.CompareSpecError` that names the term and the construct.
"""

from __future__ import annotations

import ast

import casadi as ca

from symctl.errors import CompareSpecError

__all__ = ["to_casadi", "FUNCTIONS"]

FUNCTIONS = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin, "acos": ca.acos,
    "atan": ca.atan, "atan2": ca.atan2, "sqrt": ca.sqrt, "exp": ca.exp, "log": ca.log,
    "abs": ca.fabs, "sign": ca.sign, "tanh": ca.tanh,
}

_BINOPS = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b}


def to_casadi(text: str, symbols: dict, where: str):
    """Translate ``text`` using ``symbols`` (name -> SX or float); ``where`` names the term."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise CompareSpecError(f"{where}: cannot parse {text!r} ({exc.msg})") from None

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in symbols:
                raise CompareSpecError(
                    f"{where}: unknown symbol '{node.id}' in {text!r}, expected one of {sorted(symbols)}"
                )
            return symbols[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = walk(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            fn = FUNCTIONS.get(node.func.id)
            if fn is None:
                raise CompareSpecError(
                    f"{where}: function '{node.func.id}' is not allowed, expected one of {sorted(FUNCTIONS)}"
                )
            return fn(*[walk(a) for a in node.args])
        raise CompareSpecError(
            f"{where}: construct {type(node).__name__} is not allowed in {text!r} "
            "(numbers, symbols, + - * / **, and whitelisted functions only)"
        )

    return walk(tree)
