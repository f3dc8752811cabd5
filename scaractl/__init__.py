"""scaractl: robot programs to the joint streams of a SCARA arm.

Data flows one way: text -> AST (:mod:`scaractl.lang`) -> moves -> path segments
(:mod:`scaractl.geometry`) + speed plan (:mod:`scaractl.motion.profiles`) -> sampled stream
(:mod:`scaractl.motion.sampler`) -> exports, analysis, viewer.
"""

__version__ = "0.1.0"
