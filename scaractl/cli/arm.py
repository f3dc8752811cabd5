"""The arm the command line loads: a robot file, or the built-in arm."""


def load_arm(path):
    """The robot file ``path`` (None: the built-in arm), its shapers without a frequency tuned
    by its [dynamics] model (imported only when a program needs it)."""
    from dataclasses import replace

    from scaractl.kinematics.robot import load_robot

    return replace(load_robot(path), mode_finder=file_mode)


def file_mode(robot, joints):
    """The robot file's ringing mode at ``joints`` (:func:`scaractl.physics.shaping.file_mode`,
    imported on the first call). A function of this module, not of ``__main__``: a robot that
    carries it can be pickled to the online planning worker under ``python -m
    scaractl.cli.main``."""
    from scaractl.physics.shaping import file_mode as found

    return found(robot, joints)
