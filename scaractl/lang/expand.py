"""The expansion pass: a structured program -> the flat tuple of moves the planner gets.

Control flow is resolved here, at compile time: FOR and WHILE loops run, IF takes its branch,
CALL runs its PROC, INCLUDE runs the included file's statements, POINTS defines its points.
Each move keeps the span of its statement (in its own file). An error inside a loop or a call
names the statement and the chain that led there ("..., in FOR i = 3 (line 4), CALL pick(2)
(line 9)"); the same error in many iterations is reported once, with the count.

Bounds: at most :data:`MAX_EXPANDED` statements run inside loops and calls, a WHILE at most
:data:`MAX_WHILE` times, blocks and calls nest at most :data:`MAX_NESTING` deep; recursion is
refused before anything runs. And a work budget, :data:`MAX_WORK` units (one a syntax node of
each statement run inside loops and calls, :data:`MOVE_WORK` more a motion), checked as it
goes and foreseen: after a FOR's first pass, a loop whose passes would take the compile past
a bound is refused at once, naming the loop and the bound (so a program costs seconds of CPU
at most before it is refused, never minutes).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import os
from dataclasses import replace

from scaractl.errors import Diagnostic, ProgramError, Span, repeated
from scaractl.kinematics.robot import Robot
from scaractl.lang import ast, fastnodes
from scaractl.lang import units as u
from scaractl.lang.expressions import FUNCTIONS, compile_condition, compile_expr, literal_point
from scaractl.lang.cell import Frame, Pallet, in_frame, make_pallet, whole_number
from scaractl.lang.files import SourceFile, Unit
from scaractl.lang.moves import Pose, Program
from scaractl.lang.parser import KEYWORDS
from scaractl.lang.semantics import Resolver
from scaractl.lang.structure import Branch, Loop, Procedure, WhileLoop
from scaractl.lang.values import Measured, Number, Point, Problem, gather, kind_name, shown

MAX_EXPANDED = 1_000_000    # statements and iterations run inside loops and calls
MAX_WHILE = 100_000         # iterations of one WHILE
MAX_NESTING = 64            # blocks and calls inside each other, at run time
#: The work units a compile may spend in loops and calls (about 1.5 million a second of CPU on
#: the machine of docs/performance.md: a 100 000-pass loop of point arithmetic takes 5.2 million).
MAX_WORK = 10_000_000
MOVE_WORK = 40              # a motion's units beyond its syntax nodes (its checks, its move)
_LITERALS = (ast.CartesianLiteral, ast.JointLiteral)
_STATEMENTS = frozenset(ast.Statement.__args__)   # the AST's statements (no block)


def _place(span) -> str:
    """``line 3`` in the program's own file, ``cell.pts:2`` in another."""
    if span.source is None:
        return f"line {span.line}"
    return f"{os.path.basename(span.source.path or '?')}:{span.line}"



def _not_a_name(name: str) -> str | None:
    """Why ``name`` cannot name a value (a function or a keyword), or None."""
    if name.lower() in FUNCTIONS:
        return f"'{name}' is a function; choose another name"
    if name.upper() in KEYWORDS:
        return f"'{name}' is a keyword of the language; choose another name"
    return None

def _work(node) -> int:
    """The work units of one run of the statement ``node``: its syntax nodes (a motion's
    :data:`MOVE_WORK` more); a block's head or a block: 1 (its statements count themselves)."""
    if type(node) not in _STATEMENTS:
        return 1
    try:
        return _nodes(node) + (MOVE_WORK if type(node) is ast.Motion else 0)
    except RecursionError:       # nested hundreds deep: refused when it runs
        return 1


def _nodes(value) -> int:
    if type(value) is tuple:
        return sum(_nodes(v) for v in value)
    if not dataclasses.is_dataclass(value) or type(value) is Span:
        return 0
    return 1 + sum(_nodes(getattr(value, f.name)) for f in dataclasses.fields(value))


class _Runaway(Exception):
    """The expansion stopped at its bound; the diagnostic is recorded."""


class Scope:
    """The names a statement sees: its PROC call's own (parameters and what the PROC
    assigns), then the program's. ``env`` of the compiled expressions."""

    __slots__ = ("names", "parent", "expander")

    def __init__(self, names: dict, parent: "Scope | None", expander: "Expander") -> None:
        self.names, self.parent, self.expander = names, parent, expander

    def lookup(self, node: ast.Name, target: bool):
        key = node.name.upper()
        value = self.names.get(key)
        if value is None and self.parent is not None:
            value = self.parent.names.get(key)
        if value is None:
            raise self.expander.unknown(node, target, self)
        return value

    @property
    def here(self) -> Point:
        """The current target, in the frame in force (``FRAME``)."""
        return in_frame(self.expander.here, self.expander.frame, to_base=False)

    def pallet(self, node) -> Pallet:
        return self.expander.pallet(node)


def _walk(body):
    """Every statement of a body, blocks' heads and insides included."""
    for node in body:
        if type(node) in _STATEMENTS:   # most nodes: no block
            yield node
        elif isinstance(node, (Loop, WhileLoop, Procedure)):
            yield node.head
            yield from _walk(node.body)
        elif isinstance(node, Branch):
            yield node.head
            yield from _walk(node.then)
            yield from _walk(node.otherwise)
        else:
            yield node


def _units(unit: Unit):
    """The unit and every unit it INCLUDEs, once each."""
    seen, todo = set(), [unit]
    while todo:
        current = todo.pop()
        if id(current) in seen:
            continue
        seen.add(id(current))
        yield current
        todo.extend(current.included.values())


class Expander:
    def __init__(self, robot: Robot, main: Unit, progress=None) -> None:
        self.robot = robot
        self.main = main
        self.progress = progress
        self.resolver = Resolver(robot)
        self.scope = Scope({}, None, self)
        self.display: dict[str, str] = {}            # name as first written
        self.defined_at: dict[str, str] = {}           # "line 3", "cell.pts:2"
        self.points: dict[str, Pose] = {}
        self.later: dict[str, int] = {}
        self.procs: dict[str, tuple[Procedure, SourceFile, Unit]] = {}
        self.frames: list[tuple[str, object, SourceFile]] = []
        self.found: dict[tuple, list] = {}
        self.expanded = 0
        self.work = 0                                # units spent in loops and calls
        self.costs: dict[int, int] = {}              # a statement's units, by id()
        self.depth = 0                               # inside blocks and calls
        self.here = Point("joint", tuple(robot.home))
        self.compiled: dict[int, object] = {}
        self.refused: set[int] = set()               # CALLs found wrong before the run
        self.frame: Frame | None = None              # the user frame in force (FRAME name)
        self.user_frames: dict[str, Frame] = {}
        self.pallets: dict[str, Pallet] = {}

    # -- diagnostics -----------------------------------------------------------------------

    def chain(self, file: SourceFile) -> tuple[str, ...]:
        """The loops and calls under way, outermost first, each with its line (and its file,
        where that is not ``file``): ``("FOR i = 3 (line 4)", "CALL pick(2) (line 9)")``."""
        out = []
        for text, span, where in self.frames:
            # the program's own file: one, or the pieces of an online queue (no source)
            own = where is file or (where.source is None and file.source is None)
            place = (f"line {span.line}" if own
                     else f"{os.path.basename(where.where())}:{span.line}")
            out.append(f"{text} ({place})")
        return tuple(out)

    def report(self, problem: Problem, file: SourceFile) -> None:
        chain = self.chain(file)
        for d in problem.diagnostics:
            source = d.span.source if d.span is not None else None
            key = (id(source), d.span)     # the same place in another iteration or call
            if key in self.found:
                self.found[key][1] += 1
                continue
            message = d.message + (", in " + ", ".join(chain) if chain else "")
            self.found[key] = [Diagnostic(message, d.span, d.hint), 0]

    def diagnostics(self) -> list[Diagnostic]:
        return [repeated(d, more) for d, more in self.found.values()]

    def unknown(self, node: ast.Name, target: bool, scope: Scope) -> Problem:
        key = node.name.upper()
        if key in ("INF", "INFINITY", "NAN"):
            return Problem.at(node.span, f"non-finite number {node.name!r}", "write a finite number")
        names = dict(self.scope.names)
        if scope.parent is not None:
            names.update(scope.names)
        if target:
            known = [k for k, v in names.items() if type(v) is Point]
            message = f"unknown point '{node.name}'"
        else:
            known = list(names)
            message = f"unknown name '{node.name}'"
        shown = [self.display.get(k, k) for k in known]
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.5)
        if key in self.later:
            hint = f"{node.name} is defined later, at line {self.later[key]}"
        else:
            hint = f"did you mean {self.display.get(close[0], close[0])}?" if close else None
        return Problem.at(node.span, f"{message} (defined: {', '.join(shown) or 'none'})", hint)

    # -- evaluation --------------------------------------------------------------------------

    def fn(self, node, file: SourceFile, target: bool = False):
        """``node`` compiled, once for all the passes of the loops and calls it is in (a
        statement outside them runs once: it is not kept)."""
        if not self.depth:
            return compile_expr(node, file, target)
        f = self.compiled.get(id(node))
        if f is None:
            f = self.compiled[id(node)] = compile_expr(node, file, target)
        return f

    def measure(self, node, file: SourceFile, scope: Scope) -> Measured:
        value = self.fn(node, file)(scope)
        if type(value) is not Number:
            raise Problem.at(node.span, f"expected a number, got {kind_name(value)} "
                             f"'{file.text_of(node.span)}'")
        return Measured(value, node, file)

    def pose(self, node, file: SourceFile, scope: Scope) -> Pose:
        """A target: its point in the base frame (converted from ``IN name`` or the frame in
        force)."""
        frame, framed = self.frame, None
        if isinstance(node, ast.Framed):
            framed = node
            frame = self.user_frame(node.frame, node.frame_span)
            node = node.target
        value = literal_point(node) if type(node) in _LITERALS else None
        if value is None:
            value = self.fn(node, file, True)(scope)
        if framed is not None and type(value) is Point and value.frame == "joint":
            raise Problem.at(framed.span, f"IN {framed.frame} applies to Cartesian targets, got "
                             f"a joint point '{file.text_of(node.span)}'",
                             "joint targets are the arm's joints, in no frame")
        if type(value) is not Point:
            raise Problem.at(node.span, f"a target must be a point, got a number "
                             f"'{file.text_of(node.span)}'",
                             "a point name, (x, y, z, phi), J(j1, j2, j3, j4) or an expression "
                             "of points")
        name = None
        if isinstance(node, ast.Name):
            name = self.display.get(node.name.upper(), node.name)
        value = in_frame(value, frame)
        return fastnodes.pose(value.frame, value.values, node.span, name)

    # -- the SCARA cell: frames, pallets, tools ----------------------------------------------

    def user_frame(self, name: str, span) -> Frame:
        frame = self.user_frames.get(name.upper())
        if frame is None:
            known = ", ".join(f.name for f in self.user_frames.values()) or "none"
            close = difflib.get_close_matches(name.upper(), list(self.user_frames), n=1,
                                              cutoff=0.5)
            raise Problem.at(span, f"unknown frame '{name}' (defined: {known})",
                             f"did you mean {self.user_frames[close[0]].name}?" if close else
                             "define it with FRAME name = (x, y, z, rot); FRAME BASE is the "
                             "base frame")
        return frame

    def pallet(self, node: ast.PalletPoint) -> Pallet:
        pallet = self.pallets.get(node.name.upper())
        if pallet is None:
            known = ", ".join(p.name for p in self.pallets.values()) or "none"
            raise Problem.at(node.name_span, f"unknown pallet '{node.name}' (defined: {known})",
                             "define it with PALLET name, P1, P2, P3, rows, columns")
        return pallet

    def raw_point(self, node, file: SourceFile, scope: Scope) -> Point:
        """A point as written (no frame conversion): a frame's, a tool's, a pallet corner."""
        value = self.fn(node, file, True)(scope)
        if type(value) is not Point:
            raise Problem.at(node.span, f"expected a point, got a number "
                             f"'{file.text_of(node.span)}'")
        return value

    def cell(self, node, file: SourceFile, scope: Scope) -> None:
        """PALLET, FRAME, and (through the resolver) TOOL, LIMZ, ARCH."""
        if isinstance(node, ast.Pallet):
            corners = gather(*((lambda c=c: self.raw_point(c, file, scope))
                               for c in node.corners))
            counts = []
            for expr, what in ((node.rows, "rows"), (node.columns, "columns")):
                q = self.measure(expr, file, scope)
                if q.dim != u.BARE:
                    raise Problem.at(q.span, f"PALLET {what} is a count, got {q.text}")
                counts.append(whole_number(q.value, q.span, f"PALLET {what}", 1))
            self.pallets[node.name.upper()] = make_pallet(
                node.name, corners, [c.span for c in node.corners], *counts, node.span)
            return
        if node.keyword != "FRAME":
            self.resolver.cell_setting(node, lambda e: self.measure(e, file, scope),
                                       lambda e: self.raw_point(e, file, scope))
            return
        key = node.key.upper()
        if node.values:
            if key in ("BASE", "0") or not (key[0].isalpha() or key[0] == "_"):
                raise Problem.at(node.key_span, f"'{node.key}' cannot name a frame",
                                 "FRAME BASE and FRAME 0 are the base frame")
            p = self.raw_point(node.values[0], file, scope)
            if p.frame != "cartesian":
                raise Problem.at(node.values[0].span, "a frame is (x, y, z, rot): its origin "
                                 "and its rotation about z, got a joint point")
            self.user_frames[key] = Frame(node.key, *p.values)
        elif key in ("BASE", "0"):
            self.frame = None
        else:
            self.frame = self.user_frame(node.key, node.key_span)

    # -- the pass ----------------------------------------------------------------------------

    def fork(self) -> "Expander":
        """A copy to run more statements in (the next piece of an online queue), with the
        names, points, PROCs, settings and moves so far; this one is left as it is."""
        other = copy.copy(self)
        other.scope = Scope(dict(self.scope.names), None, other)
        other.display, other.defined_at = dict(self.display), dict(self.defined_at)
        other.points, other.later = dict(self.points), dict(self.later)
        other.procs = dict(self.procs)
        other.user_frames, other.pallets = dict(self.user_frames), dict(self.pallets)
        # compiled expressions and refused CALLs are known by id() of nodes of this piece
        other.found, other.compiled, other.refused, other.frames = {}, {}, set(), []
        other.costs = {}
        r = other.resolver = copy.copy(self.resolver)
        r.modal, r.moves, r.changes = replace(r.modal), list(r.moves), list(r.changes)
        r.outputs, r.tools = list(r.outputs), dict(r.tools)     # DOUTs so far, TOOL n = ...
        return other

    def run(self) -> Program:
        self.prepare()
        try:
            body = self.main.body
            self.body(body if self.progress is None else _told(body, self.progress), self.main,
                      self.scope)
        except _Runaway:
            pass
        if self.found:
            raise ProgramError(self.diagnostics())
        r = self.resolver
        home = Pose("joint", self.robot.home, None, "home")
        changes = sorted(r.changes, key=lambda c: c.time)
        return Program(tuple(r.moves), tuple(changes), r.start or home, r.modal.cycle,
                       {p.name: p for p in self.points.values()}, outputs=tuple(r.outputs))

    def prepare(self) -> None:
        """Before anything runs: every PROC of every file, the CALLs checked against them
        (unknown, wrong count, recursion), the lines where names are first assigned."""
        units, calls = list(_units(self.main)), []
        for unit in units:
            for node in unit.body:
                if isinstance(node, Procedure):
                    key = node.head.name.upper()
                    if key in self.procs:
                        first, where, _ = self.procs[key]
                        self.report(Problem.at(node.head.name_span, f"PROC {node.head.name} is "
                                               "already defined", f"first at {where.where()}:"
                                               f"{first.head.span.line}"), unit.file)
                    else:
                        self.procs[key] = (node, unit.file, unit)
                    self.check_params(node.head, unit.file)
            calls.append([])
            for st in _walk(unit.body):
                kind = type(st)
                if kind is ast.Assign and unit is self.main:
                    self.later.setdefault(st.name.upper(), st.span.line)
                elif kind is ast.Call:
                    calls[-1].append(st)
        for unit, found in zip(units, calls):   # every PROC known
            for st in found:
                self.check_call(st, unit.file)
        self.check_recursion()

    def check_params(self, head: ast.Proc, file: SourceFile) -> None:
        seen: set[str] = set()
        for param in head.params:
            key = param.name.upper()
            if _not_a_name(param.name) is not None:
                self.report(Problem.at(param.span, _not_a_name(param.name)), file)
            elif key in seen:
                self.report(Problem.at(param.span, f"PROC {head.name} names '{param.name}' "
                                       "twice"), file)
            seen.add(key)

    def check_call(self, st: ast.Call, file: SourceFile) -> None:
        key = st.name.upper()
        if key not in self.procs:
            names = ", ".join(p.head.name for p, _, _ in self.procs.values()) or "none"
            close = difflib.get_close_matches(key, list(self.procs), n=1, cutoff=0.5)
            self.report(Problem.at(st.name_span, f"unknown PROC '{st.name}' (defined: {names})",
                                   f"did you mean {self.procs[close[0]][0].head.name}?"
                                   if close else None), file)
            self.refused.add(id(st))
            return
        proc = self.procs[key][0].head
        if len(st.args) != len(proc.params):
            params = ", ".join(p.name for p in proc.params)
            self.report(Problem.at(st.span, f"PROC {proc.name} takes {len(proc.params)} "
                                   f"value{'s' if len(proc.params) != 1 else ''} ({params}), got "
                                   f"{len(st.args)}", f"PROC {proc.name} is at line "
                                   f"{proc.span.line}"), file)
            self.refused.add(id(st))

    def check_recursion(self) -> None:
        calls = {key: [st for st in _walk(proc.body) if isinstance(st, ast.Call)
                       and st.name.upper() in self.procs]
                 for key, (proc, _, _) in self.procs.items()}
        done: set[str] = set()
        for root in self.procs:                      # depth first, with an explicit stack
            if root in done:
                continue
            path, todo = [root], [iter(calls[root])]
            while todo:
                st = next(todo[-1], None)
                if st is None:
                    done.add(path.pop())
                    todo.pop()
                    continue
                callee = st.name.upper()
                if callee in path:
                    names = [self.procs[k][0].head.name for k in path[path.index(callee):]]
                    names.append(self.procs[callee][0].head.name)
                    if len(names) > 8:
                        names[3:-3] = [f"... ({len(names) - 6} more)"]
                    chain = " -> ".join(names)
                    self.report(Problem.at(st.span, f"recursion: {chain}",
                                           "a PROC may not call itself, even through others "
                                           "(loops repeat; calls do not)"),
                                self.procs[path[-1]][1])
                    self.refused.add(id(st))
                elif callee not in done:
                    path.append(callee)
                    todo.append(iter(calls[callee]))

    def tick(self, st, file: SourceFile) -> None:
        if self.depth:
            self.expanded += 1
            cost = self.costs.get(id(st))
            if cost is None:
                cost = self.costs[id(st)] = _work(st)
            self.work += cost
            if self.expanded > MAX_EXPANDED:
                self.runaway(st, file, f"the program runs more than {MAX_EXPANDED:,} "
                             "statements in its loops and calls")
            if self.work > MAX_WORK:
                self.runaway(st, file, f"the program's loops and calls take more than the "
                             f"compiler's budget of {MAX_WORK:,} units of work (a syntax node "
                             f"evaluated is one, a move {MOVE_WORK} more)")

    def runaway(self, st, file: SourceFile, message: str) -> None:
        """Stop the expansion at a bound, with the error at ``st``."""
        span = st.span if hasattr(st, "span") else st.head.span
        self.report(Problem.at(span, message, "a loop runs too often, or loops nest too "
                               "deep"), file)
        raise _Runaway()

    def foresee(self, head, file: SourceFile, passes: int, work: int, expanded: int) -> None:
        """After a loop's first pass (it cost ``work`` units and ran ``expanded``
        statements): the loop refused now if its ``passes`` would exceed a bound."""
        for spent, per_pass, bound, what in ((self.work, work, MAX_WORK, "units of work"),
                                             (self.expanded, expanded, MAX_EXPANDED,
                                              "statements")):
            total = spent + per_pass * (passes - 1)
            if total > bound:
                self.runaway(head, file, f"FOR {head.var} (line {head.span.line}) would run "
                             f"{passes:,} passes of {per_pass:,} {what} each: {total:.3g} "
                             f"in all, more than the compiler's budget of {bound:,} {what}")

    def body(self, body, unit: Unit, scope: Scope) -> None:
        file = unit.file
        for node in body:
            self.tick(node, file)
            try:
                kind = type(node)
                if kind is ast.Motion:
                    move = self.resolver.motion(node, lambda e: self.measure(e, file, scope),
                                                lambda e: self.pose(e, file, scope), node.span,
                                                self.chain(file) if self.frames else ())
                    if move.targets:
                        t = move.targets[-1]
                        self.here = fastnodes.value_point(t.frame, t.values)
                elif kind is ast.Assign:
                    self.assign(node, self.fn(node.value, file)(scope), scope, file)
                elif kind is ast.Setting:
                    self.resolver.setting(node, lambda e: self.measure(e, file, scope),
                                          lambda e: self.pose(e, file, scope))
                    if node.name == "START" and self.resolver.start is not None:
                        self.here = Point(self.resolver.start.frame, self.resolver.start.values)
                elif kind is ast.OutputSet:
                    self.resolver.output(node, lambda e: self.measure(e, file, scope),
                                         self.chain(file) if self.frames else ())
                elif kind is ast.InputWait:
                    self.resolver.input_wait(node, lambda e: self.measure(e, file, scope),
                                             self.chain(file) if self.frames else ())
                elif kind is Procedure:
                    continue
                elif kind is ast.CellSetting or kind is ast.Pallet:
                    self.cell(node, file, scope)
                else:
                    self.nested(node, unit, scope)
            except Problem as problem:
                self.report(problem, file)
            except RecursionError:    # an expression nested some hundreds deep
                span = node.span if hasattr(node, "span") else node.head.span
                self.report(Problem.at(span, "this statement nests too deeply",
                                       "split its expressions into named values"), file)

    def nested(self, node, unit: Unit, scope: Scope) -> None:
        """A block, a CALL, an INCLUDE or a POINTS: runs with one more level of nesting."""
        file = unit.file
        if self.depth >= MAX_NESTING:
            raise Problem.at(node.span if hasattr(node, "span") else node.head.span,
                             f"blocks and calls nest more than {MAX_NESTING} deep here")
        self.depth += isinstance(node, (Loop, WhileLoop, Branch, ast.Call))
        try:
            if isinstance(node, Loop):
                self.loop(node, unit, scope)
            elif isinstance(node, WhileLoop):
                self.while_loop(node, unit, scope)
            elif isinstance(node, Branch):
                cond = self.condition(node.head.cond, file)
                self.body(node.then if cond(scope) else node.otherwise, unit, scope)
            elif isinstance(node, ast.Call):
                self.call(node, unit, scope)
            elif node.keyword == "INCLUDE":
                included = unit.included.get(id(node))
                if included is not None:
                    self.frames.append((f"INCLUDE {node.path!r}", node.span, file))
                    try:
                        self.body(included.body, included, scope)
                    finally:
                        self.frames.pop()
            else:
                points = unit.points.get(id(node))
                if points is not None:
                    self.body(points.body, points, scope)
        finally:
            self.depth -= isinstance(node, (Loop, WhileLoop, Branch, ast.Call))

    def condition(self, node, file: SourceFile):
        f = self.compiled.get(id(node))
        if f is None:
            f = self.compiled[id(node)] = compile_condition(node, file)
        return f

    def assign(self, st: ast.Assign, value, scope: Scope, file: SourceFile) -> None:
        key = st.name.upper()
        if _not_a_name(st.name) is not None:
            raise Problem.at(st.name_span, _not_a_name(st.name))
        old = scope.names.get(key)
        if old is not None:
            if type(old) is not type(value):
                raise Problem.at(st.name_span, f"'{st.name}' is {kind_name(old)}; it cannot "
                                 f"become {kind_name(value)}", "give the new value its own name")
            if not self.depth and scope.parent is None:
                what = "point" if type(value) is Point else "name"
                raise Problem.at(st.name_span, f"{what} '{st.name}' is already defined",
                                 f"first defined at {self.defined_at.get(key, '?')} (a "
                                 "name changes only inside FOR, WHILE, IF and PROC bodies)")
        scope.names[key] = value
        if scope.parent is None:
            if key not in self.display:
                self.display[key] = st.name
                self.defined_at[key] = _place(st.span)
            if type(value) is Point:
                self.points[key] = Pose(value.frame, value.values, st.span, self.display[key])

    def numbers(self, nodes, file: SourceFile, scope: Scope, what: str):
        """Numbers of one unit (bare ones take it), for FOR's bounds: (values, dim)."""
        got = []
        for node in nodes:
            q = self.measure(node, file, scope)
            if not math.isfinite(q.value):
                raise Problem.at(q.span, f"{what} must be a finite number, got {shown(q.text)!r}")
            got.append(q)
        dim = next((q.dim for q in got if q.dim != u.BARE), u.BARE)
        for q in got:
            if q.dim not in (u.BARE, dim):
                raise Problem.at(q.span, f"{what}: the bounds and the STEP need one unit, got "
                                 f"{u.dim_text(dim)} and {u.dim_text(q.dim)}")
        return [q.value if q.dim == dim else q.value * u.bare_factor(dim) for q in got], dim

    def loop(self, node: Loop, unit: Unit, scope: Scope) -> None:
        head, file = node.head, unit.file
        parts = [head.start, head.stop] + ([head.step] if head.step is not None else [])
        values, dim = self.numbers(parts, file, scope, f"FOR {head.var}")
        start, stop = values[0], values[1]
        step = values[2] if len(values) > 2 else u.bare_factor(dim)
        if step == 0:
            raise Problem.at(head.step.span, "STEP 0 never ends the loop")
        runs = (stop - start) / step
        if not math.isfinite(runs) or runs + 1 > MAX_EXPANDED:
            raise Problem.at(head.span, f"FOR {head.var} would run {runs + 1:.6g} times, more "
                             f"than the {MAX_EXPANDED:,} statements loops may run")
        count = max(0, math.floor(runs + 1e-9) + 1)
        key = head.var.upper()
        if _not_a_name(head.var) is not None:
            raise Problem.at(head.var_span, _not_a_name(head.var))
        old = scope.names.get(key)
        if old is not None and type(old) is not Number:
            raise Problem.at(head.var_span, f"'{head.var}' is {kind_name(old)}; a FOR counts "
                             "with a number")
        for k in range(count):
            if k == 1:                 # one pass made: what all of them would cost
                self.foresee(head, file, count, self.work - work, self.expanded - expanded)
            work, expanded = self.work, self.expanded
            self.tick(head, file)
            value = Number(start + k * step, dim)
            scope.names[key] = value
            if scope.parent is None and key not in self.display:
                self.display[key], self.defined_at[key] = head.var, _place(head.span)
            self.frames.append((f"FOR {head.var} = {value.describe()}", head.span, file))
            try:
                self.body(node.body, unit, scope)
            finally:
                self.frames.pop()

    def while_loop(self, node: WhileLoop, unit: Unit, scope: Scope) -> None:
        head, file = node.head, unit.file
        cond = self.condition(head.cond, file)
        runs = 0
        while cond(scope):
            runs += 1
            if runs > MAX_WHILE:
                raise Problem.at(head.span, f"WHILE ran {MAX_WHILE:,} times and its condition "
                                 "is still true", "a WHILE must end: does its body change "
                                 "what the condition tests?")
            self.tick(head, file)
            self.frames.append((f"WHILE pass {runs}", head.span, file))
            try:
                self.body(node.body, unit, scope)
            finally:
                self.frames.pop()

    def call(self, st: ast.Call, unit: Unit, scope: Scope) -> None:
        if id(st) in self.refused:                   # reported already
            return
        proc, _, proc_unit = self.procs[st.name.upper()]   # prepare() checked name and count
        file = unit.file
        args = [self.fn(a, file)(scope) for a in st.args]
        names = {p.name.upper(): v for p, v in zip(proc.head.params, args)}
        shown = ", ".join(v.describe() if type(v) is Number else file.text_of(a.span)
                          for v, a in zip(args, st.args))
        self.frames.append((f"CALL {proc.head.name}({shown})", st.span, file))
        try:
            self.body(proc.body, proc_unit, Scope(names, self.scope, self))
        finally:
            self.frames.pop()


def expand(unit: Unit, robot: Robot, progress=None) -> Program:
    """Run the program of ``unit`` at compile time. Raises :class:`ProgramError` with every
    problem found (each once, with how often it recurred). ``progress("expanding", done,
    total)``: told the top-level statements run, every PROGRESS_STATEMENTS of them."""
    return Expander(robot, unit, progress).run()


#: Top-level statements between two calls of an expansion's ``progress``.
PROGRESS_STATEMENTS = 2000


def _told(body: tuple, progress):
    """The statements of ``body``, telling ``progress`` how many have been run."""
    for k, node in enumerate(body):
        if k % PROGRESS_STATEMENTS == 0:
            progress("expanding", k, len(body))
        yield node
    progress("expanding", len(body), len(body))
