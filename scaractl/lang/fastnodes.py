"""The AST nodes of a plain line (:mod:`scaractl.lang.plain`), and the point, pose and move
of a plain motion (:mod:`scaractl.lang.expand`, :mod:`scaractl.lang.semantics`), made
without their constructors.

A frozen dataclass's ``__init__`` is a Python call that sets each field through
``object.__setattr__``: some 0.6 us a node, and a plain move line makes a dozen. Here a node
is made as an instance of its class's *twin*: a plain class with the same slots (so the same
layout), whose fields are set as ordinary attributes; the object is then given the node's
class (``__class__`` assignment, which Python allows between classes of one layout). The
result is the object the constructor makes (its class, its fields, as small), in half the
time; tests/test_lang_plain.py compares these nodes with the grammar's.

Should a class change (its fields, a ``__post_init__``, no longer slotted), its own
constructor is used (a Motion is made with keywords: a field added with a default takes its
default).
"""

from __future__ import annotations

import dataclasses

from scaractl.errors import Span
from scaractl.lang import ast
from scaractl.lang.moves import Move, Pose
from scaractl.lang.values import Point

_new = object.__new__


def twin(cls, names: tuple[str, ...]):
    """A class of ``cls``'s layout whose instances may become ``cls``'s, or ``None`` when
    ``cls`` is not a slotted dataclass of the fields ``names`` (in order) without a
    ``__post_init__``."""
    if not (dataclasses.is_dataclass(cls) and getattr(cls, "__slots__", None) == names
            and tuple(f.name for f in dataclasses.fields(cls)) == names
            and not hasattr(cls, "__post_init__")):
        return None
    made = type(f"_{cls.__name__}Twin", (), {"__slots__": names})
    try:
        _new(made).__class__ = cls
    except TypeError:   # pragma: no cover - the same slots are the same layout
        return None
    return made


_SPAN = twin(Span, ("line", "column", "end_line", "end_column", "source"))
_QUANTITY = twin(ast.Quantity, ("value", "unit", "text", "span"))
_CARTESIAN = twin(ast.CartesianLiteral, ("values", "span"))
_JOINTS = twin(ast.JointLiteral, ("values", "span"))
_OPTION = twin(ast.Option, ("name", "value", "span"))
_SETTING = twin(ast.Setting, ("name", "value", "span", "at"))
_MOTION = twin(ast.Motion, ("kind", "targets", "options", "span", "duration", "triggers"))
_MOVE = twin(Move, ("kind", "targets", "feed", "feed_is_modal", "joint_speed", "accel", "decel",
                    "jerk", "zone", "profile", "hand", "cycle", "span", "duration", "context",
                    "triggers", "wait_input", "tool", "limz", "arch", "shaper"))
_MOVE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Move)}
_POINT_VALUE = twin(Point, ("frame", "values"))
_POSE = twin(Pose, ("frame", "values", "span", "name"))


def _span(line, column, end_line, end_column, source):
    node = _new(_SPAN)
    node.line, node.column, node.end_line, node.end_column, node.source = (
        line, column, end_line, end_column, source)
    node.__class__ = Span
    return node


def _quantity(value, unit, text, span):
    node = _new(_QUANTITY)
    node.value, node.unit, node.text, node.span = value, unit, text, span
    node.__class__ = ast.Quantity
    return node


def _quantity_at(value, unit, text, line, column, end_column, source):
    node = _new(_SPAN)
    node.line, node.column, node.end_line, node.end_column, node.source = (
        line, column, line, end_column, source)
    node.__class__ = Span
    span, node = node, _new(_QUANTITY)
    node.value, node.unit, node.text, node.span = value, unit, text, span
    node.__class__ = ast.Quantity
    return node


def _quantity_at_by_constructor(value, unit, text, line, column, end_column, source):
    return quantity(value, unit, text, span(line, column, line, end_column, source))


def _point(cls, made):
    def point(values, span):
        node = _new(made)
        node.values, node.span = values, span
        node.__class__ = cls
        return node
    return point


def _option(name, value, span):
    node = _new(_OPTION)
    node.name, node.value, node.span = name, value, span
    node.__class__ = ast.Option
    return node


def _setting(name, value, span):
    node = _new(_SETTING)
    node.name, node.value, node.span, node.at = name, value, span, None
    node.__class__ = ast.Setting
    return node


def _motion(kind, targets, options, span):
    node = _new(_MOTION)
    node.kind, node.targets, node.options, node.span, node.duration, node.triggers = (
        kind, targets, options, span, None, ())
    node.__class__ = ast.Motion
    return node


def _value_point(frame, values):
    node = _new(_POINT_VALUE)
    node.frame, node.values = frame, values
    node.__class__ = Point
    return node


def _pose(frame, values, span, name):
    node = _new(_POSE)
    node.frame, node.values, node.span, node.name = frame, values, span, name
    node.__class__ = Pose
    return node


def _move(kind, targets, feed, feed_is_modal, joint_speed, accel, decel, jerk, zone, profile,
          hand, cycle, span, context, tool, shaper=None, _defaults=_MOVE_DEFAULTS):
    node = _new(_MOVE)
    node.kind, node.targets, node.feed, node.feed_is_modal = kind, targets, feed, feed_is_modal
    node.joint_speed, node.accel, node.decel, node.jerk = joint_speed, accel, decel, jerk
    node.zone, node.profile, node.hand, node.cycle, node.span = zone, profile, hand, cycle, span
    node.context, node.tool, node.shaper = context, tool, shaper
    node.duration, node.triggers, node.wait_input = (
        _defaults["duration"], _defaults["triggers"], _defaults["wait_input"])
    node.limz, node.arch = _defaults["limz"], _defaults["arch"]
    node.__class__ = Move
    return node


def _move_by_constructor(kind, targets, feed, feed_is_modal, joint_speed, accel, decel, jerk,
                         zone, profile, hand, cycle, span, context, tool, shaper=None):
    return Move(kind, targets, feed, feed_is_modal, joint_speed, accel, decel, jerk, zone,
                profile, hand, cycle, span, context=context, tool=tool, shaper=shaper)


def _motion_by_constructor(kind, targets, options, span):
    return ast.Motion(kind=kind, targets=targets, options=options, span=span)


def _setting_by_constructor(name, value, span):
    return ast.Setting(name=name, value=value, span=span)


#: The makers: ``span(line, column, end_line, end_column, source)``,
#: ``quantity(value, unit, text, span)``, ``cartesian(values, span)``, ``joints(values,
#: span)``, ``option(name, value, span)``, ``setting(name, value, span)``, ``motion(kind,
#: targets, options, span)``; ``quantity_at(value, unit, text, line, column, end_column,
#: source)``: a Quantity and its span, on one line; ``move(kind, targets, feed, feed_is_modal,
#: joint_speed, accel, decel, jerk, zone, profile, hand, cycle, span, context, tool[, shaper])``: a Move,
#: its other fields their defaults; ``value_point(frame, values)``: a
#: :class:`~scaractl.lang.values.Point`; ``pose(frame, values, span, name)``.
span = _span if _SPAN else Span
quantity = _quantity if _QUANTITY else ast.Quantity
cartesian = _point(ast.CartesianLiteral, _CARTESIAN) if _CARTESIAN else ast.CartesianLiteral
joints = _point(ast.JointLiteral, _JOINTS) if _JOINTS else ast.JointLiteral
option = _option if _OPTION else ast.Option
setting = _setting if _SETTING else _setting_by_constructor
motion = _motion if _MOTION else _motion_by_constructor
quantity_at = _quantity_at if _SPAN and _QUANTITY else _quantity_at_by_constructor
move = _move if _MOVE else _move_by_constructor
value_point = _value_point if _POINT_VALUE else Point
pose = _pose if _POSE else Pose
