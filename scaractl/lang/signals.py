"""Digital I/O statements checked: output and input numbers, states, trigger offsets.

``DOUT n ON|OFF`` between moves becomes an :class:`OutputSet` of the program (after the
moves before it); ``DOUT(n, ON, 5 mm)`` on a motion a :class:`Trigger` of its move;
``WAIT DIN n ON [TIMEOUT t]`` a WAIT move with an :class:`InputWait`. Numbers are checked
against the robot file's ``[io]`` counts here; where a trigger falls on its move is
found after planning (:mod:`scaractl.motion.outputs`).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from scaractl.errors import Span
from scaractl.lang import ast
from scaractl.lang import units as u
from scaractl.lang.values import Measured, Problem, gather, in_kind

STATES = ("on", "off")



@dataclass(frozen=True)
class Trigger:
    """Output ``output`` set to ``state`` along its move: at ``distance`` [mm] of the move's
    path or ``time`` [s] after its start (one of them; negative: before its end)."""

    output: int
    state: bool
    distance: float | None
    time: float | None
    span: Span

    @property
    def offset_text(self) -> str:
        return f"{self.distance:g} mm" if self.distance is not None else f"{self.time:g} s"


@dataclass(frozen=True)
class OutputSet:
    """``DOUT n ON|OFF`` after the first ``after`` moves of the program."""

    output: int
    state: bool
    after: int
    span: Span
    context: tuple[str, ...] = ()


@dataclass(frozen=True)
class InputWait:
    """``WAIT DIN n ON|OFF [TIMEOUT t]``: input ``input`` awaited in ``state``; ``timeout`` [s]
    or None (wait as long as it takes)."""

    input: int
    state: bool
    timeout: float | None
    span: Span

    def describe(self) -> str:
        timeout = f" TIMEOUT {self.timeout:g} s" if self.timeout is not None else ""
        return f"WAIT DIN {self.input} {'ON' if self.state else 'OFF'}{timeout}"


def state_of(word: ast.Word, what: str) -> bool:
    """ON -> True, OFF -> False (any case); anything else an error at the word."""
    text = word.text.lower()
    if text not in STATES:
        close = difflib.get_close_matches(text, STATES, n=1, cutoff=0.5)
        raise Problem.at(word.span, f"{what} must be ON or OFF, got {word.text!r}",
                         f"did you mean {close[0].upper()}?" if close else None)
    return text == "on"


def number_of(q: Measured, count: int, what: str, table_key: str) -> int:
    """A signal number: a whole bare number in 1..``count`` (the robot file's ``[io]``)."""
    if q.dim != u.BARE:
        raise Problem.at(q.span, f"{what} number is a bare count, got unit '{q.unit}'")
    v = q.value
    if math.isfinite(v) and v != math.floor(v):
        raise Problem.at(q.span, f"{what} number must be a whole number, got {q.text}")
    if not 1 <= v <= count:
        raise Problem.at(q.span, f"{what} {q.text} is out of range: the robot has {what.lower()}s "
                         f"1..{count}", f"the count is [io] {table_key} in the robot file")
    return int(v)


def output_set(st: ast.OutputSet, measure, outputs: int, after: int,
               context: tuple[str, ...] = ()) -> OutputSet:
    number, state = gather(lambda: number_of(measure(st.output), outputs, "Output", "outputs"),
                           lambda: state_of(st.state, "DOUT's state"))
    return OutputSet(number, state, after, st.span, context)


def trigger(tr: ast.Trigger, measure, outputs: int) -> Trigger:
    """A trigger's output, state and offset: a length (mm) or a time (s, ms); a bare number
    is refused (it could be either)."""
    def offset():
        q = measure(tr.at)
        if q.dim == u.LENGTH.dim:
            return in_kind(q, u.LENGTH, "DOUT's distance"), None
        if q.dim == u.TIME.dim:
            return None, in_kind(q, u.TIME, "DOUT's time")
        if q.dim == u.BARE:
            raise Problem.at(q.span, f"DOUT's offset {q.text} needs a unit: mm (a distance "
                             "along the move) or s (a time after its start)",
                             "negative offsets count back from the move's end")
        raise Problem.at(q.span, f"DOUT's offset is a distance (mm) or a time (s, ms): unit "
                         f"'{q.unit}' does not fit")

    number, state, (distance, time) = gather(
        lambda: number_of(measure(tr.output), outputs, "Output", "outputs"),
        lambda: state_of(tr.state, "DOUT's state"), offset)
    return Trigger(number, state, distance, time, tr.span)


def input_wait(st: ast.InputWait, measure, inputs: int) -> InputWait:
    def timeout():
        if st.timeout is None:
            return None
        q = measure(st.timeout)
        if q.dim not in (u.BARE, u.TIME.dim):
            raise Problem.at(q.span, f"TIMEOUT is a time: unit '{q.unit}' does not fit",
                             "TIMEOUT accepts s, ms (a bare number is s)")
        t = in_kind(q, u.TIME, "TIMEOUT")
        if t <= 0:
            raise Problem.at(q.span, f"TIMEOUT must be > 0 s, got {q.text}")
        return t

    number, state, limit = gather(
        lambda: number_of(measure(st.input), inputs, "Input", "inputs"),
        lambda: state_of(st.state, "DIN's state"), timeout)
    return InputWait(number, state, limit, st.span)


# -- syntax errors of the I/O statements, named by kind (called by the parser) -------------------

_TRIGGER_FORM = "DOUT(n, ON|OFF, offset), as in DOUT(1, ON, 5 mm) or DOUT(1, OFF, -0.2 s)"


def io_syntax_error(line: str, number: int, statement: str | None, error):
    """The diagnostic of a syntax error in ``DOUT``, a ``DOUT(...)`` trigger or ``WAIT DIN``
    on ``line``, or None (the parser's own rules apply)."""
    from scaractl.errors import Diagnostic

    col = error.column if isinstance(error.column, int) and error.column > 0 else len(line) + 1
    token = getattr(error, "token", None)
    at_end = token is not None and token.type == "_NL"
    span = Span.point(number, min(col, len(line) + 1), 1)
    before = line[:col - 1]
    upper = before.upper()
    trigger = upper.rfind("DOUT(")
    if statement in ("MOVJ", "MOVL", "MOVC", "SPLINE") and trigger >= 0 and \
            before[trigger:].count("(") > before[trigger:].count(")"):
        inside = before[trigger + 5:]
        word = line[col - 1:].split(",")[0].split(")")[0].strip().upper()
        if word in ("ON", "OFF") and inside.count(",") == 0:
            return Diagnostic(f"missing ',' before {word}", span, "a trigger is " + _TRIGGER_FORM)
        if at_end and inside.count(",") == 2:
            return Diagnostic("missing ')' to close DOUT(...)", span, "it is " + _TRIGGER_FORM)
        if inside.count(",") == 1 and token is not None and token.type == "RPAR":
            return Diagnostic("missing the trigger's offset: a distance (mm) or a time (s) "
                              "after ON|OFF", span, "it is " + _TRIGGER_FORM)
        return Diagnostic("a trigger on a motion takes an output, ON or OFF and an offset",
                          span, "it is " + _TRIGGER_FORM)
    if statement in ("MOVJ", "MOVL", "MOVC", "SPLINE") and upper.rstrip().endswith("DOUT"):
        return Diagnostic("a DOUT on a motion is written with parentheses", span,
                          "it is " + _TRIGGER_FORM + "; DOUT n ON on a line of its own "
                          "switches between moves")
    if statement == "DOUT" and len(upper.split()) >= 3 and not at_end:
        return Diagnostic(f"unexpected {line[col - 1:].strip()!r} after DOUT's state", span,
                          "DOUT n ON|OFF ends there")
    if statement == "DOUT" and (at_end or token is not None and token.type != "NAME"):
        return Diagnostic("missing argument: DOUT needs an output number and ON or OFF", span,
                          "as in DOUT 1 ON or DOUT 1 OFF")
    if statement == "WAIT" and token is not None and str(token).upper() == "TIMEOUT" and \
            upper.split()[1:2] != ["DIN"]:
        return Diagnostic("TIMEOUT applies to WAIT DIN only", span,
                          "WAIT t stands still for t; WAIT DIN n ON TIMEOUT t waits for an input")
    if statement == "WAIT" and upper.split()[1:2] == ["DIN"] or upper.strip() == "WAIT DIN":
        if upper.rstrip().endswith("TIMEOUT") and at_end:
            return Diagnostic("missing value after TIMEOUT", span, "as in TIMEOUT 5 s")
        if len(upper.split()) >= 4 and "TIMEOUT" not in upper:
            return Diagnostic(f"unexpected {line[col - 1:].strip()!r} after WAIT DIN's state",
                              span, "a WAIT DIN ends there or with TIMEOUT t, as in "
                              "WAIT DIN 3 ON TIMEOUT 5 s")
        return Diagnostic("missing argument: WAIT DIN needs an input number and ON or OFF", span,
                          "as in WAIT DIN 3 ON or WAIT DIN 3 OFF TIMEOUT 5 s")
    return None
