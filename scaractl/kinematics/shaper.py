"""The input shaper an arm's moves use, as a robot file's ``[shaping]`` or a program's
``SHAPER`` names it (the shaping itself: :mod:`scaractl.motion.shaping`)."""

from __future__ import annotations

from dataclasses import dataclass

#: The shapers a program or a robot file may name.
SHAPERS = ("zv", "zvd", "mzv", "ei")
#: Allowed design values: frequency [Hz], damping ratio.
FREQUENCY_RANGE = (0.5, 1000.0)
DAMPING_RANGE = (0.0, 0.9)


@dataclass(frozen=True)
class Shaper:
    """A shaper as written: ``kind`` (one of :data:`SHAPERS`), its design frequency
    ``frequency_hz`` [Hz] (None: the arm's mode where the move ends, from the robot file's
    ``[dynamics]``), and the mode's damping ratio ``damping`` (None: the model's, or 0 with a
    frequency given)."""

    kind: str
    frequency_hz: float | None = None
    damping: float | None = None

    @property
    def text(self) -> str:
        """``zvd 12.5 Hz`` / ``zvd (the arm's mode)``."""
        if self.frequency_hz is None:
            return f"{self.kind} (the arm's mode)"
        return f"{self.kind} {self.frequency_hz:g} Hz" + (
            f" damping {self.damping:g}" if self.damping else "")
