"""Digital inputs offline: how long each ``WAIT DIN`` waits, from an inputs file.

An inputs file (TOML, ``--inputs inputs.toml``) says when each input changes, one table per
input (any input not listed comes at once, and a note says so)::

    [din.3]              # input 3's level over the program's time
    initial = "off"      # its level at t = 0 (default off)
    on = [1.5, 6.0]      # it rises at these times [s from the program's start]
    off = [4.0]          # it falls at these

    [din.5]
    delay = 0.25         # every WAIT on input 5 is answered this long after it begins [s]

A ``WAIT DIN n ON`` that begins at time T ends at the first time at or after T when input n
is ON (at once if it is ON at T); with ``delay`` it lasts exactly that. A wait whose TIMEOUT
expires first, or whose input never comes, is an error at the WAIT. Each WAIT DIN becomes a
WAIT of that duration: the arm stands at rest, as for ``WAIT t``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from scaractl.errors import Diagnostic, ProgramError, ScaraError, folded
from scaractl.inputs import read_text
from scaractl.kinematics.robot import Robot
from scaractl.lang.moves import Program
from scaractl.lang.values import shown
from scaractl.motion.pieces import Trajectory, in_context
from scaractl.motion.planned import build

#: Keys of an input's table.
KEYS = ("initial", "on", "off", "delay")
#: Times in an inputs file are at most this [s] (a year).
LONGEST = 3.2e7


class InputsFileError(ScaraError):
    """An inputs file is wrong: names the file, the key, the value and what is allowed."""


@dataclass(frozen=True)
class InputLevel:
    """One input as an inputs file gives it: ``edges`` (time [s], level) in time order, or a
    ``delay`` [s] after each wait's start."""

    initial: bool = False
    edges: tuple[tuple[float, bool], ...] = ()
    delay: float | None = None

    def comes(self, state: bool, begin: float) -> float | None:
        """The first time at or after ``begin`` when the input is ``state`` (None: never)."""
        if self.delay is not None:
            return begin + self.delay
        level = self.initial
        for t, new in self.edges:
            if t <= begin:
                level = new
        if level == state:
            return begin
        return next((t for t, new in self.edges if t > begin and new == state), None)


@dataclass(frozen=True)
class Inputs:
    """The inputs file's inputs, by number (``path`` for messages)."""

    levels: dict[int, InputLevel]
    path: str = "inputs"


def load_inputs(path: str | Path, robot: Robot) -> Inputs:
    """Read and check an inputs file: every key and value, input numbers in 1..[io] inputs.
    Its errors carry ``file``: the inputs file (``check --json`` names it)."""
    try:
        return _load_inputs(path, robot)
    except ScaraError as error:
        error.file = str(path)
        raise


def _load_inputs(path: str | Path, robot: Robot) -> Inputs:
    where = str(path)
    text = read_text(path, "inputs file")
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except (tomllib.TOMLDecodeError, ValueError) as error:    # ValueError: an int too long
        raise InputsFileError(f"{where}: not valid TOML: {error}") from None
    except RecursionError:
        raise InputsFileError(f"{where}: not valid TOML: its tables nest too deeply") from None
    extra = [k for k in data if k != "din"]
    if extra:
        raise InputsFileError(f"{where}: unknown table [{extra[0]}]; inputs are tables "
                              "[din.N] (N the input's number)")
    tables = data.get("din", {})
    if not isinstance(tables, dict):
        raise InputsFileError(f"{where}: din must be tables [din.N], got {tables!r}")
    levels = {}
    for name, table in tables.items():
        if not (name.isdigit() and 1 <= int(name) <= robot.inputs):
            raise InputsFileError(f"{where}: [din.{name}]: an input's number must be in "
                                  f"1..{robot.inputs} ([io] inputs of the robot file)")
        levels[int(name)] = _level(table, f"{where}: [din.{name}]")
    return Inputs(levels, where)


def _time(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            0 <= value <= LONGEST):
        raise InputsFileError(f"{where} = {shown(repr(value))} must be a time in "
                              f"[0, {LONGEST:g}] s")
    return float(value)


def _level(table, where: str) -> InputLevel:
    if not isinstance(table, dict):
        raise InputsFileError(f"{where} must be a table with keys {', '.join(KEYS)}")
    for key in table:
        if key not in KEYS:
            raise InputsFileError(f"{where}: unknown key {key!r} (known: {', '.join(KEYS)})")
    initial = table.get("initial", "off")
    if initial not in ("on", "off"):
        raise InputsFileError(f"{where} initial = {initial!r} must be \"on\" or \"off\"")
    if "delay" in table:
        if "on" in table or "off" in table:
            raise InputsFileError(f"{where}: give either delay or on/off times, not both")
        return InputLevel(initial == "on", (), _time(table["delay"], f"{where} delay"))
    edges = []
    for key in ("on", "off"):
        times = table.get(key, [])
        if not isinstance(times, list):
            times = [times]
        edges += [(_time(t, f"{where} {key}"), key == "on") for t in times]
    edges.sort()
    for (a, _), (b, _) in zip(edges, edges[1:]):
        if a == b:
            raise InputsFileError(f"{where}: the input changes twice at {a:g} s")
    return InputLevel(initial == "on", tuple(edges))


def _wait_start(traj: Trajectory, move: int) -> float:
    """When the WAIT ``move`` begins: where the moves before it end [s]."""
    if not traj.pieces:
        return 0.0
    times = traj.plan.section_times()
    ends = [times[k, 1] for k, p in enumerate(traj.pieces)
            if p.move < move and not math.isnan(times[k, 1])]
    return float(ends[-1]) if ends else 0.0


def with_waits(program: Program, durations) -> Program:
    """``program`` with its first WAIT DINs lasting ``durations`` [s] (the others none)."""
    if not durations:
        return program
    moves, k = list(program.moves), 0
    for i, m in enumerate(moves):
        if getattr(m, "wait_input", None) is not None:
            if k == len(durations):
                break
            moves[i] = replace(m, duration=float(durations[k]))
            k += 1
    return replace(program, moves=tuple(moves))


def input_waits(program: Program, traj: Trajectory) -> tuple:
    """Each WAIT DIN of ``program`` planned as ``traj``: (when it begins [s], input, state,
    timeout [s] or None, its line)."""
    return tuple((_wait_start(traj, k), m.wait_input.input, m.wait_input.state,
                  m.wait_input.timeout, m.line)
                 for k, m in enumerate(program.moves) if getattr(m, "wait_input", None))


def at_once_note(move, source: str | None = None) -> Diagnostic:
    """The note of a ``WAIT DIN`` whose input the inputs file ``source`` does not give (None:
    no ``--inputs``): the input is taken at once."""
    wait = move.wait_input
    why = f"input {wait.input} is not in {source}" if source else "no --inputs given"
    return Diagnostic(in_context(move, f"{wait.describe()}: {why}; the input is taken as "
                                 f"{'ON' if wait.state else 'OFF'} at once"), move.span,
                      severity="note", code="input-at-once")


def at_once_notes(program: Program, inputs: Inputs | None = None) -> tuple[Diagnostic, ...]:
    """The notes of the ``WAIT DIN``s of ``program`` whose input ``inputs`` do not give (all
    of them without ``inputs``): each input is taken at once (:func:`at_once_note`)."""
    levels = inputs.levels if inputs is not None else {}
    return tuple(at_once_note(m, inputs.path if inputs is not None else None)
                 for m in program.moves
                 if getattr(m, "wait_input", None) and m.wait_input.input not in levels)


def plan_with_inputs(program: Program, robot: Robot, profile: str | None = None,
                     cycle: float | None = None, inputs: Inputs | None = None,
                     stops=()) -> Trajectory:
    """Plan ``program``, each ``WAIT DIN`` lasting as ``inputs`` say (by default: none, and a
    note for each). Raises :class:`ProgramError` for a wait that times out or never ends."""
    waits = [k for k, m in enumerate(program.moves) if getattr(m, "wait_input", None)]
    if not waits:
        return build(program, robot, profile, cycle, stops)
    moves = list(program.moves)
    notes, problems = [], []
    levels = inputs.levels if inputs is not None else {}
    source = inputs.path if inputs is not None else None
    traj = None
    for k in waits:
        move = moves[k]
        wait = move.wait_input
        level = levels.get(wait.input)
        state = "ON" if wait.state else "OFF"
        if level is None:
            notes.append(at_once_note(move, source))
            continue
        if level.delay is not None:
            begin, comes = None, level.delay
        else:
            traj = build(replace(program, moves=tuple(moves)), robot, profile, cycle, stops)
            begin = _wait_start(traj, k)
            comes = level.comes(wait.state, begin)
            comes = None if comes is None else comes - begin
        if wait.timeout is not None and (comes is None or comes > wait.timeout):
            when = (f"input {wait.input} comes {comes:.6g} s after the wait began" if comes
                    is not None else f"input {wait.input} never becomes {state} after it began")
            began = "" if begin is None else f" at t = {begin:.6g} s"
            problems.append(Diagnostic(in_context(move, f"{wait.describe()} times out: the wait "
                                                  f"began{began} and {when} "
                                                  f"({source})"), move.span,
                                       "the offline run stops at a WAIT DIN whose TIMEOUT "
                                       "expires; change the inputs file or the TIMEOUT"))
            break
        if comes is None:
            problems.append(Diagnostic(in_context(move, f"{wait.describe()} never ends: input "
                                                  f"{wait.input} never becomes {state} after "
                                                  f"t = {begin:.6g} s ({source})"), move.span,
                                       "give the input a change after the wait begins, or a "
                                       "TIMEOUT"))
            break
        moves[k] = replace(move, duration=comes)
        notes.append(Diagnostic(in_context(move, f"{wait.describe()}: waits {comes:.6g} s for "
                                           f"input {wait.input} ({source})"), move.span,
                                severity="note", code="input-waited"))
    if problems:
        raise ProgramError(folded(problems), program.path, program.source)
    traj = build(replace(program, moves=tuple(moves)), robot, profile, cycle, stops)
    return replace(traj, notes=tuple(sorted(traj.notes + tuple(notes),
                                            key=lambda d: d.span.line if d.span else 0)))
