"""Whitelist parser for the expressions in spec files (dynamics, metrics).

Spec files come from users, so an expression is *data*, never code: the text is
turned into a syntax tree with ``ast.parse`` (which only parses, it executes
nothing) and that tree is walked with an explicit whitelist. Anything not on the
list is an `InputError` naming the file, the field and what was found.

Grammar (Python syntax, restricted)::

    expr   := number | name | "(" expr ")" | ("+" | "-") expr
            | expr ("+" | "-" | "*" | "/" | "**") expr
            | func "(" expr ("," expr)* ")"
    name   := a declared state or parameter | pi | e
    func   := sin cos tan asin acos atan atan2 sinh cosh tanh exp log sqrt abs min max

One walker, two backends: `parse_expression` builds a CasADi SX graph (what the
verifier works on), `to_sympy` builds a SymPy expression (reports, symbolic
checks). Both accept exactly the same language because they share the walker.

Numbers mean what they say: a literal is the decimal as written (``0.1`` is 1/10,
read from the source text, not from the float), and the walker folds every
subexpression of constants exactly (SymPy). With a `ConstantPool`, the CasADi
backend emits each folded constant as a parameter symbol, so CasADi never folds
(and rounds) constants itself, and records the domain condition of every
operation that needs one (`sqrt`, `log`, division, powers, `asin`, `acos`,
`tan`) on its operand as written: ``sqrt(x)*sqrt(x)`` requires x >= 0 even
though CasADi simplifies the product to ``x``.
"""

from __future__ import annotations

import ast
import keyword
import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from typing import Any

import casadi as ca
import sympy

from certificates.errors import InputError
from certificates.exact_constants import ConstantError, ConstantPool
from certificates.validate import exact_value, key_text, show  # noqa: F401  (re-exported for callers)

MAX_LENGTH = 10_000  # characters of one expression
MAX_DEPTH = 100  # nesting depth of the syntax tree
MAX_LITERAL = 1e12  # same bound as validate.MAX_MAGNITUDE: larger numbers are typos
MAX_EXPONENT = 100  # |k| in x**k for a constant k

# name -> (min arity, max arity or None for "any")
FUNCTIONS: dict[str, tuple[int, int | None]] = {
    "sin": (1, 1), "cos": (1, 1), "tan": (1, 1), "asin": (1, 1), "acos": (1, 1),
    "atan": (1, 1), "atan2": (2, 2), "sinh": (1, 1), "cosh": (1, 1), "tanh": (1, 1),
    "exp": (1, 1), "log": (1, 1), "sqrt": (1, 1), "abs": (1, 1),
    "min": (2, None), "max": (2, None),
}
CONSTANTS = {"pi": math.pi, "e": math.e}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

# What a rejected node is, in words a spec author understands.
_FORBIDDEN = {
    ast.Attribute: "attribute access ('.')", ast.Subscript: "subscript ('[...]')",
    ast.Lambda: "lambda", ast.ListComp: "comprehension", ast.SetComp: "comprehension",
    ast.DictComp: "comprehension", ast.GeneratorExp: "generator expression",
    ast.Compare: "comparison", ast.BoolOp: "boolean operator (and/or)",
    ast.IfExp: "if-expression", ast.JoinedStr: "f-string", ast.FormattedValue: "f-string",
    ast.NamedExpr: "assignment expression (':=')", ast.Tuple: "tuple", ast.List: "list",
    ast.Dict: "dict", ast.Set: "set", ast.Starred: "starred argument", ast.Slice: "slice",
    ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield",
}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_CHAINABLE = (ast.Add, ast.Sub, ast.Mult, ast.Div)  # left-associative, walked iteratively
_BAD_BINOPS = {
    ast.BitXor: "'^' (use ** for powers)", ast.FloorDiv: "'//'", ast.Mod: "'%'",
    ast.MatMult: "'@'", ast.LShift: "'<<'", ast.RShift: "'>>'", ast.BitOr: "'|'",
    ast.BitAnd: "'&'",
}


class _Reject(Exception):
    """Internal: what was wrong and where; turned into an InputError by the caller."""

    def __init__(self, what: str, node: ast.AST | None = None):
        col = getattr(node, "col_offset", None)
        super().__init__(f"{what} at column {col + 1}" if col is not None else what)


class _CasadiBackend:
    """Builds a CasADi SX expression; names map to given SX values.

    With a `ConstantPool`, constants become the pool's parameter symbols and domain
    conditions are recorded there; without one, constants are floats.
    """

    def __init__(self, symbols: Mapping[str, ca.SX], pool: ConstantPool | None = None,
                 field: str = ""):
        self.symbols = symbols
        self.pool, self.field = pool, field
        self.funcs: dict[str, Callable] = {
            "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "asin": ca.asin, "acos": ca.acos,
            "atan": ca.atan, "atan2": ca.atan2, "sinh": ca.sinh, "cosh": ca.cosh,
            "tanh": ca.tanh, "exp": ca.exp, "log": ca.log, "sqrt": ca.sqrt, "abs": ca.fabs,
            "min": ca.fmin, "max": ca.fmax,
        }

    def constant(self, value) -> ca.SX:
        """The exact real `value` (a SymPy number) as a graph node."""
        if self.pool is None:
            return ca.SX(float(value))
        try:
            return self.pool.symbol(value)
        except ConstantError as err:
            raise _Reject(str(err)) from None

    def name(self, name: str) -> ca.SX:
        return self.symbols[name]

    def require(self, kind: str, arg: ca.SX, op: str) -> None:
        if self.pool is not None:
            self.pool.require(kind, arg, f"{op} in {self.field}" if self.field else op)

    def power(self, a: ca.SX, b: ca.SX, exponent) -> ca.SX:
        """a**b; `exponent` is b's exact value when b is a constant (else None)."""
        if exponent is not None and exponent.is_Integer:
            if exponent < 0:
                self.require("nonzero", a, "a negative power")
            return a ** int(exponent)  # a constant integer exponent: also for a < 0
        if exponent is None or exponent < 0:
            self.require("pos", a, "a power" if exponent is not None
                         else "a power with a variable exponent")
        else:
            self.require("nonneg", a, "a fractional power")
        return a ** b

    def call(self, fname: str, args: list[ca.SX]) -> None:
        """Record the domain condition of function `fname` on its arguments."""
        if fname == "sqrt":
            self.require("nonneg", args[0], "sqrt")
        elif fname == "log":
            self.require("pos", args[0], "log")
        elif fname in ("asin", "acos"):
            self.require("unit", args[0], fname)
        elif fname == "tan":
            self.require("nonzero", ca.cos(args[0]), "tan")

    def check(self, value: ca.SX, node: ast.AST) -> ca.SX:
        # CasADi folds constants (x - x -> 0, x/0 -> inf); a non-finite constant
        # anywhere in the graph would poison every proof, so refuse it here.
        if value.is_constant() and not math.isfinite(float(value)):
            raise _Reject("subexpression evaluates to a non-finite constant", node)
        return value


class _SympyBackend:
    """Builds a SymPy expression; `rational` turns float literals into exact rationals."""

    def __init__(self, symbols: Mapping[str, sympy.Symbol], rational: bool = False):
        self.symbols = symbols
        self.rational = rational
        self.funcs: dict[str, Callable] = {
            "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan, "asin": sympy.asin,
            "acos": sympy.acos, "atan": sympy.atan, "atan2": sympy.atan2, "sinh": sympy.sinh,
            "cosh": sympy.cosh, "tanh": sympy.tanh, "exp": sympy.exp, "log": sympy.log,
            "sqrt": sympy.sqrt, "abs": sympy.Abs, "min": sympy.Min, "max": sympy.Max,
        }

    def constant(self, value):
        if self.rational or value.is_Integer or not value.is_Rational:
            return value
        return sympy.Float(value, 17)

    def name(self, name: str):
        return self.symbols[name]

    def require(self, kind, arg, op) -> None:
        pass

    def power(self, a, b, exponent):
        return a ** b

    def call(self, fname, args) -> None:
        pass

    def check(self, value, node: ast.AST):
        if value.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan):
            raise _Reject("subexpression evaluates to a non-finite constant", node)
        return value


_CONST_OPS: dict[type, Callable] = {
    ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b, ast.Pow: lambda a, b: a**b,
}
_SYMPY_FUNCTIONS = {
    "sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan, "asin": sympy.asin,
    "acos": sympy.acos, "atan": sympy.atan, "atan2": sympy.atan2, "sinh": sympy.sinh,
    "cosh": sympy.cosh, "tanh": sympy.tanh, "exp": sympy.exp, "log": sympy.log,
    "sqrt": sympy.sqrt, "abs": sympy.Abs, "min": sympy.Min, "max": sympy.Max,
}
SYMPY_CONSTANTS = {"pi": sympy.pi, "e": sympy.E}
MAX_CONST_BITS = 1 << 16  # bits of a folded rational constant (numerator + denominator)


def _const_bits(q) -> int:
    return int(q.p).bit_length() + int(q.q).bit_length() if q.is_Rational else 0


def literal_value(text: str | None, value: int | float):
    """The exact value of a literal: its decimal text when known, else the number."""
    if isinstance(value, int):
        return sympy.Integer(value)
    if text is not None:
        try:
            q = Fraction(Decimal(text.replace("_", "")))
        except (InvalidOperation, ValueError):
            q = None
        if q is not None:
            return sympy.Rational(q.numerator, q.denominator)
    f = exact_value(value)
    return sympy.Rational(f.numerator, f.denominator)


class _Walker:
    """Walks a syntax tree with the whitelist; the backend builds the result.

    Every visit returns ``(value, const)`` where `const` is the exact value (a
    SymPy number) of a subtree made only of constants (None otherwise). Such a
    subtree is folded here, exactly, and handed to the backend as one constant, so
    absurd literals and exponents are caught before any backend sees them and no
    backend rounds. `text` is the expression's source, for the literals' digits;
    `exact_names` gives declared names with a constant value (parameters).
    """

    def __init__(self, backend, names: Iterable[str], text: str | None = None,
                 exact_names: Mapping[str, Any] | None = None):
        self.backend = backend
        self.names = set(names)
        self.text = text
        self.exact_names = dict(exact_names or {})

    def visit(self, node: ast.AST, depth: int = 0):
        if depth > MAX_DEPTH:
            raise _Reject(f"expression nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            return self._constant(node)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.UnaryOp):
            return self._unary(node, depth)
        if isinstance(node, ast.BinOp):
            return self._binary(node, depth)
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        what = _FORBIDDEN.get(type(node), f"'{type(node).__name__}'")
        raise _Reject(f"{what} is not allowed", node)

    def _constant(self, node: ast.Constant):
        v = node.value
        if isinstance(v, bool) or not isinstance(v, int | float):
            kind = {str: "string", bytes: "bytes", complex: "complex number"}.get(
                type(v), repr(v))
            raise _Reject(f"{kind} literal is not allowed", node)
        if isinstance(v, float) and not math.isfinite(v):
            raise _Reject("number literal is not finite", node)
        if abs(v) > MAX_LITERAL:
            raise _Reject(f"number literal larger than {MAX_LITERAL:g}", node)
        seg = None
        if self.text is not None and getattr(node, "end_col_offset", None) is not None:
            seg = ast.get_source_segment(self.text, node)
        elif hasattr(v, "text"):  # a bare YAML number that kept its digits
            seg = v.text
        q = literal_value(seg, v)
        return self.backend.constant(q), q

    def _name(self, node: ast.Name):
        n = node.id
        if n.startswith("__"):
            raise _Reject(f"name {show(n)} is not allowed (dunder)", node)
        if n in FUNCTIONS:
            raise _Reject(f"function {n!r} must be called, e.g. {n}(x)", node)
        if n not in self.names and n not in CONSTANTS:
            known = sorted(self.names)
            raise _Reject(f"unknown name {show(n)} (declared: {', '.join(known) or 'none'};"
                          " constants: pi, e)", node)
        q = SYMPY_CONSTANTS.get(n, self.exact_names.get(n))
        if q is not None:
            return self.backend.constant(q), q
        return self.backend.name(n), None

    def _unary(self, node: ast.UnaryOp, depth: int):
        if not isinstance(node.op, ast.UAdd | ast.USub):
            what = {ast.Not: "'not'", ast.Invert: "'~'"}.get(type(node.op), "operator")
            raise _Reject(f"unary {what} is not allowed", node)
        value, const = self.visit(node.operand, depth + 1)
        if isinstance(node.op, ast.USub):
            if const is not None:
                return self.backend.constant(-const), -const
            value = self.backend.check(-value, node)
        return value, const

    def _binary(self, node: ast.BinOp, depth: int):
        # A long sum or product (a + b + c + ...) is a left-leaning chain in the
        # tree; walk that chain in a loop so that its length does not count as
        # nesting depth (only real nesting such as parentheses does).
        chain = []
        while isinstance(node, ast.BinOp) and type(node.op) in _CHAINABLE:
            chain.append(node)
            node = node.left
        if chain:
            acc = self.visit(node, depth + 1)
            for link in reversed(chain):
                acc = self._apply(link, acc, self.visit(link.right, depth + 1))
            return acc
        left = self.visit(node.left, depth + 1)
        return self._apply(node, left, self.visit(node.right, depth + 1))

    def _apply(self, node: ast.BinOp, left, right):
        """Combine two visited operands with the (whitelisted) operator of `node`."""
        op = type(node.op)
        if op not in _BINOPS:
            raise _Reject(f"operator {_BAD_BINOPS.get(op, op.__name__)} is not allowed", node)
        (a, ca_), (b, cb) = left, right
        if op is ast.Pow and cb is not None and abs(float(cb)) > MAX_EXPONENT:
            raise _Reject(f"exponent {float(cb):g} is larger than {MAX_EXPONENT} in "
                          "magnitude", node)
        if op is ast.Div and cb == 0:
            raise _Reject("division by zero", node)
        if ca_ is not None and cb is not None:
            const = self._fold(op, ca_, cb, node)
            return self.backend.constant(const), const
        if op is ast.Pow:
            return self.backend.check(self.backend.power(a, b, cb), node), None
        if op is ast.Div:
            self.backend.require("nonzero", b, "a division")
        result = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
                  ast.Div: lambda: a / b}[op]()
        return self.backend.check(result, node), None

    def _fold(self, op, a, b, node):
        """Exact value of ``a op b`` for constants a, b, checked to be a real number
        of sane size (the same bounds as literals)."""
        if op is ast.Pow and a.is_Rational and b.is_Integer and \
                abs(int(b)) * _const_bits(a) > MAX_CONST_BITS:
            raise _Reject("constant subexpression too large to fold exactly", node)
        try:
            const = _CONST_OPS[op](a, b)
        except (ArithmeticError, ValueError, TypeError):
            raise _Reject("constant subexpression is undefined or overflows", node) from None
        return self._checked(const, node)

    def _checked(self, const, node):
        if const.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan) or const.is_real is not True:
            raise _Reject("constant subexpression is undefined or not a real number", node)
        if _const_bits(const) > MAX_CONST_BITS:
            raise _Reject("constant subexpression too large to fold exactly", node)
        try:
            big = abs(float(const)) > MAX_LITERAL
        except (TypeError, ValueError, OverflowError):
            big = True
        if big:
            raise _Reject(f"constant subexpression larger than {MAX_LITERAL:g}", node)
        return const

    def _call(self, node: ast.Call, depth: int):
        if not isinstance(node.func, ast.Name):
            raise _Reject("only plain function names may be called (e.g. sin(x))", node)
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise _Reject(f"call of unknown function {show(fname)} (allowed: "
                          f"{', '.join(sorted(FUNCTIONS))})", node)
        if node.keywords:
            raise _Reject(f"keyword arguments in {fname}() are not allowed", node)
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise _Reject(f"starred arguments in {fname}() are not allowed", node)
        lo, hi = FUNCTIONS[fname]
        k = len(node.args)
        if k < lo or (hi is not None and k > hi):
            want = f"{lo}" if lo == hi else f"at least {lo}"
            raise _Reject(f"{fname}() takes {want} argument{'s' if lo > 1 else ''}, got {k}",
                          node)
        visited = [self.visit(a, depth + 1) for a in node.args]
        args = [v for v, _ in visited]
        consts = [c for _, c in visited]
        if all(c is not None for c in consts):
            try:
                const = _SYMPY_FUNCTIONS[fname](*consts)
            except (ArithmeticError, ValueError, TypeError):
                raise _Reject(f"{fname}() of these constants is undefined", node) from None
            const = self._checked(const, node)
            return self.backend.constant(const), const
        self.backend.call(fname, args)
        fn = self.backend.funcs[fname]
        result = args[0]
        if hi is None:  # min/max: fold pairwise
            for a in args[1:]:
                result = fn(result, a)
        else:
            result = fn(*args)
        return self.backend.check(result, node), None


def _parse_tree(text: Any, source: str, field: str) -> ast.AST | int | float:
    """Syntax tree of `text`, or the number itself when `text` is a bare number."""
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        kind = {bool: "a boolean", type(None): "nothing", list: "a list", dict: "a mapping"}.get(
            type(text), type(text).__name__)
        raise InputError(source, field, f"expected an expression (string or number), got {kind}")
    if not isinstance(text, str):
        return text
    if not text.strip():
        raise InputError(source, field, "expected an expression, got an empty string")
    if len(text) > MAX_LENGTH:
        raise InputError(source, field, f"expression longer than {MAX_LENGTH} characters")
    try:
        with warnings.catch_warnings():  # e.g. SyntaxWarning on odd literals: not our output
            warnings.simplefilter("ignore")
            return ast.parse(text.strip(), mode="eval").body
    except SyntaxError as err:
        col = f" at column {err.offset}" if err.offset else ""
        raise InputError(source, field, f"invalid expression {_snippet(text)}: syntax error"
                         f"{col} ({' '.join(str(err.msg).split())})") from None
    except (ValueError, RecursionError, MemoryError, OverflowError):
        raise InputError(source, field, f"invalid expression {_snippet(text)}: "
                         "too deeply nested or too large to parse") from None


def _snippet(text: str | int | float, width: int = 60) -> str:
    if not isinstance(text, str):
        return show(text)
    s = text.strip()
    return repr(s if len(s) <= width else s[: width - 3] + "...")


def _walk(text: Any, backend, names: Iterable[str], source: str, field: str,
          exact_names: Mapping[str, Any] | None = None):
    tree = _parse_tree(text, source, field)
    walker = _Walker(backend, names, text.strip() if isinstance(text, str) else None,
                     exact_names)
    if not isinstance(tree, ast.AST):  # a bare YAML number
        tree = ast.Constant(tree)
    try:
        return walker.visit(tree)[0]
    except _Reject as err:
        raise InputError(source, field, f"invalid expression {_snippet(text)}: {err}") \
            from None
    except (RecursionError, MemoryError):
        raise InputError(source, field, f"invalid expression {_snippet(text)}: "
                         "too complex") from None


def parse_expression(text: str | int | float, symbols: Mapping[str, ca.SX], *, source: str,
                     field: str, pool: ConstantPool | None = None,
                     exact_names: Mapping[str, Any] | None = None) -> ca.SX:
    """Parse a spec expression into a CasADi SX scalar.

    Parameters
    ----------
    text : str or int or float
        The expression (a bare number is accepted too).
    symbols : dict of str -> casadi.SX
        Names the expression may use (states, parameters, time), each a scalar SX
        (a symbol, or a constant for substituted parameters).
    source, field : str
        File and dotted field path, for the error message.
    pool : ConstantPool, optional
        Where constants become parameter symbols and domain conditions are
        recorded (see the module docstring); without it constants are floats.
    exact_names : dict of str -> SymPy number, optional
        Names in `symbols` that stand for constants (parameters), exactly.

    Returns
    -------
    casadi.SX, shape (1, 1)

    Raises
    ------
    InputError
        For anything outside the whitelist grammar (see module docstring).
    """
    return _walk(text, _CasadiBackend(symbols, pool, field), symbols.keys(), source, field,
                 exact_names)


def to_sympy(text: str | int | float, names: Iterable[str], *, source: str = "expression",
             field: str = "", rational: bool = False) -> sympy.Expr:
    """Parse a spec expression into SymPy, with the same whitelist as `parse_expression`.

    Parameters
    ----------
    text : str or int or float
    names : iterable of str
        Allowed names; each becomes a real SymPy symbol of that name.
    rational : bool
        Turn float literals into exact rationals of their decimal form (0.1 -> 1/10).

    Returns
    -------
    sympy.Expr
    """
    names = list(names)
    symbols = {n: sympy.Symbol(n, real=True) for n in names}
    return _walk(text, _SympyBackend(symbols, rational), names, source, field)


def check_name(source: str, field: str, name: Any) -> str:
    """A name a spec may declare (state or parameter): an ASCII identifier that the
    expression grammar can refer to, not a function, constant, keyword or dunder."""
    if not isinstance(name, str) or not name.isascii() or not name.isidentifier():
        raise InputError(source, field, f"expected an identifier name (letters, digits, _), "
                         f"got {show(name)}")
    if name.startswith("__"):
        raise InputError(source, field, f"name {show(name)} is not allowed (dunder)")
    if keyword.iskeyword(name):
        raise InputError(source, field, f"name {name!r} is a reserved word")
    if name in RESERVED:
        raise InputError(source, field, f"name {name!r} is reserved (function or constant)")
    return name
