"""Speed planning along a path: trapezoid, the paper's quintic zones, a jerk-limited S-curve.

A plan is a :class:`~scaractl.motion.profiles.profile.Profile`: a piecewise polynomial in time for
the path position, with exact phase boundaries in continuous time. Sampling at the
interpolation cycle happens later and never changes the plan.
"""
