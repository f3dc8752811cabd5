"""``check --json``: a program's diagnostics (errors and the planner's notes) as data."""

from __future__ import annotations

from collections.abc import Callable

from scaractl.errors import EXIT_OK, Diagnostic, ProgramError, ScaraError


def diagnostic_json(d: Diagnostic, program: str | None = None) -> dict:
    """One diagnostic: the ``file`` it is in (an INCLUDEd file, or ``program``), 1-based
    ``line`` and ``column`` (None where no place applies), the span's end, ``severity``
    (error | note), ``message``, ``hint``, ``code`` (notes' kind)."""
    span = d.span
    return {"file": span.source.path if span and span.source else program,
            "line": span.line if span else None, "column": span.column if span else None,
            "end_line": span.end_line if span else None,
            "end_column": span.end_column if span else None,
            "severity": d.severity, "message": d.message, "hint": d.hint, "code": d.code}


def check_report(check: Callable, program: str) -> tuple[dict, int]:
    """Run ``check()`` (returns the program and its run) and report it as
    ``{"ok", "program", "diagnostics": [...], ...}`` with the exit code the check earns."""
    try:
        prog, result = check()
    except ProgramError as error:
        return {"ok": False, "program": program,
                "diagnostics": [diagnostic_json(d, program) for d in error.diagnostics]}, error.exit_code
    except ScaraError as error:      # about the program, or the file it names (``file``)
        where = getattr(error, "file", None) or program
        return {"ok": False, "program": program,
                "diagnostics": [diagnostic_json(Diagnostic(str(error), None), where)]}, error.exit_code
    traj = result.trajectory
    return {"ok": True, "program": program,
            "diagnostics": [diagnostic_json(n, program) for n in traj.notes],
            "moves": len(prog.moves), "cycle_s": prog.cycle, "profile": traj.profile,
            "duration_s": result.duration,
            "output_events": [e.as_json() for e in result.outputs.events],
            **({"timing": result.timing().as_json()} if hasattr(result, "timing") else {}),
            # a long program's run lists its first notes (scaractl.pipeline.blocked.NOTES_KEPT)
            **({"notes_omitted": result.notes_total - len(traj.notes)}
               if getattr(result, "notes_total", len(traj.notes)) > len(traj.notes) else {})
            }, EXIT_OK
