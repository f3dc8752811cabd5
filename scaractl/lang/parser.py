"""Text -> :class:`~scaractl.lang.ast.ProgramAst`, with syntax errors named by kind.

The grammar (``scaractl/grammar/scaractl.lark``) is loaded once. A program is parsed
whole; when that fails, every line is parsed on its own so that all independent syntax
errors are reported, not only the first.
"""

from __future__ import annotations

import difflib
import heapq
import re
from collections.abc import Callable
from dataclasses import replace

from lark import Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from scaractl.errors import Diagnostic, ProgramError, Source, Span
from scaractl.lang import ast
from scaractl.lang.collector import collector_paused
from scaractl.lang.grammar import grammar
from scaractl.lang.plain import read_line as read_plain, read_lines as read_plain_lines
from scaractl.lang.signals import io_syntax_error
from scaractl.lang.units import ALL_UNITS, split_quantity

STATEMENTS = ("CYCLE", "PROFILE", "ACCEL", "DECEL", "JERK", "SPEED", "JSPEED", "HAND", "ZONE",
              "TOLERANCE",
              "START", "MOVJ", "MOVL", "MOVC", "SPLINE", "WAIT", "FOR", "NEXT", "WHILE", "WEND",
              "IF", "ELSE", "ENDIF", "PROC", "ENDPROC", "CALL", "INCLUDE", "POINTS", "DOUT",
              *("JUMP", "JUMP3", "LIMZ", "ARCH", "PALLET", "TOOL", "FRAME", "SHAPER"))
OPTIONS = ("V", "VJ", "ZONE", "ACC", "DEC")
#: Words that are no names (docs/language.md, "Names"): the statements and the words inside them.
KEYWORDS = frozenset(STATEMENTS + ("TO", "STEP", "THEN", "AT", "AND", "OR", "NOT", "HERE",
                                   "DIN", "TIMEOUT", "IN"))
TARGET_FORMS = "a point name, (x, y, z, phi) or J(j1, j2, j3, j4)"
_NUMBER_BEFORE = re.compile(r"(?:^|[\s,(=])[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?\s*$")
MOTIONS = ("MOVJ", "MOVL", "MOVC", "SPLINE", "JUMP", "JUMP3")


#: Lines parsed at once: each block's parse tree becomes AST nodes before the next block is
#: parsed, so a long program's memory is its AST's, not its parse trees' (some 10 kB a line).
BLOCK_LINES = 2000


def parse(text: str, source: Source | None = None, *, plain: bool = True,
          progress: Callable[[int, int], None] | None = None,
          first_line: int = 1) -> ast.ProgramAst:
    """Parse a whole program. Raises :class:`ProgramError` listing every syntax error.

    ``source``: the file, when it is not the program's own (an INCLUDEd file): every span
    names it. ``plain``: plain move and setting lines read by :mod:`scaractl.lang.plain`
    (the same AST, faster); ``False`` reads every line with the grammar (the reference the
    tests and ``scaractl bench`` compare with). ``progress(lines_done, lines)`` is called
    after each block of lines. ``first_line``: the number of the text's first line (a piece
    of a longer program, numbered as part of it: every span and every error names its line in
    the program).

    Python's cycle collector is paused meanwhile, as in :func:`scaractl.lang.compile_program`
    (the AST's nodes are many young objects that all survive: it would run for nothing, and
    take two thirds of the time)."""

    whole = text if text.endswith("\n") else text + "\n"
    lines = whole.split("\n")[:-1]
    statements = []
    with collector_paused():
        for first in range(0, max(len(lines), 1), BLOCK_LINES):
            block = lines[first:first + BLOCK_LINES]
            try:
                statements.extend(_parse_block(block, first_line + first, source, plain))
            except UnexpectedInput:
                raise ProgramError(_syntax_errors(whole, source, plain, first_line)) from None
            if progress is not None:
                progress(first + len(block), len(lines))
    return ast.ProgramAst(tuple(statements))


def _parse_block(block: list[str], first_line: int, source: Source | None, plain: bool) -> list:
    """The statements of the lines ``block``, the first of them line ``first_line``: plain
    lines read by :mod:`scaractl.lang.plain`, the others by the grammar in one parse, each
    line's spans naming its own line."""
    if not plain:
        numbers = range(first_line - 1, first_line + len(block))
        return _build(block, numbers, source)
    done, rest, numbers = read_plain_lines(block, first_line, source)
    numbers.insert(0, 0)
    if not rest:
        return done
    parsed = _build(rest, numbers, source)
    if not done:
        return parsed
    return list(heapq.merge(done, parsed, key=lambda statement: statement.span.line))


def _syntax_errors(text: str, source: Source | None, plain: bool = True,
                   first_line: int = 1) -> list[Diagnostic]:
    """Every line parsed on its own (the first numbered ``first_line``): the diagnostic of
    each line that fails (a plain line does not: the grammar reads it)."""
    diagnostics = []
    lines = text.split("\n")               # as the blocks are split: line numbers agree
    if lines and lines[-1] == "":
        lines.pop()
    for number, line in enumerate(lines, start=first_line):
        if plain and read_plain(line, number) is not None:
            continue
        try:
            grammar().parse(line + "\n", start="line")
        except UnexpectedInput as error:
            d = _diagnose(error, line, number)
            diagnostics.append(replace(d, span=replace(d.span, source=source)))
    # a block that fails has a line that fails: the grammar is one statement per line
    return diagnostics or [Diagnostic("the program cannot be parsed", None)]


def _build(lines: list[str], numbers, source: Source | None) -> list:
    """The statements of ``lines``, parsed by the grammar at once; ``numbers[k]``: the line in
    the file of the k-th of them (1-based). Raises Lark's UnexpectedInput."""
    text = "\n".join(lines) + "\n"
    tree = grammar().parse(text, start="program")
    try:
        return _Builder(numbers, text, source).transform(tree).children
    except RecursionError:
        # parentheses, signs or NOTs nested some hundreds deep: find the line
        for number, line in zip(numbers[1:], lines):
            try:
                _Builder((0, number), line + "\n", source).transform(
                    grammar().parse(line + "\n", start="line"))
            except RecursionError:
                raise ProgramError([Diagnostic(
                    "this line nests too deeply", Span(number, 1, number, len(line) + 1, source),
                    "split the expression into named values")]) from None
        raise  # pragma: no cover - one of the lines nests too deeply


class _Builder(Transformer):
    """Lark tree -> AST nodes; ``numbers[k]``: the line in the file of the k-th line parsed
    (1-based); ``text`` is what was parsed (a literal's sign is folded into it, as written)."""

    def __init__(self, numbers, text: str, source: Source | None = None) -> None:
        super().__init__()
        self.numbers = numbers
        self.text = text
        self.source = source

    def _span(self, meta) -> Span:
        return Span(self.numbers[meta.line], meta.column, self.numbers[meta.end_line],
                    meta.end_column, self.source)

    def _tspan(self, tok: Token) -> Span:
        return Span(self.numbers[tok.line], tok.column, self.numbers[tok.end_line],
                    tok.end_column, self.source)

    # -- expressions ---------------------------------------------------------------------------

    def QUANTITY(self, tok):   # noqa: N802 - lark calls a token's method by its type
        number, unit = split_quantity(str(tok))
        return ast.Quantity(float(number), unit, str(tok), self._tspan(tok))

    def name(self, children):
        (tok,) = children
        return ast.Name(str(tok), self._tspan(tok))

    def here(self, children):
        return ast.Here(self._tspan(children[0]))

    @v_args(meta=True)
    def sign(self, meta, children):
        op, operand = children
        span = self._span(meta)
        if isinstance(operand, ast.Quantity):   # -5: a literal, as written
            value = -operand.value if str(op) == "-" else operand.value
            return ast.Quantity(value, operand.unit, self.text[meta.start_pos:meta.end_pos],
                                span)
        return ast.Unary(str(op), operand, span)

    @v_args(meta=True)
    def logical_not(self, meta, children):
        return ast.Unary("NOT", children[1], self._span(meta))

    @v_args(meta=True)
    def expr(self, meta, children):
        """Operands and operators, grouped by precedence (lowest first: OR, AND, comparisons,
        + -, * /); each group a flat :class:`~scaractl.lang.ast.Chain`."""
        operands = children[0::2]
        ops = [str(t).upper() for t in children[1::2]]
        return _group(operands, ops, 0, self.source)

    @v_args(meta=True)
    def parenthesized(self, meta, children):
        return replace(children[0], span=self._span(meta))   # its text: with the parentheses

    @v_args(meta=True)
    def function(self, meta, children):
        name, *args = children
        return ast.Function(str(name).lower(), tuple(args), self._span(meta))

    @v_args(meta=True)
    def member(self, meta, children):
        base, axis = children
        return ast.Member(base, str(axis).lower(), self._span(meta), self._tspan(axis))

    @v_args(meta=True)
    def replace(self, meta, children):
        base, axis, value = children
        return ast.Replace(base, str(axis).lower(), value, self._span(meta), self._tspan(axis))

    def tuple(self, children):
        return tuple(children)

    @v_args(meta=True)
    def cartesian(self, meta, children):
        (values,) = children
        return ast.CartesianLiteral(values, self._span(meta))

    @v_args(meta=True)
    def joints(self, meta, children):
        _, values = children
        return ast.JointLiteral(values, self._span(meta))

    # -- statements ----------------------------------------------------------------------------

    def word(self, children):
        (tok,) = children
        return ast.Word(str(tok), self._tspan(tok))

    @v_args(meta=True)
    def option(self, meta, children):
        name, value = children
        return ast.Option(str(name).upper(), value, self._span(meta))

    def _setting(self, meta, children):
        keyword, value, *rest = children
        at = rest[1] if rest else None
        return ast.Setting(str(keyword).upper(), value, self._span(meta), at)

    cycle = profile = accel = decel = jerk = speed = jspeed = hand = zone = tolerance = start_pose = (
        v_args(meta=True)(_setting))

    @v_args(meta=True)
    def assign(self, meta, children):
        name, value = children
        return ast.Assign(str(name), value, self._span(meta), self._tspan(name))

    @v_args(meta=True)
    def _motion(self, meta, children):
        keyword, *rest = children
        targets = tuple(c for c in rest if not isinstance(c, ast.Option | ast.Trigger))
        options = tuple(c for c in rest if isinstance(c, ast.Option))
        triggers = tuple(c for c in rest if isinstance(c, ast.Trigger))
        return ast.Motion(str(keyword).upper(), targets, options, self._span(meta),
                          triggers=triggers)

    movj = movl = movc = spline = _motion

    @v_args(meta=True)
    def wait(self, meta, children):
        keyword, duration = children
        return ast.Motion("WAIT", (), (), self._span(meta), duration=duration)

    @v_args(meta=True)
    def wait_input(self, meta, children):
        _, _, number, state, *rest = children
        return ast.InputWait(number, state, rest[1] if rest else None, self._span(meta))

    @v_args(meta=True)
    def dout(self, meta, children):
        _, number, state = children
        return ast.OutputSet(number, state, self._span(meta))

    @v_args(meta=True)
    def trigger(self, meta, children):
        _, number, state, at = children
        return ast.Trigger(number, state, at, self._span(meta))

    @v_args(meta=True)
    def for_head(self, meta, children):
        _, var, start, _, stop, *rest = children
        return ast.For(str(var), start, stop, rest[1] if rest else None, self._span(meta),
                       self._tspan(var))

    @v_args(meta=True)
    def _end(self, meta, children):
        keyword, *var = children
        return ast.BlockEnd(str(keyword).upper(), self._span(meta),
                            str(var[0]) if var else None)

    next_end = wend = else_part = endif = endproc = _end

    @v_args(meta=True)
    def _condition(self, meta, children):
        return ast.Condition(str(children[0]).upper(), children[1], self._span(meta))

    while_head = if_head = _condition

    @v_args(meta=True)
    def proc_head(self, meta, children):
        _, name, *params = children
        return ast.Proc(str(name), tuple(ast.Name(str(p), self._tspan(p)) for p in params),
                        self._span(meta), self._tspan(name))

    @v_args(meta=True)
    def call(self, meta, children):
        _, name, *args = children
        return ast.Call(str(name), tuple(args), self._span(meta), self._tspan(name))

    @v_args(meta=True)
    def _file(self, meta, children):
        keyword, path = children
        return ast.FileStatement(str(keyword).upper(), str(path)[1:-1], self._span(meta),
                                 self._tspan(path))

    include = points = _file

    # -- the SCARA cell: JUMP, pallets, tools and frames ---------------------------------------

    @v_args(meta=True)
    def jump(self, meta, children):
        keyword, target, *rest = children
        return ast.Motion(str(keyword).upper(), (target,), tuple(rest), self._span(meta))

    @v_args(meta=True)
    def limz_clause(self, meta, children):
        return ast.Option("LIMZ", children[1], self._span(meta))

    @v_args(meta=True)
    def arch_clause(self, meta, children):
        return ast.Option("ARCH", (children[1], children[2]), self._span(meta))

    @v_args(meta=True)
    def _cell_setting(self, meta, children):
        keyword, *values = children
        return ast.CellSetting(str(keyword).upper(), None, tuple(values), self._span(meta))

    limz = arch = _cell_setting

    @v_args(meta=True)
    def _keyed_setting(self, meta, children):
        keyword, key, *values = children
        if isinstance(key, ast.Quantity):
            text, span = key.text, key.span
        else:
            text, span = str(key), self._tspan(key)
        return ast.CellSetting(str(keyword).upper(), text, tuple(values), self._span(meta), span)

    tool = frame = shaper = _keyed_setting

    @v_args(meta=True)
    def pallet(self, meta, children):
        _, name, p1, p2, p3, rows, columns = children
        return ast.Pallet(str(name), (p1, p2, p3), rows, columns, self._span(meta),
                          self._tspan(name))

    @v_args(meta=True)
    def pallet_point(self, meta, children):
        _, name, *args = children
        return ast.PalletPoint(str(name), tuple(args), self._span(meta), self._tspan(name))

    @v_args(meta=True)
    def framed(self, meta, children):
        target, _, name = children
        return ast.Framed(target, str(name), self._span(meta), self._tspan(name))

    def program(self, children):
        return Tree("program", children)

    line = program


_LEVELS = ({"OR"}, {"AND"}, {"<>", "<=", ">=", "<", ">", "==", "="}, {"+", "-"}, {"*", "/"})


def _group(operands: list, ops: list[str], level: int, source):
    if not ops:
        return operands[0]
    cut = [k for k, op in enumerate(ops) if op in _LEVELS[level]]
    if not cut:
        return _group(operands, ops, level + 1, source)
    parts, start = [], 0
    for k in [*cut, len(ops)]:
        parts.append(_group(operands[start:k + 1], ops[start:k], level + 1, source))
        start = k + 1
    first, last = parts[0].span, parts[-1].span
    span = Span(first.line, first.column, last.end_line, last.end_column, source)
    return ast.Chain(tuple(parts), tuple(ops[k] for k in cut), span)


# -- syntax errors, named by kind ------------------------------------------------------------

def _suggest(word: str, choices) -> str | None:
    match = difflib.get_close_matches(word.upper(), list(choices), n=1, cutoff=0.6)
    return f"did you mean {match[0]}?" if match else None


def _first_word(line: str) -> tuple[str, int] | None:
    m = re.match(r"\s*([A-Za-z_][A-Za-z0-9_]*)", line)
    return (m.group(1), m.start(1) + 1) if m else None


#: The statements whose expressions are targets (points); the others take numbers.
_TARGET_STATEMENTS = (*MOTIONS, "START")
_OPERAND = {"QUANTITY", "NAME", "LPAR", "J", "HERE", "FUNCTION", "ADDOP"}


def _what(expected: set[str], statement: str | None, inside_point: bool) -> str:
    """What the parser wanted, in the words of the statement being written."""
    if inside_point and expected & {"RPAR", "COMMA"}:
        return "',' or ')'"
    if expected & _OPERAND:
        if statement in _TARGET_STATEMENTS:
            return TARGET_FORMS
        if statement in STATEMENTS or statement is None:
            return "a number"
        return "a number or a point"
    if statement in MOTIONS:
        return ("an option (" + ", ".join(_options_of(statement)) + "), DOUT(n, ON|OFF, "
                "offset) or the end of the line")
    if statement == "SPEED":
        return "'AT t' or the end of the line"
    return "the end of the line"


def _options_of(statement: str | None) -> list[str]:
    """How a motion's options are written: a JUMP's LIMZ and ARCH among them."""
    if statement in ("JUMP", "JUMP3"):
        return ["LIMZ z", "ARCH a, b", *(o + "=" for o in OPTIONS
                                         if (o == "VJ") == (statement == "JUMP") or o == "ZONE"
                                         or statement == "JUMP3" and o in ("ACC", "DEC"))]
    return [o + "=" for o in OPTIONS]


def _describe(tok: Token) -> str:
    if tok.type == "_NL":
        return "end of line"
    if tok.type == "QUANTITY":
        return f"number {str(tok)!r}"
    if tok.type == "NAME":
        return f"name {str(tok)!r}"
    return f"{str(tok)!r}"


def _diagnose(error: UnexpectedInput, line: str, number: int) -> Diagnostic:
    """One syntax error of one line, as a named kind of mistake."""
    first = _first_word(line)
    statement = first[0].upper() if first else None
    io = io_syntax_error(line, number, statement, error)   # DOUT, DOUT(...), WAIT DIN
    if io is not None:
        return io
    slashes = line.find("//")
    if slashes >= 0 and (error.column if isinstance(error.column, int) else len(line)) > slashes:
        return Diagnostic("unexpected character '/'", Span.point(number, slashes + 1),
                          "comments start with # or ;")
    if isinstance(error, UnexpectedCharacters):
        col = error.column
        char = line[col - 1] if 0 < col <= len(line) else "?"
        before = line[: col - 1]
        if _NUMBER_BEFORE.search(before) and (char.isalpha() or char in "/^"):
            return _unit_error(line, number, col)
        hint = "comments start with # or ;" if char in "/'\"" else None
        return Diagnostic(f"unexpected character {char!r}", Span.point(number, col), hint)

    assert isinstance(error, UnexpectedToken)
    tok, expected = error.token, set(error.expected)
    col = tok.column if isinstance(tok.column, int) else len(line) + 1
    width = max(len(str(tok)), 1) if tok.type != "_NL" else 1
    span = Span.point(number, col, width)
    inside_point = line[: col - 1].count("(") > line[: col - 1].count(")")

    cell = _cell_syntax(line, statement, tok, col, span)
    if cell is not None:
        return cell
    if tok.type == "EQUAL" and statement in KEYWORDS and line[: col - 1].strip().upper() == statement:
        word = first[0]
        return Diagnostic(f"{word} is a keyword of the language, not a name: it cannot be given "
                          "a value", Span.point(number, first[1], len(word)),
                          f"choose another name (docs/language.md, \"Names\"), e.g. {word.lower()}_1")
    if tok.type == "NAME" and str(tok).lower() in ("inf", "infinity", "nan") and "QUANTITY" in expected:
        return Diagnostic(f"non-finite number {str(tok)!r}", span, "write a finite number")
    if tok.type == "NAME" and _NUMBER_BEFORE.search(line[: col - 1]):
        return _unit_error(line, number, col)
    if first and statement not in STATEMENTS and col > first[1] and "EQUAL" in expected:
        # A first word that is no keyword and is not followed by '=': an unknown statement.
        return Diagnostic(f"unknown statement {first[0]!r}",
                          Span.point(number, first[1], len(first[0])),
                          _suggest(first[0], STATEMENTS)
                          or "statements: " + ", ".join(STATEMENTS))
    if tok.type == "NAME" and line[tok.end_column - 1:].lstrip().startswith("=") and (
            expected & set(OPTIONS)):
        return Diagnostic(f"unknown option {str(tok)!r} for {statement}", span,
                          _suggest(str(tok), OPTIONS) or (
                              f"{statement} is written {CELL_FORMS[statement]}"
                              if statement in CELL_FORMS
                              else "options: " + ", ".join(o + "=" for o in OPTIONS)))
    if tok.type == "_NL":
        if inside_point:
            return Diagnostic("missing ')' to close the point", span)
        if statement == "MOVC" and expected & {"NAME", "LPAR", "J"}:
            return Diagnostic("MOVC needs a via point and an end point", span,
                              f"each one {TARGET_FORMS}")
        if statement == "SPLINE" and expected & {"NAME", "LPAR", "J"}:
            return Diagnostic("SPLINE needs at least one point to pass through", span)
        option = re.search(r"([A-Za-z]+)\s*=\s*$", line[: col - 1])
        if option and option.group(1).upper() in OPTIONS:
            return Diagnostic(f"missing value after {option.group(1)}=", span,
                              f"options are written NAME=value, as in {option.group(1)}=30")
        if statement == "CALL":
            return Diagnostic("missing argument: CALL needs the name of a PROC", span,
                              "as in CALL pick(1)")
        if statement:
            return Diagnostic(f"missing argument: {statement} needs {_what(expected, statement, inside_point)}", span)
    if tok.type == "QUANTITY" and "EQUAL" in expected:
        return Diagnostic(f"missing '=' before {str(tok)!r}", span,
                          "options are written NAME=value, as in V=30")
    if tok.type == "RPAR" and "QUANTITY" in expected:
        return Diagnostic("missing value in the point", span)
    if tok.type == "COMMA" and "QUANTITY" in expected:
        return Diagnostic("missing value before ','", span)
    hint = None
    if tok.type == "NAME" and statement in MOTIONS and not inside_point:
        hint = _suggest(str(tok), [o.split()[0].rstrip("=") for o in _options_of(statement)])
    return Diagnostic(f"unexpected {_describe(tok)}; expected "
                      f"{_what(expected, statement, inside_point)}", span, hint)


#: How the SCARA cell's statements are written, for their syntax errors.
CELL_FORMS = {
    "JUMP": "JUMP target [LIMZ z] [ARCH a, b] [VJ=..] [ZONE=..]",
    "JUMP3": "JUMP3 target [LIMZ z] [ARCH a, b] [V=..] [ACC=..] [DEC=..] [ZONE=..]",
    "LIMZ": "LIMZ z (the JUMPs' height, mm)",
    "ARCH": "ARCH a, b (mm below LIMZ where the traverse starts and ends)",
    "PALLET": "PALLET name, P1, P2, P3, rows, columns",
    "TOOL": "TOOL n (0: the flange) or TOOL n = (x, y, z, phi)",
    "SHAPER": "SHAPER zv|zvd|mzv|ei [f (Hz) [, damping]] or SHAPER off",
    "FRAME": "FRAME name, FRAME name = (x, y, z, rot) or FRAME BASE",
}


def _cell_syntax(line: str, statement: str | None, tok: Token, col: int,
                 span: Span) -> Diagnostic | None:
    """Syntax errors in JUMP, LIMZ, ARCH, PALLET, TOOL, FRAME, ``IN name`` and
    ``PALLET(name, i)``, named by the form they take; None for other mistakes."""
    before = line[: col - 1]
    if re.search(r"(?i)\bIN\s*$", before) and tok.type != "NAME":
        return Diagnostic("missing frame name after IN", span, "as in MOVL P1 IN fixture")
    if re.search(r"(?i)\bPALLET\s*\(\s*[A-Za-z_]\w*\s*$", before) and tok.type == "RPAR":
        return Diagnostic("PALLET(name, ...) needs a point number, or a row and a column", span,
                          "as in PALLET(tray, 5) or PALLET(tray, 2, 3)")
    if re.search(r"(?i)\bLIMZ\s*$", before) and statement in ("JUMP", "JUMP3"):
        return Diagnostic("missing value after LIMZ", span, "as in JUMP P1 LIMZ 80")
    if re.search(r"(?i)\bARCH\s+[^,]+$", before) and tok.type == "_NL":
        return Diagnostic("ARCH needs two values: ARCH a, b", span, CELL_FORMS["ARCH"])
    jump = statement in ("JUMP", "JUMP3")
    if statement not in CELL_FORMS or jump and tok.type != "_NL":
        return None
    if jump and not re.search(r"(?i)^\s*JUMP3?\s*$", before):
        return None                    # after the target: the usual messages
    what = "missing argument" if tok.type == "_NL" else f"unexpected {_describe(tok)}"
    return Diagnostic(f"{what}: {statement} is written {CELL_FORMS[statement]}", span)


def _unit_error(line: str, number: int, col: int) -> Diagnostic:
    m = re.match(r"[^\s,()=;#]+", line[col - 1:])
    text = m.group(0) if m else line[col - 1: col]
    return Diagnostic(f"unknown unit {text!r}", Span.point(number, col, len(text)),
                      "units: " + ", ".join(ALL_UNITS))
