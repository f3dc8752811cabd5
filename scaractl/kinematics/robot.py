"""The arm's configuration: link lengths, Z stroke, joint limits, home pose, defaults.

Read from a TOML file (``--robot FILE``); the built-in default is the seed paper's arm,
``scaractl/robots/paper_scara.toml``.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from scaractl.errors import ScaraError
from scaractl.inputs import read_text

JOINTS = ("j1", "j2", "j3", "j4")
JOINT_UNITS = ("deg", "deg", "mm", "deg")


class RobotConfigError(ScaraError):
    """A robot file is wrong: names the file, the key, the value and what is allowed."""


@dataclass(frozen=True)
class Robot:
    """A 4-axis SCARA arm. Joint vectors are ``(j1 [deg], j2 [deg], j3 [mm], j4 [deg])``."""

    name: str
    l1: float                      # upper arm [mm]
    l2: float                      # forearm [mm]
    z_stroke: float                # [mm]
    z_offset: float                # z of the flange at j3 = 0 [mm]
    joint_min: tuple[float, ...]
    joint_max: tuple[float, ...]
    joint_speed: tuple[float, ...]  # [deg/s | mm/s]
    joint_accel: tuple[float, ...]  # [deg/s^2 | mm/s^2]
    joint_jerk: tuple[float, ...]   # [deg/s^3 | mm/s^3]
    home: tuple[float, ...]         # joints
    speed: float                    # default feed [mm/s]
    accel: float                    # default Cartesian acceleration [mm/s^2]
    decel: float                    # default Cartesian deceleration [mm/s^2]
    jerk: float                     # default Cartesian jerk [mm/s^3]
    k1: float = 1.0                 # quintic zone tuning factor, speeding up (paper eq. 5)
    k2: float = 1.0                 # quintic zone tuning factor, slowing down (paper eq. 8)
    zone_jerk: bool = True          # quintic zones within JERK (False: the paper's pure rule)
    max_speed: float = math.inf     # Cartesian maximum speed, 100 % of SPEED [mm/s]
    max_accel: float = math.inf     # Cartesian maximum acceleration, 100 % of ACCEL [mm/s^2]
    outputs: int = 16               # digital outputs DOUT 1..outputs ([io] outputs)
    inputs: int = 16                # digital inputs DIN 1..inputs ([io] inputs)
    tools: tuple[tuple[int, tuple[float, float, float, float]], ...] = ()
    # ([tools] n = [x, y, z, phi]): each tool's TCP from the flange [mm, mm, mm, deg]
    joint_effort: tuple[float, ...] | None = None   # [joints] effort [N m, N m, N, N m]; optional
    shaping: object = None          # [shaping]: the moves' shaper until a SHAPER (a
                                    # scaractl.kinematics.shaper.Shaper; None: off)
    dynamics_table: tuple = ()      # the [dynamics] table as written (key, value) pairs, lists
                                    # as tuples: the arm's modes, for shapers with no frequency
    mode_finder: object = field(default=None, compare=False, repr=False)
    # (robot, joints) -> (frequency_hz, damping_ratio): the arm's ringing mode at a pose, for
    # shapers with no frequency (scaractl.physics.shaping.with_modes sets it: the [dynamics]
    # model, MuJoCo); None: such a shaper is refused

    def tool(self, number: int) -> tuple[float, float, float, float] | None:
        """Tool ``number``'s offset from the robot file (0: the flange), or None."""
        if number == 0:
            return (0.0, 0.0, 0.0, 0.0)
        return dict(self.tools).get(number)

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius of the planar workspace [mm]."""
        return abs(self.l1 - self.l2), self.l1 + self.l2

    @property
    def joint_scale(self) -> np.ndarray:
        """Joint-space path lengths are measured in joints over this: each joint's speed limit
        (4,) [deg/s, deg/s, mm/s, deg/s], so a length is in seconds at full joint speed."""
        return np.asarray(self.joint_speed, dtype=float)

    @property
    def lower(self) -> np.ndarray:
        return np.asarray(self.joint_min)

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.joint_max)


@functools.lru_cache(maxsize=1)
def default_robot() -> Robot:
    """The seed paper's arm (L1 250 mm, L2 150 mm, Z stroke 150 mm); read once (a Robot is
    immutable)."""
    text = resources.files("scaractl").joinpath("robots/paper_scara.toml").read_text("utf-8")
    return _from_toml(text, "<built-in paper_scara.toml>")


def load_robot(path: str | Path | None) -> Robot:
    """The robot of ``path``, or the default robot for ``None``."""
    if path is None:
        return default_robot()
    return _from_toml(read_text(path, "robot file"), str(path))


#: The largest magnitude of any number in a robot file, and the smallest of a positive one
#: (a length, a stroke, a limit): beyond them a file describes no arm, and later products and
#: quotients would overflow or never end.
LARGEST = 1e9
SMALLEST = 1e-3


#: Digital outputs and inputs of an arm without an ``[io]`` table, and the most a file may give.
DEFAULT_IO = 16
MAX_IO = 4096

#: The keys of each table of a robot file; other tables are read by their own modules.
KEYS = {"links": ("l1", "l2"), "z": ("stroke", "offset"),
        "joints": ("min", "max", "speed", "accel", "jerk", "effort"), "home": ("joints",),
        "cartesian": ("speed", "accel", "decel", "jerk", "max_speed", "max_accel"),
        "quintic": ("k1", "k2", "jerk_limited"), "io": ("outputs", "inputs"),
        "shaping": ("shaper", "frequency_hz", "damping")}
OTHER_TABLES = ("dynamics", "tools")   # scaractl/physics/dynamics.py (simulate); [tools]: _tools
#: The highest tool number (TOOL 1 .. MAX_TOOL; TOOL 0 is the flange).
MAX_TOOL = 15


def _unknown_keys(data: dict, where: str) -> None:
    """A key no table has, or a table no module reads, is an error (a typo would otherwise
    leave a default in force, silently)."""
    from scaractl.suggest import closest

    def fail(what: str, name: str, choices) -> None:
        guess = closest(name, choices)
        raise RobotConfigError(f"{where}: unknown {what}" + (f"; did you mean {guess}?"
                               if guess else f" (known: {', '.join(choices)})"))

    for name, value in data.items():
        if name == "name" or name in OTHER_TABLES:
            continue
        if name not in KEYS:
            fail(f"table [{name}]", name, [*KEYS, *OTHER_TABLES])
        if isinstance(value, dict):
            for key in value:
                if key not in KEYS[name]:
                    fail(f"key [{name}] {key}", key, KEYS[name])


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _from_toml(text: str, where: str) -> Robot:
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except (tomllib.TOMLDecodeError, ValueError) as error:   # ValueError: an int of 5000 digits
        raise RobotConfigError(f"{where}: not valid TOML: {error}") from None
    except RecursionError:
        raise RobotConfigError(f"{where}: not valid TOML: its tables nest too deeply") from None

    def table(section: str) -> dict:
        value = data.get(section, {})
        if not isinstance(value, dict):
            raise RobotConfigError(f"{where}: [{section}] must be a table (a [{section}] header "
                                   f"with keys below it), got {type(value).__name__} {_short(value)}")
        return value

    def finite(value) -> bool:
        # an int compares exactly (10**400 too); NaN and inf fail the comparison
        return (isinstance(value, (int, float)) and not isinstance(value, bool)
                and abs(value) <= LARGEST)

    def number(section: str, key: str, positive: bool = True, default=None) -> float:
        value = table(section).get(key, default)
        if value is None:
            raise RobotConfigError(f"{where}: missing [{section}] {key}")
        if not finite(value):
            raise RobotConfigError(f"{where}: [{section}] {key} = {_short(value)} is not a finite "
                                   f"number of magnitude up to {LARGEST:g}")
        if positive and value < SMALLEST:
            raise RobotConfigError(f"{where}: [{section}] {key} = {value} must be at least {SMALLEST:g}")
        return float(value)

    def flag(section: str, key: str, default: bool) -> bool:
        value = table(section).get(key, default)
        if not isinstance(value, bool):
            raise RobotConfigError(f"{where}: [{section}] {key} = {_short(value)} must be true or false")
        return value

    def count(section: str, key: str, default: int) -> int:
        value = table(section).get(key, default)
        if not (isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= MAX_IO):
            raise RobotConfigError(f"{where}: [{section}] {key} = {_short(value)} must be a whole "
                                   f"number in 0..{MAX_IO}")
        return value

    def vector(section: str, key: str, positive: bool = False) -> tuple[float, ...]:
        value = table(section).get(key)
        if value is None:
            raise RobotConfigError(f"{where}: missing [{section}] {key} (4 numbers: j1, j2, j3, j4)")
        if not isinstance(value, list) or len(value) != 4 or not all(map(finite, value)):
            raise RobotConfigError(
                f"{where}: [{section}] {key} must be 4 finite numbers (j1, j2, j3, j4) of "
                f"magnitude up to {LARGEST:g}, got {_short(value)}")
        if positive and any(v < SMALLEST for v in value):
            raise RobotConfigError(f"{where}: [{section}] {key} = {value} must all be at least "
                                   f"{SMALLEST:g}")
        return tuple(float(v) for v in value)

    _unknown_keys(data, where)
    lo, hi = vector("joints", "min"), vector("joints", "max")
    for name, a, b in zip(JOINTS, lo, hi):
        if a >= b:
            raise RobotConfigError(f"{where}: joint {name} min {a} must be below max {b}")
    name = data.get("name", Path(where).stem)
    if not isinstance(name, str):
        raise RobotConfigError(f"{where}: name = {_short(name)} must be a string")
    robot = Robot(
        name=name,
        l1=number("links", "l1"), l2=number("links", "l2"),
        z_stroke=number("z", "stroke"), z_offset=number("z", "offset", positive=False, default=0.0),
        joint_min=lo, joint_max=hi,
        joint_speed=vector("joints", "speed", True), joint_accel=vector("joints", "accel", True),
        joint_jerk=vector("joints", "jerk", True),
        home=vector("home", "joints"),
        speed=number("cartesian", "speed"), accel=number("cartesian", "accel"),
        decel=number("cartesian", "decel"), jerk=number("cartesian", "jerk"),
        k1=number("quintic", "k1", default=1.0), k2=number("quintic", "k2", default=1.0),
        zone_jerk=flag("quintic", "jerk_limited", default=True),
        max_speed=number("cartesian", "max_speed", default=table("cartesian").get("speed")),
        max_accel=number("cartesian", "max_accel", default=max(
            number("cartesian", "accel"), number("cartesian", "decel"))),
        outputs=count("io", "outputs", DEFAULT_IO), inputs=count("io", "inputs", DEFAULT_IO),
        joint_effort=vector("joints", "effort", True) if "effort" in table("joints") else None,
    )
    if not lo[2] >= 0.0 or not hi[2] <= robot.z_stroke:
        raise RobotConfigError(
            f"{where}: joint j3 limits [{lo[2]:g}, {hi[2]:g}] mm must lie within the Z stroke "
            f"[0, {robot.z_stroke:g}] mm ([z] stroke)")
    robot = replace(robot, tools=_tools(data.get("tools", {}), where, finite, _short),
                    shaping=_shaping(table("shaping"), where, number),
                    dynamics_table=_frozen(data.get("dynamics", {})))
    if robot.l1 == robot.l2:
        raise RobotConfigError(f"{where}: l1 = l2 = {robot.l1} mm puts the tool on the shoulder axis")
    for key in ("k1", "k2"):
        if getattr(robot, key) > 4 / 3:
            raise RobotConfigError(
                f"{where}: [quintic] {key} = {getattr(robot, key)} would take a zone's peak "
                f"acceleration (0.75 k A) over its limit; allowed: 0 < {key} <= 4/3")
    for name, value, a, b in zip(JOINTS, robot.home, lo, hi):
        if not a <= value <= b:
            raise RobotConfigError(f"{where}: home {name} = {value} is outside its limits [{a}, {b}]")
    return robot


def _tools(table, where: str, finite, short) -> tuple:
    """The [tools] table: keys ``1`` .. ``MAX_TOOL``, each 4 finite numbers x, y, z [mm],
    phi [deg] (the TCP from the flange), checked key by key."""
    if not isinstance(table, dict):
        raise RobotConfigError(f"{where}: [tools] must be a table (a [tools] header with keys "
                               f"1 = [x, y, z, phi] below it), got {type(table).__name__} "
                               f"{short(table)}")
    tools = []
    for key, value in table.items():
        if not (key.isdigit() and 1 <= int(key) <= MAX_TOOL):
            raise RobotConfigError(f"{where}: [tools] {key}: a tool is numbered 1..{MAX_TOOL} "
                                   "(TOOL 0 is the flange)")
        if not isinstance(value, list) or len(value) != 4 or not all(map(finite, value)):
            raise RobotConfigError(
                f"{where}: [tools] {key} must be 4 finite numbers [x, y, z, phi] (mm, mm, mm, "
                f"deg) of magnitude up to {LARGEST:g}, got {short(value)}")
        tools.append((int(key), tuple(float(v) for v in value)))
    return tuple(sorted(tools))


def _shaping(table: dict, where: str, number):
    """The [shaping] table: ``shaper`` (zv, zvd, mzv, ei or off), ``frequency_hz`` (default:
    the arm's mode where each move ends, from [dynamics]) and ``damping`` (default: the
    mode's); a Shaper, or None (no table, or off)."""
    from scaractl.kinematics.shaper import DAMPING_RANGE, FREQUENCY_RANGE, SHAPERS, Shaper

    if not table:
        return None
    kind = table.get("shaper")
    if kind not in (*SHAPERS, "off"):
        raise RobotConfigError(f"{where}: [shaping] shaper = {_short(kind)} must be one of "
                               f"{', '.join(SHAPERS)}, off")
    values = []
    for key, (low, high), unit in (("frequency_hz", FREQUENCY_RANGE, " Hz"),
                                   ("damping", DAMPING_RANGE, "")):
        if key not in table:
            values.append(None)
            continue
        value = number("shaping", key, positive=False)
        if not low <= value <= high:
            raise RobotConfigError(f"{where}: [shaping] {key} = {value:g} is out of range: "
                                   f"allowed [{low:g}, {high:g}]{unit}")
        values.append(value)
    return None if kind == "off" else Shaper(kind, *values)


def _frozen(value):
    """A TOML value made hashable (tables as sorted (key, value) pairs, lists as tuples)."""
    if isinstance(value, dict):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value
