"""The arm as a URDF robot description: links, joints, limits and inertias in SI units.

The chain (docs/robot.md, docs/ros.md), one frame per link, every joint axis vertical (+z):

    base_link -j1 (revolute)-> l1 -j2 (revolute, at x = l1)-> l2
      -j3 (prismatic, at x = l2, z = z_offset)-> quill -j4 (revolute)-> flange [-fixed-> tcp]

so that the flange frame's origin is scaractl's flange pose, x = L1 cos j1 + L2 cos(j1 + j2),
y = L1 sin j1 + L2 sin(j1 + j2), z = z_offset + j3, yaw = j1 + j2 + j4 (docs/motion.md). The
``tcp`` frame, written for a tool (x, y, z [mm], phi [deg]) when one is asked for, is that
tool's TCP in the flange's frame. Joint positions are in rad (j1, j2, j4) and m (j3), speeds in
rad/s and m/s, efforts in N m and N ([joints] effort of the robot file; 0 where it gives none:
URDF requires the attribute). Inertial data come from the ``[dynamics]`` table where the robot
file has one: the link masses at their centres of mass, the quill, the tool (and the payload,
fixed on the flange) with their vertical moments (the file gives only those; the other two
diagonal moments are set equal, as ``simulate`` does). Visual shapes are schematic boxes and
cylinders, placed above the quill's travel; they do not touch the kinematics.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

from scaractl.kinematics.robot import JOINTS, Robot

#: Metres per mm and radians per degree: the robot file's units to the URDF's, per joint.
TO_SI = (math.pi / 180.0, math.pi / 180.0, 1e-3, math.pi / 180.0)
#: Joint types: j3 is the ball-screw's travel, the others turn about the vertical.
JOINT_TYPES = ("revolute", "revolute", "prismatic", "revolute")
#: The link each joint moves (its child), in the order of JOINTS.
LINKS = ("l1", "l2", "quill", "flange")
BASE = "base_link"
TCP = "tcp"


def _num(value: float) -> str:
    """A number as URDF text: shortest round-trip repr (exact to the last bit)."""
    text = repr(float(value))
    return "0" if text in ("0.0", "-0.0") else text.removesuffix(".0")


def _xyz(*values: float) -> str:
    return " ".join(_num(v) for v in values)


def limits_si(robot: Robot) -> dict[str, dict[str, float]]:
    """Each joint's position, speed and effort limits in SI units (rad, m, rad/s, m/s, N m, N):
    ``{"j1": {"lower", "upper", "velocity", "effort"}, ...}``."""
    effort = robot.joint_effort or (0.0,) * 4
    return {j: {"lower": robot.joint_min[i] * TO_SI[i], "upper": robot.joint_max[i] * TO_SI[i],
                "velocity": robot.joint_speed[i] * TO_SI[i], "effort": float(effort[i])}
            for i, j in enumerate(JOINTS)}


def _inertial(mass: float, com_x: float, izz: float) -> str:
    i = _num(izz)
    return (f'    <inertial>\n      <origin xyz="{_xyz(com_x, 0, 0)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_num(mass)}"/>\n'
            f'      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>\n'
            f'    </inertial>\n')


def _visual(shape: str, xyz: tuple[float, float, float], colour: str) -> str:
    xyz = tuple(round(v, 9) for v in xyz)      # schematic: no rounding noise in the text
    return (f'    <visual>\n      <origin xyz="{_xyz(*xyz)}" rpy="0 0 0"/>\n'
            f'      <geometry>{shape}</geometry>\n      <material name="{colour}"/>\n'
            f'    </visual>\n')


def _link(name: str, body: str = "") -> str:
    return f'  <link name="{name}">\n{body}  </link>\n' if body else f'  <link name="{name}"/>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0), yaw: float = 0.0,
           limit: dict | None = None) -> str:
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="{_xyz(*xyz)}" rpy="{_xyz(0, 0, yaw)}"/>\n')
    if limit is not None:
        text += ('    <axis xyz="0 0 1"/>\n    <limit '
                 + " ".join(f'{k}="{_num(v)}"' for k, v in limit.items()) + '/>\n')
    return text + "  </joint>\n"


def urdf_text(robot: Robot, dynamics=None, tool: tuple[float, ...] | None = None,
              source: str = "") -> str:
    """The URDF of ``robot``; with ``dynamics`` (:class:`scaractl.physics.dynamics.Dynamics`, the
    robot file's ``[dynamics]``) its inertial data, with ``tool`` (x, y, z [mm],
    phi [deg]) a ``tcp`` frame fixed to the flange. ``source``: named in the header comment."""
    l1, l2, z0, stroke = robot.l1 * 1e-3, robot.l2 * 1e-3, robot.z_offset * 1e-3, robot.z_stroke * 1e-3
    top = z0 + 2 * stroke + 0.03        # the links' visuals: above the quill's highest top
    limits = limits_si(robot)
    inertial = dict.fromkeys(LINKS, "")
    payload = ""
    if dynamics is not None:
        d = dynamics
        inertial["l1"] = _inertial(d.link_mass[0], d.link_com[0] * 1e-3, d.link_inertia[0])
        inertial["l2"] = _inertial(d.link_mass[1], d.link_com[1] * 1e-3, d.link_inertia[1])
        inertial["quill"] = _inertial(d.quill_mass, 0.0, d.quill_inertia)
        inertial["flange"] = _inertial(d.tool_mass, 0.0, d.tool_inertia)
        if d.payload > 0:
            payload = (_link("payload", _inertial(d.payload, 0.0, max(d.payload_inertia, 1e-9)))
                       + _joint("flange-payload", "fixed", "flange", "payload"))
    visual = {
        "l1": _visual(f'<box size="{_xyz(l1, 0.06, 0.04)}"/>', (l1 / 2, 0, top), "arm"),
        "l2": _visual(f'<box size="{_xyz(l2, 0.05, 0.04)}"/>', (l2 / 2, 0, top - 0.04), "arm"),
        "quill": _visual(f'<cylinder radius="0.01" length="{_num(stroke)}"/>',
                         (0, 0, stroke / 2), "steel"),
        "flange": _visual('<cylinder radius="0.02" length="0.01"/>', (0, 0, -0.005), "tool"),
    }
    base = _visual(f'<cylinder radius="0.06" length="{_num(top + 0.02 - z0)}"/>',
                   (0, 0, (top + 0.02 + z0) / 2 - 0.02), "base")
    origins = {"j1": (0.0, 0.0, 0.0), "j2": (l1, 0.0, 0.0), "j3": (l2, 0.0, z0), "j4": (0.0, 0.0, 0.0)}
    parents = (BASE, *LINKS[:3])
    title = f" from {source}" if source else ""
    parts = [f'<?xml version="1.0"?>\n<!-- {robot.name}: written by scaractl urdf{title}. '
             'SI units: m, rad, kg, kg m^2; velocity limits m/s, rad/s; effort N, N m. -->\n'
             f'<robot name={quoteattr(robot.name)}>\n',
             '  <material name="base"><color rgba="0.3 0.3 0.35 1"/></material>\n'
             '  <material name="arm"><color rgba="0.85 0.45 0.1 1"/></material>\n'
             '  <material name="steel"><color rgba="0.75 0.75 0.8 1"/></material>\n'
             '  <material name="tool"><color rgba="0.2 0.5 0.9 1"/></material>\n',
             _link(BASE, base)]
    for i, j in enumerate(JOINTS):
        parts.append(_joint(j, JOINT_TYPES[i], parents[i], LINKS[i], origins[j], limit=limits[j]))
        parts.append(_link(LINKS[i], inertial[LINKS[i]] + visual[LINKS[i]]))
    parts.append(payload)
    if tool is not None:
        tx, ty, tz, tphi = tool
        parts.append(_joint("flange-tcp", "fixed", "flange", TCP, (tx * 1e-3, ty * 1e-3, tz * 1e-3),
                            math.radians(tphi)))
        parts.append(_link(TCP))
    parts.append("</robot>\n")
    return "".join(parts)


def parse_tool(text: str | None, robot: Robot) -> tuple[float, float, float, float] | None:
    """``--tool``: four numbers ``x,y,z,phi`` [mm, mm, mm, deg], or a tool number of the robot
    file's ``[tools]`` (0: the flange); None without the option."""
    from scaractl.errors import ScaraError

    if text is None:
        return None
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) == 1 and values[0].is_integer():
        tool = robot.tool(int(values[0]))
        if tool is None:
            known = ", ".join(str(n) for n, _ in robot.tools) or "none"
            raise ScaraError(f"--tool {text}: the robot file has no tool {int(values[0])} "
                             f"(its [tools]: {known}; or give x,y,z,phi in mm, mm, mm, deg)")
        return tool
    if len(values) != 4 or not all(math.isfinite(v) and abs(v) <= 1e6 for v in values):
        raise ScaraError(f"--tool {text!r}: expected x,y,z,phi (mm, mm, mm, deg: four finite "
                         "numbers of magnitude up to 1e6) or a tool number of the robot file")
    return tuple(values)
