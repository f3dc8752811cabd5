"""Expressions -> values: each node is compiled once into a function of the environment.

Numbers carry their dimension (:mod:`scaractl.lang.units`): ``+``, ``-``, comparisons, ``min``
and ``max`` need the same unit on both sides, and a bare number there takes the other side's
unit (``P1.z + 30`` is in mm); ``*`` and ``/`` combine units (``60 mm / 2 s`` is a speed).
Points add and subtract in the same frame, scale by bare numbers, and give their coordinates
(``P1.z``) with the coordinate's unit. A result that is not a finite number (division by zero,
``sqrt(-1)``, an overflow) is an error at the expression that made it.

The environment ``env`` gives ``env.lookup(node, target)`` (the value of a name, or a
:class:`~scaractl.lang.values.Problem`) and ``env.here`` (the current target, a Point).
"""

from __future__ import annotations

import math
import operator

from scaractl.lang import ast, fastnodes
from scaractl.lang import units as u
from scaractl.lang.values import (Measured, Number, Point, Problem, axes_of, gather, in_kind,
                                  kind_name, within_range)

#: What each function takes, for messages.
FUNCTIONS = {"sin": "an angle", "cos": "an angle", "tan": "an angle",
             "atan2": "two numbers of one unit (y, x)", "sqrt": "a number >= 0",
             "abs": "a number", "min": "numbers of one unit", "max": "numbers of one unit",
             "offs": "a Cartesian point and dx, dy, dz (mm)"}
_ANGLE = u.ANGLE.dim
_COMPARE = {"<": operator.lt, ">": operator.gt, "<=": operator.le, ">=": operator.ge,
            "=": operator.eq, "==": operator.eq, "<>": operator.ne}


def compile_expr(node: ast.Expr, source, target: bool = False):
    """``node`` -> ``f(env)`` giving a :class:`Number` or a :class:`Point`. ``source`` names the
    node's text in messages; ``target``: the node stands where a point is expected."""
    return _Compiler(source).compile(node, target)


def _constant(node) -> bool:
    """Whether ``node`` names nothing (no name, no Here): its value never changes."""
    if isinstance(node, (ast.Name, ast.Here, ast.PalletPoint)):
        return False
    if isinstance(node, ast.Quantity):
        return True
    for child in (getattr(node, "values", None) or getattr(node, "operands", None)
                  or getattr(node, "args", None) or ()):
        if not _constant(child):
            return False
    for name in ("operand", "base", "value"):
        child = getattr(node, name, None)
        if child is not None and not isinstance(child, (float, int)) and not _constant(child):
            return False
    return True


def _once(f):
    """``f`` computed at its first call and remembered (its value, or its problem)."""
    memo: list = []

    def g(env):
        if not memo:
            try:
                memo.append((f(env), None))
            except Problem as problem:
                memo.append((None, problem))
        value, problem = memo[0]
        if problem is not None:
            raise problem
        return value
    return g


def _finite(x: float, node, source) -> float:
    if not math.isfinite(x):
        raise Problem.at(node.span, f"'{source.text_of(node.span)}' is not a finite number "
                         f"(got {x})", "a division by zero or an overflow")
    return x


def literal_point(node) -> Point | None:
    """The point of a literal ``(x, y, z, phi)`` or ``J(j1, j2, j3, j4)`` of four numbers as
    written, as its compiled expression gives it, when that needs no message: every value a
    number of its axis's unit (or bare), finite, within its kind's range. Else ``None``: the
    compiled expression says what is wrong. (A CAM program's targets are such literals; this
    is their expansion without compiling one function per target.)"""
    frame = "joint" if type(node) is ast.JointLiteral else "cartesian"
    if len(node.values) != 4:
        return None
    values = []
    for v, (dim, bare, largest) in zip(node.values, _LITERAL_AXES[frame]):
        if type(v) is not ast.Quantity:
            return None
        if v.unit is None:     # as c_Quantity and in_kind compute it
            x = v.value * bare
        else:
            factor, unit_dim = u.UNITS[v.unit]
            if unit_dim != dim:
                return None
            x = v.value * factor
        if not -largest <= x <= largest:   # (so v.value is finite: every factor is, and not 0)
            return None
        values.append(x)
    return fastnodes.value_point(frame, tuple(values))


#: Per frame, each axis's (dimension, factor of a bare number, largest magnitude).
_LITERAL_AXES = {frame: tuple((kind.dim, u.bare_factor(kind.dim), kind.largest)
                              for _, kind in axes_of(frame)) for frame in ("cartesian", "joint")}


class _Compiler:
    def __init__(self, source) -> None:
        self.source = source

    def text(self, node) -> str:
        return f"'{self.source.text_of(node.span)}'"

    def compile(self, node, target: bool = False):
        method = getattr(self, "c_" + type(node).__name__)
        if isinstance(node, ast.Name):
            return method(node, target)
        f = method(node)
        return _once(f) if _constant(node) else f

    def typed(self, node, what: str, want: type):
        """A sub-expression that must give a ``want`` (Number or Point): ``f(env)``."""
        inner = self.compile(node)
        wanted = "a number" if want is Number else "a point"

        def f(env):
            value = inner(env)
            if type(value) is not want:
                raise Problem.at(node.span, f"{what} must be {wanted}, got {kind_name(value)} "
                                 f"{self.text(node)}")
            return value
        return f

    def number(self, node, what: str):
        return self.typed(node, what, Number)

    def point(self, node, what: str):
        return self.typed(node, what, Point)

    # -- leaves --------------------------------------------------------------------------------

    def c_Quantity(self, node: ast.Quantity):
        if node.unit is None:
            value = Number(node.value)
        else:
            factor, dim = u.UNITS[node.unit]
            value = Number(node.value * factor, dim)
        return lambda env: value

    def c_Name(self, node: ast.Name, target: bool):
        return lambda env: env.lookup(node, target)

    def c_Here(self, node: ast.Here):
        return lambda env: env.here

    def _literal(self, node, frame: str):
        axes = axes_of(frame)
        if len(node.values) != 4:
            form = "J(j1, j2, j3, j4)" if frame == "joint" else "(x, y, z, phi)"
            count = len(node.values)

            def wrong(env):
                raise Problem.at(node.span, f"a {'joint' if frame == 'joint' else 'Cartesian'} "
                                 f"point needs 4 values {form}, got {count}")
            return wrong
        source = self.source
        # a number as written is a number: no check of its type (a CAM program's points are
        # four of them, and this is most of its expansion)
        parts = [(self.c_Quantity(v) if type(v) is ast.Quantity else self.number(v, axis), v, kind,
                  axis) for v, (axis, kind) in zip(node.values, axes)]

        def f(env):
            values, found = [], None
            for p, v, kind, axis in parts:
                try:
                    values.append(in_kind(Measured(p(env), v, source), kind, axis))
                except Problem as problem:   # every coordinate's problem, not only the first
                    found = (found or []) + problem.diagnostics
            if found:
                raise Problem(found)
            return Point(frame, tuple(values))
        return f

    def c_CartesianLiteral(self, node):
        return self._literal(node, "cartesian")

    def c_JointLiteral(self, node):
        return self._literal(node, "joint")

    # -- operators -----------------------------------------------------------------------------

    def c_Unary(self, node: ast.Unary):
        inner = self.compile(node.operand)
        if node.op == "NOT":
            truth = self.truth(node.operand, inner)
            return lambda env: Number(0.0 if truth(env) else 1.0)
        if node.op == "+":
            return inner

        def negate(env):
            value = inner(env)
            if type(value) is Point:
                return Point(value.frame, tuple(-v for v in value.values))
            return Number(-value.value, value.dim)
        return negate

    def truth(self, node, inner):
        """A condition: a bare number (a comparison gives 1 or 0), true when not 0."""
        def f(env):
            value = inner(env)
            if type(value) is not Number or value.dim != u.BARE:
                what = kind_name(value) if type(value) is Point else f"a {u.dim_text(value.dim)} value"
                raise Problem.at(node.span, f"a condition is a comparison or a bare number, got "
                                 f"{what} {self.text(node)}", "compare it: x > 0, n <> 3")
            return value.value != 0.0
        return f

    def c_Chain(self, node: ast.Chain):
        parts = [self.compile(o) for o in node.operands]
        ops = node.ops
        if ops[0] in ("AND", "OR"):
            truths = [self.truth(o, p) for o, p in zip(node.operands, parts)]
            want = ops[0] == "OR"

            def logic(env):   # short-circuit: IF n > 0 AND 10 / n > 1
                for t in truths:
                    if t(env) == want:
                        return Number(1.0 if want else 0.0)
                return Number(0.0 if want else 1.0)
            return logic
        steps = [self.operation(op, node.operands[k + 1], node) for k, op in enumerate(ops)]
        first, rest = parts[0], list(zip(steps, parts[1:]))

        def chain(env):
            value = first(env)
            for step, part in rest:
                value = step(value, part(env))
            return value
        return chain

    def operation(self, op: str, right_node, node):
        """``(left, right) -> result`` for one operator of a chain."""
        source, text = self.source, self.text

        def same_unit(a: Number, b: Number):
            if a.dim == b.dim:
                return a.value, b.value, a.dim
            if a.dim == u.BARE:
                return a.value * u.bare_factor(b.dim), b.value, b.dim
            if b.dim == u.BARE:
                return a.value, b.value * u.bare_factor(a.dim), a.dim
            raise Problem.at(node.span, f"'{op}' needs one unit on both sides, got "
                             f"{u.dim_text(a.dim)} and {u.dim_text(b.dim)} in {text(node)}")

        def kinds(a, b):
            raise Problem.at(node.span, f"'{op}' cannot take {kind_name(a)} and {kind_name(b)} "
                             f"in {text(node)}",
                             "points add and subtract in one frame and scale by bare numbers")

        def point_result(frame, values):
            within_range(values, frame, node.span, text(node))
            return Point(frame, values)

        if op in ("+", "-"):
            sign = 1.0 if op == "+" else -1.0

            def add(a, b):
                if type(a) is Number and type(b) is Number:
                    x, y, dim = same_unit(a, b)
                    return Number(_finite(x + sign * y, node, source), dim)
                if type(a) is Point and type(b) is Point and a.frame == b.frame:
                    return point_result(a.frame, tuple(x + sign * y for x, y in zip(a.values, b.values)))
                return kinds(a, b)
            return add
        if op in ("*", "/"):
            divide = op == "/"

            def scale(p: Point, k: Number):
                if k.dim != u.BARE:
                    raise Problem.at(node.span, f"a point scales by a bare number, got "
                                     f"{u.dim_text(k.dim)} in {text(node)}")
                if divide and k.value == 0.0:
                    raise Problem.at(right_node.span, f"division by zero: {text(right_node)} is 0")
                return point_result(p.frame, tuple(
                    _finite(x / k.value if divide else x * k.value, node, source) for x in p.values))

            def mul(a, b):
                if type(a) is Number and type(b) is Number:
                    if divide:
                        if b.value == 0.0:
                            raise Problem.at(right_node.span,
                                             f"division by zero: {text(right_node)} is 0")
                        dim = tuple(x - y for x, y in zip(a.dim, b.dim))
                        return Number(_finite(a.value / b.value, node, source), dim)
                    dim = tuple(x + y for x, y in zip(a.dim, b.dim))
                    return Number(_finite(a.value * b.value, node, source), dim)
                if type(a) is Point and type(b) is Number:
                    return scale(a, b)
                if type(a) is Number and type(b) is Point and not divide:
                    return scale(b, a)
                return kinds(a, b)
            return mul
        compare = _COMPARE[op]

        def comparison(a, b):
            if type(a) is Number and type(b) is Number:
                x, y, _ = same_unit(a, b)
                return Number(1.0 if compare(x, y) else 0.0)
            raise Problem.at(node.span, f"'{op}' compares numbers, got {kind_name(a)} and "
                             f"{kind_name(b)} in {text(node)}", "compare coordinates: P1.z > 50")
        return comparison

    # -- points --------------------------------------------------------------------------------

    def axis(self, frame: str, axis: str, span):
        for k, (name, kind) in enumerate(axes_of(frame)):
            if name == axis:
                return k, kind
        names = ", ".join(n for n, _ in axes_of(frame))
        raise Problem.at(span, f"a {'joint' if frame == 'joint' else 'Cartesian'} point has no "
                         f"coordinate '{axis}'", f"its coordinates: {names}")

    def c_Member(self, node: ast.Member):
        base = self.point(node.base, f"the point before '.{node.axis}'")

        def f(env):
            p = base(env)
            k, kind = self.axis(p.frame, node.axis, node.axis_span)
            return Number(p.values[k], kind.dim)
        return f

    def c_Replace(self, node: ast.Replace):
        base = self.point(node.base, f"the point before ':{node.axis}'")
        value = self.number(node.value, f":{node.axis}(...)")
        source = self.source

        def f(env):
            p = base(env)
            k, kind = self.axis(p.frame, node.axis, node.axis_span)
            v = in_kind(Measured(value(env), node.value, source), kind, node.axis)
            return Point(p.frame, p.values[:k] + (v,) + p.values[k + 1:])
        return f

    # -- functions -----------------------------------------------------------------------------

    def c_Function(self, node: ast.Function):
        name, args = node.name, node.args
        counts = {"atan2": (2, 2), "offs": (4, 4), "min": (1, 99), "max": (1, 99)}.get(name, (1, 1))
        if not counts[0] <= len(args) <= counts[1]:
            def wrong(env):
                raise Problem.at(node.span, f"{name} takes {FUNCTIONS[name]}, got "
                                 f"{len(args)} value{'s' if len(args) != 1 else ''}")
            return wrong
        if name == "offs":
            return self.offs(node)
        values = [self.number(a, f"the value of {name}") for a in args]
        source = self.source

        def angle(a: Number, arg) -> float:
            if a.dim not in (u.BARE, _ANGLE):
                raise Problem.at(arg.span, f"{name} takes an angle (deg or rad; bare: deg), "
                                 f"got {u.dim_text(a.dim)} {self.text(arg)}")
            return math.radians(a.value)

        if name in ("sin", "cos", "tan"):
            fn, (v,), (arg,) = getattr(math, name), values, args
            return lambda env: Number(_finite(fn(angle(v(env), arg)), node, source))
        if name == "sqrt":
            (v,), (arg,) = values, args

            def sqrt(env):
                a = v(env)
                if a.value < 0:
                    raise Problem.at(arg.span, f"sqrt of a negative number: {self.text(arg)} "
                                     f"is {a.describe()}")
                if any(p % 2 for p in a.dim):
                    raise Problem.at(arg.span, f"sqrt of {u.dim_text(a.dim)}: that unit has no "
                                     "square root")
                return Number(math.sqrt(a.value), tuple(p // 2 for p in a.dim))
            return sqrt
        if name == "abs":
            (v,) = values
            return lambda env: (lambda a: Number(abs(a.value), a.dim))(v(env))
        def unified(env):
            got = [v(env) for v in values]
            dim = next((a.dim for a in got if a.dim != u.BARE), u.BARE)
            for a, arg in zip(got, args):
                if a.dim not in (u.BARE, dim):
                    raise Problem.at(arg.span, f"{name} takes numbers of one unit, got "
                                     f"{u.dim_text(dim)} and {u.dim_text(a.dim)} in "
                                     f"{self.text(node)}",
                                     "write every argument in the same unit (bare numbers "
                                     "take the others' unit)")
            return [a.value if a.dim == dim else a.value * u.bare_factor(dim) for a in got], dim

        if name == "atan2":
            def atan2(env):
                (y, x), _ = unified(env)
                return Number(math.degrees(math.atan2(y, x)), _ANGLE)
            return atan2
        pick = min if name == "min" else max

        def extreme(env):
            values_, dim = unified(env)
            return Number(pick(values_), dim)
        return extreme

    def c_PalletPoint(self, node: ast.PalletPoint):
        """``PALLET(name, i)`` (i counts row by row from 1) or ``PALLET(name, row, col)``."""
        from scaractl.lang.cell import whole_number

        args = node.args
        if len(args) not in (1, 2):
            def wrong(env):
                raise Problem.at(node.span, f"PALLET({node.name}, ...) takes a point number "
                                 f"or a row and a column, got {len(args)} values")
            return wrong
        values = [self.number(a, "a pallet's index") for a in args]

        def index(v, arg, what: str, high: int) -> int:
            n = v.value
            if v.dim != u.BARE:
                raise Problem.at(arg.span, f"{what} is a count, got {u.dim_text(v.dim)} "
                                 f"{self.text(arg)}")
            return whole_number(n, arg.span, f"{what} of PALLET {node.name}", 1, high)

        def f(env):
            pallet = env.pallet(node)
            got = [v(env) for v in values]
            if len(got) == 1:
                i = index(got[0], args[0], "the point", pallet.count) - 1
                return pallet.point(i // pallet.columns + 1, i % pallet.columns + 1)
            return pallet.point(index(got[0], args[0], "the row", pallet.rows),
                                index(got[1], args[1], "the column", pallet.columns))
        return f

    def offs(self, node: ast.Function):
        base = self.point(node.args[0], "the first value of Offs")
        deltas = [self.number(a, "an offset of Offs") for a in node.args[1:]]
        source, text = self.source, self.text

        def f(env):
            p = base(env)
            if p.frame != "cartesian":
                raise Problem.at(node.args[0].span, f"Offs takes a Cartesian point, got a joint "
                                 f"point {text(node.args[0])}")
            d = gather(*((lambda v=v, a=a, axis=axis: in_kind(Measured(v(env), a, source),
                                                              u.LENGTH, f"Offs {axis}"))
                         for v, a, axis in zip(deltas, node.args[1:], "xyz")))
            values = (p.values[0] + d[0], p.values[1] + d[1], p.values[2] + d[2], p.values[3])
            within_range(values, "cartesian", node.span, text(node))
            return Point("cartesian", values)
        return f


def compile_condition(node: ast.Expr, source):
    """``node`` -> ``f(env)`` giving True or False (a bare number, true when not 0)."""
    compiler = _Compiler(source)
    return compiler.truth(node, compiler.compile(node))
