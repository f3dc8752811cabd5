"""The arm's mass, stiffness and servo data: the robot file's ``[dynamics]`` table.

``scaractl simulate`` needs what the kinematic part of the robot file does not say: the
masses, centres of mass and inertias of the links, the quill, the tool and the payload, the
reflected rotor inertia and the transmission stiffness of every joint, its damping, and the
servo's bandwidth and feedforward. They are read here from the same TOML file
(:func:`load_dynamics`), checked key by key like the rest of the file: a wrong value is
refused with one line naming the file, the key, the value and what is allowed.

Units: kg, mm (centres of mass, as every length of the file), kg m^2; joint vectors are
``[j1, j2, j3, j4]`` with j3 in the linear units (kg for its reflected mass, N/m for its
stiffness). docs/physics.md describes every key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from scaractl.inputs import read_text
from scaractl.kinematics.robot import JOINTS, Robot, RobotConfigError

#: Allowed ranges, (low, high, low allowed itself): beyond them a value describes no arm of
#: this kind (a 1000 kg link, a 5 kHz transmission) and the simulation would be meaningless.
RANGES = {
    "mass": (1e-6, 1000.0, True),          # kg, of a body that moves (MuJoCo needs > 0)
    "payload": (0.0, 1000.0, True),        # kg
    "inertia": (1e-9, 1000.0, True),       # kg m^2 (rotor: kg for j3)
    "payload_inertia": (0.0, 1000.0, True),
    "resonance_hz": (0.5, 2000.0, True),
    "stiffness": (0.0, 1e12, False),       # N m/rad, N/m
    "damping_ratio": (0.0, 1.0, True),
    "servo_bandwidth_hz": (0.1, 1000.0, True),
    "servo_damping": (0.1, 10.0, True),
}


class DynamicsError(RobotConfigError):
    """A ``[dynamics]`` table is wrong (names the file, the key, the value, the range)."""


@dataclass(frozen=True)
class Dynamics:
    """Everything the simulation needs beyond :class:`~scaractl.kinematics.robot.Robot`.

    Joint vectors are ``(j1, j2, j3, j4)``; j3's entries are in linear units.
    Exactly one of ``stiffness`` and ``resonance_hz`` is set.
    """

    link_mass: tuple[float, float]          # upper arm, forearm [kg]
    link_com: tuple[float, float]           # from each link's joint axis along the link [mm]
    link_inertia: tuple[float, float]       # about the centre of mass, vertical axis [kg m^2]
    quill_mass: float                       # moves with j3, turns with the forearm [kg]
    quill_inertia: float                    # [kg m^2]
    tool_mass: float                        # moves with j3, turns with j4 [kg]
    tool_inertia: float                     # [kg m^2]
    payload: float                          # on the tool axis [kg]
    payload_inertia: float                  # [kg m^2]
    rotor_inertia: tuple[float, ...]        # reflected to the joint [kg m^2, kg m^2, kg, kg m^2]
    stiffness: tuple[float, ...] | None     # transmission [N m/rad, N m/rad, N/m, N m/rad]
    resonance_hz: tuple[float, ...] | None  # or: the link on its transmission, rotor held [Hz]
    damping_ratio: tuple[float, ...]        # of that transmission mode
    servo_bandwidth_hz: tuple[float, ...]   # position loop, on the motor side
    servo_damping: tuple[float, ...]        # its damping ratio
    velocity_feedforward: bool = True
    torque_feedforward: bool = True         # the rigid inverse dynamics of the command
    resonance_origin: str = "[dynamics] resonance_hz"   # who gave resonance_hz (for messages)

    def with_resonance(self, hz: float) -> "Dynamics":
        """Every joint's first resonance ``hz`` (``--f-res``), the stiffness derived from it."""
        _check_range("--f-res", hz, "resonance_hz", "")
        return replace(self, stiffness=None, resonance_hz=(float(hz),) * 4,
                       resonance_origin="--f-res")

    def with_payload(self, kg: float) -> "Dynamics":
        """The same arm carrying ``kg`` (``--payload``)."""
        _check_range("--payload", kg, "payload", "")
        return replace(self, payload=float(kg))


def load_dynamics(path: str | Path | None, robot: Robot, required: bool = True) -> Dynamics | None:
    """The ``[dynamics]`` table of the robot file ``path`` (None: the built-in paper arm); a
    file without one is an error, or None where not ``required`` (the URDF's inertias)."""
    if path is None:
        where = "<built-in paper_scara.toml>"
        text = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text("utf-8")
    else:
        where = str(path)
        text = read_text(path, "robot file")
    try:                    # the robot's own loader has read it already: it is valid TOML
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as error:   # an int too long
        raise DynamicsError(f"{where}: not valid TOML: {error}") from None
    table = data.get("dynamics")
    if table is None and not required:
        return None
    if table is None:
        raise DynamicsError(f"{where}: no [dynamics] table: `simulate` needs the arm's masses, "
                            "stiffness and servo data (docs/physics.md lists the keys; "
                            "scaractl/robots/paper_scara.toml is an example)")
    if not isinstance(table, dict):
        raise DynamicsError(f"{where}: [dynamics] must be a table, got {type(table).__name__}")
    return dynamics_from_table(table, robot, where)


def dynamics_from_table(table: dict, robot: Robot, where: str = "<dynamics>") -> Dynamics:
    """A checked :class:`Dynamics` from the ``[dynamics]`` table's keys."""
    known = set(Dynamics.__dataclass_fields__) - {"resonance_origin"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise DynamicsError(f"{where}: [dynamics] {unknown[0]} is not a key of this table "
                            f"(allowed: {', '.join(sorted(known))})")

    def number(key: str, kind: str, default=None) -> float:
        value = table.get(key, default)
        if value is None:
            raise DynamicsError(f"{where}: missing [dynamics] {key}")
        _check_range(f"[dynamics] {key}", value, kind, where)
        return float(value)

    def vector(key: str, kind: str, n: int = 4, default=None):
        value = table.get(key, default)
        if value is None:
            raise DynamicsError(f"{where}: missing [dynamics] {key} ({n} numbers"
                                + (": j1, j2, j3, j4)" if n == 4 else ")"))
        if not isinstance(value, list) or len(value) != n:
            raise DynamicsError(f"{where}: [dynamics] {key} must be {n} numbers"
                                + (" (j1, j2, j3, j4)" if n == 4 else "") + f", got {_short(value)}")
        for i, v in enumerate(value):
            name = JOINTS[i] if n == 4 else ("upper arm", "forearm")[i]
            _check_range(f"[dynamics] {key} ({name})", v, kind, where)
        return tuple(float(v) for v in value)

    def flag(key: str, default: bool) -> bool:
        value = table.get(key, default)
        if not isinstance(value, bool):
            raise DynamicsError(f"{where}: [dynamics] {key} = {_short(value)} must be true or false")
        return value

    if ("stiffness" in table) == ("resonance_hz" in table):
        raise DynamicsError(f"{where}: [dynamics] needs exactly one of stiffness (N m/rad, j3 "
                            "N/m) and resonance_hz (Hz), 4 numbers each")
    com = _com(table, robot, where)
    return Dynamics(
        link_mass=vector("link_mass", "mass", 2), link_com=com,
        link_inertia=vector("link_inertia", "inertia", 2),
        quill_mass=number("quill_mass", "mass"), quill_inertia=number("quill_inertia", "inertia"),
        tool_mass=number("tool_mass", "mass"), tool_inertia=number("tool_inertia", "inertia"),
        payload=number("payload", "payload", 0.0),
        payload_inertia=number("payload_inertia", "payload_inertia", 0.0),
        rotor_inertia=vector("rotor_inertia", "inertia"),
        stiffness=vector("stiffness", "stiffness") if "stiffness" in table else None,
        resonance_hz=vector("resonance_hz", "resonance_hz") if "resonance_hz" in table else None,
        damping_ratio=vector("damping_ratio", "damping_ratio"),
        servo_bandwidth_hz=vector("servo_bandwidth_hz", "servo_bandwidth_hz"),
        servo_damping=vector("servo_damping", "servo_damping", default=[1.0] * 4),
        velocity_feedforward=flag("velocity_feedforward", True),
        torque_feedforward=flag("torque_feedforward", True),
    )


def _com(table: dict, robot: Robot, where: str) -> tuple[float, float]:
    """``link_com``: each within [-l, l] of its link's joint axis [mm]."""
    value = table.get("link_com")
    if value is None:
        raise DynamicsError(f"{where}: missing [dynamics] link_com (2 numbers: upper arm, forearm, mm)")
    if not isinstance(value, list) or len(value) != 2:
        raise DynamicsError(f"{where}: [dynamics] link_com must be 2 numbers (upper arm, forearm "
                            f"[mm]), got {_short(value)}")
    for name, v, length in zip(("upper arm", "forearm"), value, (robot.l1, robot.l2)):
        if not _real(v) or abs(v) > length:
            raise DynamicsError(f"{where}: [dynamics] link_com ({name}) = {_short(v)} must be a "
                                f"number of mm within [-{length:g}, {length:g}] (the link's length)")
    return float(value[0]), float(value[1])


def _real(value) -> bool:
    """A finite number (an int of any size: math.isfinite of a 400-digit int overflows)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and (
        isinstance(value, int) or math.isfinite(value))


def _check_range(name: str, value, kind: str, where: str) -> None:
    low, high, closed = RANGES[kind]
    ok = _real(value) and (value >= low if closed else value > low) and value <= high
    if not ok:
        bracket = "[" if closed else "("
        raise DynamicsError(f"{where}: " * bool(where) + f"{name} = {_short(value)} must be a "
                            f"number in {bracket}{low:g}, {high:g}]")


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
