"""A seeded differential test: random programs of nested loops, conditions and calls, expanded
by the language and by a direct Python model of the same program; the targets must agree
exactly. ``SCARACTL_LANG_SWEEP`` sets the count (default 200)."""

import math
import os
import random

import pytest

from scaractl.lang import compile_program

COUNT = int(os.environ.get("SCARACTL_LANG_SWEEP", "200"))


class _Program:
    """Builds a program's lines and, beside them, the targets it must reach."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.base = (250.0 + rng.randint(0, 40), float(rng.randint(-40, 40)), 60.0, 0.0)
        self.lines = [f"BASE = ({self.base[0]:g}, {self.base[1]:g}, 60, 0)",
                      "PROC visit(a, b)", "  MOVL BASE + (a, b, 0, 0)", "ENDPROC",
                      "PROC twice(a)", "  CALL visit(a, 0)", "  CALL visit(0, a)", "ENDPROC"]
        self.targets: list[tuple] = []
        self.names = 0

    def at(self, a: float, b: float) -> None:
        x, y, z, phi = self.base
        self.targets.append((x + a, y + b, z, phi))

    def statement(self, env: dict, depth: int, lines: list, run: bool) -> None:
        """One random statement into ``lines``; its targets recorded when ``run`` (once per
        execution the caller makes)."""
        rng = self.rng
        roll = rng.random() if depth < 3 else rng.random() * 0.4
        if roll < 0.2:
            c = rng.choice((1, 2, 0.5, -3))
            lines.append(f"CALL visit({self.expr(env)} * {c:g}, {c:g})")
            if run:
                self.at(self.value(env) * c, c)
        elif roll < 0.4:
            lines.append(f"CALL twice({self.expr(env)} + 1)")
            if run:
                v = self.value(env) + 1
                self.at(v, 0.0)
                self.at(0.0, v)
        elif roll < 0.7:
            var = f"v{depth}"
            start, step = rng.randint(-3, 3), rng.choice((1, 2, 3, -1, -2, 0.5))
            stop = start + step * rng.randint(-1, 4)
            lines.append(f"FOR {var} = {start} TO {stop:g} STEP {step:g}")
            body: list = []
            count = max(0, math.floor((stop - start) / step + 1e-9) + 1)
            template = [self.rng.random() for _ in range(rng.randint(1, 2))]
            seed = rng.random()
            for k in range(max(count, 1)):
                inner = dict(env, current=var, **{var: start + k * step})
                self.rng = random.Random(seed)          # the same body each iteration
                body = []
                for _ in template:
                    self.statement(inner, depth + 1, body, run and k < count)
            self.rng = rng
            lines += ["  " + b for b in body] + ["NEXT"]
        elif roll < 0.85 and env.get("current"):
            var = env["current"]
            limit = rng.randint(-2, 3)
            lines.append(f"IF {var} > {limit}")
            then, other = [], []
            taken = env[var] > limit
            seed = rng.random()
            self.rng = random.Random(seed)
            self.statement(env, depth + 1, then, run and taken)
            self.rng = random.Random(seed + 1)
            self.statement(env, depth + 1, other, run and not taken)
            self.rng = rng
            lines += ["  " + b for b in then] + ["ELSE"] + ["  " + b for b in other] + ["ENDIF"]
        else:
            self.names += 1
            n, m = f"n{depth}_{self.names}", rng.randint(0, 3)
            lines += [f"{n} = 0", f"WHILE {n} < {m}", f"  {n} = {n} + 1",
                      f"  MOVL BASE + ({n}, -{n}, 0, 0)", "WEND"]
            if run:
                for k in range(1, m + 1):
                    self.at(float(k), float(-k))

    def expr(self, env: dict) -> str:
        return env.get("current") or "1"

    def value(self, env: dict) -> float:
        return float(env[env["current"]]) if env.get("current") else 1.0


def test_expansion_agrees_with_a_direct_model():
    rng = random.Random(14)
    checked = 0
    for case in range(COUNT):
        program = _Program(rng)
        body: list = []
        for _ in range(rng.randint(1, 4)):
            program.statement({}, 0, body, True)
        text = "\n".join(program.lines + body) + "\n"
        got = [m.target.values for m in compile_program(text).moves]
        assert got == program.targets, f"case {case}:\n{text}"
        checked += len(got)
    assert checked > COUNT          # the programs moved, not only looped over nothing


@pytest.mark.parametrize("step", [0.1, 0.25, -0.3, 1 / 3])
def test_fractional_steps_include_the_end(step):
    start, stop = 1.0, 1.0 + 6 * step
    program = compile_program(f"FOR x = {start!r} TO {stop!r} STEP {step!r}\n"
                              "  MOVL (300, 0, 50 + x, 0)\nNEXT")
    assert [m.target.values[2] for m in program.moves] == [50 + (start + k * step) for k in range(7)]
