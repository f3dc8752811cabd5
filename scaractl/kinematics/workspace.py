"""Where the arm reaches, and the way out of a point it does not: the messages and hints of
the reach and joint-limit errors.

The flange's distance from the shoulder axis is r(j2) = sqrt(l1^2 + l2^2 + 2 l1 l2 cos j2),
which falls as |j2| grows: the j2 limits, not only |l1 - l2|, set the inner radius of each
elbow's band (the built-in arm: j2 within +-141 deg, r within 163.434..400 mm). At a radius
the flange's polar angle is j1 + atan2(l2 sin j2, l1 + l2 cos j2), so the j1 limits give a
band of angles; phi = j1 + j2 + j4 (+ the tool's yaw) a band of yaws through the j4 limits,
and z = offset + j3 (+ the tool's z) the stroke's band of heights.

Every hint names a way out that works: the other elbow only when it reaches the point within
all four limits, a nearby point only when it is solved again (as written, 3 decimals) and
lies within them (tests/test_hints.py applies each hint and checks the error is gone).
"""

from __future__ import annotations

import math

import numpy as np

from scaractl.kinematics.robot import JOINT_UNITS, JOINTS, Robot
from scaractl.kinematics.scara import flange_of, forward, inverse_point, with_tool

#: How far inside a limit a suggested point is placed [deg or mm].
MARGIN = 0.01
OTHER = {"lefty": "righty", "righty": "lefty"}


def radius_at(robot: Robot, j2: float) -> float:
    """The flange's distance from the shoulder axis [mm] at elbow angle ``j2`` [deg]."""
    c = math.cos(math.radians(j2))
    return math.sqrt(max(robot.l1 ** 2 + robot.l2 ** 2 + 2 * robot.l1 * robot.l2 * c, 0.0))


def elbow_band(robot: Robot, hand: str) -> tuple[float, float] | None:
    """Inner and outer radius [mm] the ``hand`` elbow reaches within the j2 limits (None: the
    limits leave it no angle: a lefty elbow is j2 >= 0, a righty j2 <= 0)."""
    lo, hi = robot.joint_min[1], robot.joint_max[1]
    a, b = (max(lo, 0.0), min(hi, 180.0)) if hand == "lefty" else (max(-hi, 0.0), min(-lo, 180.0))
    if a > b:
        return None
    return radius_at(robot, b), radius_at(robot, a)


def band(robot: Robot) -> tuple[float, float]:
    """The radii [mm] some elbow reaches within the j2 limits: (inner, outer)."""
    bands = [b for b in (elbow_band(robot, h) for h in OTHER) if b is not None]
    return min(b[0] for b in bands), max(b[1] for b in bands)


def describe_band(robot: Robot) -> str:
    """``r = 163.434..400 mm`` (rounded inwards), and what sets the inner radius."""
    inner, outer = band(robot)
    text = f"r = {_up(inner):g}..{_down(outer):g} mm"
    if inner > abs(robot.l1 - robot.l2) + 1e-9:
        text += (f" (the j2 limits {robot.joint_min[1]:g}..{robot.joint_max[1]:g} deg set "
                 "the inner radius)")
    return text


def solve(robot: Robot, pose, hand: str, j1_ref: float, tool=None) -> np.ndarray | None:
    """The joints (4,) of the TCP ``pose`` (x, y, z [mm], phi [deg]) with the elbow ``hand``,
    j1 nearest ``j1_ref`` (as the planner places a move's target); None out of reach."""
    flange = flange_of(np.asarray(pose, float), tool) if tool is not None and any(tool) else pose
    x, y, z, phi = (float(v) for v in flange)
    return inverse_point(robot, x, y, z, phi, hand, j1_ref)


def beyond(robot: Robot, q) -> int | None:
    """The first joint of ``q`` beyond its limit, or None."""
    for j, (value, lo, hi) in enumerate(zip(q, robot.joint_min, robot.joint_max)):
        if not lo - 1e-9 <= value <= hi + 1e-9:
            return j
    return None


def reaches(robot: Robot, pose, hand: str, j1_ref: float, tool=None) -> bool:
    """Whether the ``hand`` elbow reaches ``pose`` within all four joint limits."""
    q = solve(robot, pose, hand, j1_ref, tool)
    return q is not None and beyond(robot, q) is None


def limit_message(robot: Robot, q, joint: int, pose, hand: str, tool=None) -> str:
    """Why ``q`` (the joints of the TCP ``pose``) is refused: ``joint``'s value and limit,
    and the band of the pose's quantity that the limit leaves (r, angle, z or phi)."""
    lo, hi = robot.joint_min[joint], robot.joint_max[joint]
    value, unit = float(q[joint]), JOINT_UNITS[joint]
    limit = lo if value < lo else hi
    where = _fmt(pose[:3])
    if joint == 2:
        tz = float(tool[2]) if tool is not None else 0.0
        low, high = robot.z_offset + lo + tz, robot.z_offset + hi + tz
        z = _beyond(float(pose[2]), low if value < lo else high)
        return (f"z = {z} mm is beyond the j3 stroke (j3 = {_beyond(value, limit)} mm, limit "
                f"{limit:g} mm) at {where}: the TCP's z reaches {low:g}..{high:g} mm"
                + (f" with the tool (z offset {tz:g} mm)" if tz else ""))
    head = (f"joint {JOINTS[joint]} = {_beyond(value, limit)} {unit} is beyond its limit "
            f"{limit:g} {unit} at {where}")
    flange = flange_of(np.asarray(pose, float), tool) if tool is not None and any(tool) else pose
    r = math.hypot(flange[0], flange[1])
    if joint == 1:
        return head + f": r = {r:.3f} mm, the arm reaches {describe_band(robot)}"
    if joint == 0:
        alpha = math.degrees(math.atan2(robot.l2 * math.sin(math.radians(q[1])),
                                        robot.l1 + robot.l2 * math.cos(math.radians(q[1]))))
        return (head + f": at r = {r:.3f} mm the {hand} elbow reaches polar angles "
                f"{lo + alpha:.3f}..{hi + alpha:.3f} deg (this point's: "
                f"{math.degrees(math.atan2(flange[1], flange[0])):.3f} deg)")
    yaw = float(q[0] + q[1]) + (float(tool[3]) if tool is not None else 0.0)
    return head + f": here the {hand} elbow turns the tool to phi = {yaw + lo:.3f}..{yaw + hi:.3f} deg"


def _beyond(value: float, limit: float) -> str:
    """``value`` to 3 decimals, or as many more (up to 12) as show it beyond ``limit``
    (-0.00001, not -0.000)."""
    digits = 3
    while digits < 12 and round(value, digits) == limit:
        digits += 1
    return f"{value:.{digits}f}"


def way_out(robot: Robot, pose, hand: str, j1_ref: float, kind: str, tool=None,
            end=None) -> str | None:
    """A hint for a target ``pose`` the ``hand`` elbow does not reach within the limits: the
    other elbow if it reaches it (and the move's ``end``, where a MOVJ would go instead of a
    Cartesian move through ``pose``), else a point nearby that this elbow reaches (None if
    neither is found)."""
    other = OTHER[hand]
    if reaches(robot, pose, other, j1_ref, tool) and (
            end is None or reaches(robot, end, other, j1_ref, tool)):
        how = f"HAND {other} before this {kind}" if kind in ("MOVJ", "JUMP") else \
            f"HAND {other} and MOVJ instead of this {kind} (a Cartesian move keeps its elbow)"
        return f"the {other} elbow reaches it: {how}"
    near = nearby(robot, pose, hand, j1_ref, tool)
    if near is None:
        return None
    return f"try {_fmt(near)}: the {hand} elbow reaches it within the joint limits"


def nearby(robot: Robot, pose, hand: str, j1_ref: float, tool=None) -> tuple | None:
    """A TCP pose near ``pose`` that the ``hand`` elbow reaches within the joint limits, as
    written (3 decimals); None if none is found. The flange's radius is brought into the
    elbow's band, then each joint into its limits (by MARGIN), and the pose taken forward."""
    elbow = elbow_band(robot, hand)
    if elbow is None:
        return None
    p = np.asarray(pose, float)
    flange = flange_of(p, tool) if tool is not None and any(tool) else p.copy()
    r = math.hypot(flange[0], flange[1])
    inner, outer = elbow
    target = min(max(r, inner + MARGIN), outer - MARGIN)
    if r < 1e-9:
        flange[0] = target
    elif target != r:
        flange[:2] *= target / r
    q = inverse_point(robot, *map(float, flange), hand, j1_ref)
    if q is None:
        return None
    q = np.clip(q, np.asarray(robot.joint_min) + MARGIN, np.asarray(robot.joint_max) - MARGIN)
    near = forward(robot, q)
    if tool is not None and any(tool):
        near = with_tool(near, tool)
    near = tuple(round(float(v), 3) + 0.0 for v in near)
    return near if reaches(robot, near, hand, j1_ref, tool) else None


def _fmt(values) -> str:
    return "(" + ", ".join(f"{v:.3f}" if abs(v) < 1e7 else f"{v:.6g}" for v in values) + ")"


def _up(value: float) -> float:
    return math.ceil(value * 1000 - 1e-6) / 1000


def _down(value: float) -> float:
    return math.floor(value * 1000 + 1e-6) / 1000
