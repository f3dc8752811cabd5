"""The jerk-limited time-optimal duration along the paths of ``scaractl bench --toppra``.

TOPP-RA (``scaractl/bench/topp.py``) has no jerk limit; this maintainer tool finds the fastest
motion along the same paths that keeps every joint's speed, acceleration and jerk within the
robot's limits: the bound for the S-curve and the quintic (``docs/performance.md``).

Method. Direct transcription in time: the path jerk is constant on each of N intervals, (s, v, a)
step exactly between them; one phase of its own duration per path piece (its share of N from the
S-curve plan's junction times or the previous solve's, at least MIN_INTERVALS), s pinned at the
junctions, at rest at both ends. The joints' derivatives by path length q', q'', q''' come from
a quintic spline of each piece's inverse kinematics every SPACING mm; joint speed q' v,
acceleration q' a + q'' v^2 and jerk q' j + 3 q'' v a + q''' v^3 are bounded at 5 points of
every interval. Ipopt (casadi.Opti) minimizes the duration, warm-started from our S-curve plan
at the first N, then from the previous N's solution. Where that does not converge (Ipopt's path
from a warm start turns on rounding; its "acceptable" points can miss the dynamics by 1e-7 of the
length, a step the check sees as jerk) it is solved again from where it stopped (an acceptable
point), then from the plan, and the best kept; the summary takes the converged solves only.

Result. Each solution is a jerk-limited motion along the path: its duration is an upper bound
that converges to the jerk-limited optimum from above as N grows, up to the small overshoot
between the check points (0.5-2 % of jerk at N = 640); 2 T(N) - T(N_prev) (the grid's last
two converged) extrapolates it. The check resamples each motion at 0.5 ms and gives the peak
joint speed, acceleration and jerk (exact inverse kinematics, finite differences) over the limits.

Cost (two cores). A solve takes 2-10 s at N = 80, 4-15 s at 160, 5-50 s at 320, 20-120 s at 640;
a warm start that does not converge costs up to 2 min more before the solve that does. The
default (six paths at N = 80, 160, 320) takes about 8 min, 4.5 of them the square's; TOPP-RA
and the check a few seconds a path. CasADi is no dependency of scaractl (``pip install
casadi``). Run::

    python tools/jerk_optimum.py                          # every path, N = 80, 160, 320
    python tools/jerk_optimum.py line square --grid 80,160,320,640 --json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import make_interp_spline

from scaractl.bench.optimum import TOPPRA_PATHS, toppra_program_text
from scaractl.bench.topp import _joints, joint_paths, toppra_result
from scaractl.lang import compile_program
from scaractl.motion.planned import build

SPACING = 0.05                          # of each piece's inverse kinematics samples [mm]
CHECKS = (0.0, 0.25, 0.5, 0.75, 1.0)    # where the limits are bounded (shares of an interval)
MIN_INTERVALS = 4                       # of a phase (path piece)
CHECK_DT = 5e-4                         # sampling time of the check [s]
GRID = (80, 160, 320)
CONVERGED = "Solve_Succeeded"           # Ipopt's status of a solve that counts
IPOPT = {"print_level": 0, "max_iter": 3000, "tol": 1e-9, "acceptable_tol": 1e-6,
         "mu_strategy": "adaptive", "sb": "yes"}


@dataclass(frozen=True)
class Path:
    """A path's S-curve plan, its pieces' offsets (pieces + 1,) [mm], each piece's quintic spline
    of the joints by piece-local length [mm], and the joints that move (the others are free)."""

    traj: object
    offsets: np.ndarray
    splines: list
    moving: list


@dataclass(frozen=True)
class Solution:
    """A solve, scaled (length / L, time / T0: the S-curve's): the phases' durations, their
    intervals, (S, V, A) at the nodes and the jerk U on the intervals; Ipopt's report."""

    phases: np.ndarray
    counts: np.ndarray
    nodes: tuple
    ipopt: dict         # status, iterations, solve_s [s]

    def state(self, t: np.ndarray):
        """Scaled s, v, a at scaled times ``t``."""
        h = np.repeat(self.phases / self.counts, self.counts)
        at = np.concatenate([[0.0], np.cumsum(h)])
        k = np.clip(np.searchsorted(at, t, side="right") - 1, 0, len(h) - 1)
        tau, (S, V, A, U) = t - at[k], (x[k] for x in self.nodes)
        return (S + tau * V + tau**2 / 2 * A + tau**3 / 6 * U, V + tau * A + tau**2 / 2 * U,
                A + tau * U)


def load(name: str) -> Path:
    """The S-curve plan of the comparison path ``name`` and its joint splines."""
    traj = build(compile_program(toppra_program_text(name), path=f"<{name}>"), profile="scurve")
    if len(joint_paths(traj)) != 1:
        sys.exit(f"jerk_optimum: the {name} path has exact stops, which this tool does not handle")
    samples = [np.linspace(0.0, p.length, max(11, math.ceil(p.length / SPACING) + 1))
               for p in traj.pieces]
    qs = [_joints(traj.robot, p, s) for p, s in zip(traj.pieces, samples)]
    moving = [int(j) for j in np.flatnonzero(np.ptp(np.concatenate(qs), axis=0) > 1e-9)]
    return Path(traj, np.concatenate([[0.0], np.cumsum([p.length for p in traj.pieces])]),
                [make_interp_spline(s, q, k=5) for s, q in zip(samples, qs)], moving)


def plan_state(path: Path, t: np.ndarray):
    """Path length [mm], speed [mm/s], acceleration [mm/s^2] of the S-curve plan at ``t`` [s]."""
    p = path.traj.plan.profile
    return path.offsets[p.section[p.piece(t)]] + p(t, 0), p(t, 1), p(t, 2)


def _bspline(ca, name: str, spline, joint: int):
    """One joint of a SciPy B-spline as a CasADi function called ``name``."""
    t, c, k = spline.t, spline.c, spline.k
    return ca.Function.bspline(name, [list(t)], list(c[:len(t) - k - 1, joint]), [k], 1, {})


def solve(path: Path, n: int, prev: Solution | None = None) -> Solution:
    """The optimum on about ``n`` intervals, warm-started from ``prev`` (None: the plan)."""
    import casadi as ca

    L, T0, robot = path.offsets[-1], path.traj.duration, path.traj.robot
    if prev is None:
        t = np.linspace(0.0, T0, 200_001)
        ends = np.interp(path.offsets, np.maximum.accumulate(plan_state(path, t)[0]), t) / T0
    else:
        ends = np.concatenate([[0.0], np.cumsum(prev.phases)])
    counts = np.maximum(MIN_INTERVALS, np.round(n * np.diff(ends) / ends[-1]).astype(int))
    starts = [int(i) for i in np.concatenate([[0], np.cumsum(counts)])]
    P, M = len(counts), starts[-1]
    opti = ca.Opti()
    Tp, S, V, A, U = (opti.variable(m) for m in (P, M + 1, M + 1, M + 1, M))
    h = ca.vertcat(*[ca.repmat(Tp[p] / counts[p], int(counts[p]), 1) for p in range(P)])
    opti.subject_to(S[1:] == S[:-1] + h * V[:-1] + h**2 / 2 * A[:-1] + h**3 / 6 * U)
    opti.subject_to(V[1:] == V[:-1] + h * A[:-1] + h**2 / 2 * U)
    opti.subject_to(A[1:] == A[:-1] + h * U)
    opti.subject_to([S[0] == 0, V[0] == 0, A[0] == 0, V[M] == 0, A[M] == 0, Tp >= 1e-4, V >= 0])
    opti.subject_to([S[starts[p]] == path.offsets[p] / L for p in range(P + 1)])
    limits = [np.asarray(x, float) for x in (robot.joint_speed, robot.joint_accel,
                                             robot.joint_jerk)]
    dq = [{j: [_bspline(ca, f"d{o}q{j}_{p}", sp.derivative(o), j) for o in (1, 2, 3)]
           for j in path.moving} for p, sp in enumerate(path.splines)]   # q', q'', q'''
    for theta in CHECKS:
        tt = theta * h
        s = S[:-1] + tt * V[:-1] + tt**2 / 2 * A[:-1] + tt**3 / 6 * U
        v, a = V[:-1] + tt * A[:-1] + tt**2 / 2 * U, A[:-1] + tt * U
        if 0 < theta < 1:
            opti.subject_to(v >= 0)
        for p in range(P):
            i, k, start = starts[p], starts[p + 1], path.offsets[p]
            sl = ca.fmin(ca.fmax(L * s[i:k] - start, 0), path.offsets[p + 1] - start).T
            vp, ap, up = (L / T0**e * x[i:k].T for e, x in ((1, v), (2, a), (3, U)))
            for j in path.moving:
                d1, d2, d3 = (f(sl) for f in dq[p][j])
                for value, limit in zip((d1 * vp, d1 * ap + d2 * vp**2,
                                         d1 * up + 3 * d2 * vp * ap + d3 * vp**3), limits):
                    opti.subject_to(opti.bounded(-1, value / limit[j], 1))
    opti.minimize(ca.sum1(Tp))
    tn = np.concatenate([np.linspace(ends[p], ends[p + 1], counts[p] + 1)[:-1]
                         for p in range(P)] + [ends[-1:]])              # the nodes' times
    if prev is None:
        s0, v0, a0 = plan_state(path, tn * T0)
        guess = (np.diff(ends), s0 / L, v0 * T0 / L, a0 * T0**2 / L)
    else:
        guess = (prev.phases, *prev.state(tn))
    for var, value in zip((Tp, S, V, A, U), (*guess, np.diff(guess[3]) / np.diff(tn))):
        opti.set_initial(var, value)
    opti.solver("ipopt", {"print_time": False}, IPOPT)
    start = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError:        # not converged: reported with its status
        sol = opti.debug
    stats = opti.stats()
    return Solution(np.atleast_1d(sol.value(Tp)), counts,
                    tuple(np.asarray(sol.value(x)) for x in (S, V, A, U)),
                    {"status": str(stats.get("return_status")), "iterations":
                     stats.get("iter_count"), "solve_s": time.perf_counter() - start})


def solve_again(path: Path, n: int, prev: Solution | None) -> Solution:
    """:func:`solve`, and where it does not converge, again: from where it stopped if that was
    an acceptable point, then from the plan; the best kept (converged, then the shortest)."""
    tries = [(solve(path, n, prev), "the plan" if prev is None else "the previous N")]
    if tries[0][0].ipopt["status"] == "Solved_To_Acceptable_Level":
        tries.append((solve(path, n, tries[0][0]), "its acceptable point"))
    if prev is not None and all(sol.ipopt["status"] != CONVERGED for sol, _ in tries):
        tries.append((solve(path, n), "the plan"))
    sol, start = min(tries, key=lambda x: (x[0].ipopt["status"] != CONVERGED, x[0].phases.sum()))
    return replace(sol, ipopt={**sol.ipopt, "start": start, "solves": len(tries)})


def check(path: Path, sol: Solution, dt: float = CHECK_DT) -> dict:
    """The peak joint speed, acceleration and jerk over their limits (worst joint) of ``sol``
    resampled every ``dt`` [s] (exact inverse kinematics, finite differences)."""
    L, T0, robot = path.offsets[-1], path.traj.duration, path.traj.robot
    s = L * sol.state(np.arange(0.0, sol.phases.sum() * T0 + dt / 2, dt) / T0)[0]
    s = np.concatenate([np.full(5, s[0]), s, np.full(5, s[-1])])     # at rest at its own ends
    piece = np.clip(np.searchsorted(path.offsets, s, side="right") - 1, 0, len(path.splines) - 1)
    q = np.empty((len(s), 4))
    for k, pc in enumerate(path.traj.pieces):
        if (here := piece == k).any():
            q[here] = _joints(robot, pc, s[here] - path.offsets[k])
    limits = (robot.joint_speed, robot.joint_accel, robot.joint_jerk)
    return {key: float((np.abs(np.diff(q[:, path.moving], order, axis=0)).max(axis=0) / dt**order
                        / np.asarray(limit)[path.moving]).max())
            for order, key, limit in zip((1, 2, 3), ("speed", "accel", "jerk"), limits)}


def report(name: str, grid) -> dict:
    """One path: TOPP-RA's and the S-curve's durations [s], the optimum [s] at each N of
    ``grid`` with its check, the extrapolation [s] and the ratios (from the converged solves, the
    finest two); JSON-ready."""
    start, path = time.perf_counter(), load(name)
    toppra, scurve = toppra_result(path.traj).duration, path.traj.duration
    rows, sol = [], None
    for n in grid:
        sol = solve_again(path, n, sol)
        rows.append({"N": n, "intervals": int(sol.counts.sum()), **sol.ipopt,
                     "duration_s": float(sol.phases.sum() * scurve),
                     "peak_over_limit": check(path, sol)})
    done = [row for row in rows if row["status"] == CONVERGED] or rows
    best = done[-1]["duration_s"]
    return {"name": name, "description": TOPPRA_PATHS[name][0], "toppra_s": toppra,
            "scurve_s": scurve, "optimum": rows, "optimum_s": best, "optimum_N": done[-1]["N"],
            "extrapolated_s": 2 * best - done[-2]["duration_s"] if len(done) > 1 else None,
            "extrapolated_from_N": [row["N"] for row in done[-2:]],
            "optimum_over_toppra": best / toppra, "scurve_over_optimum": scurve / best,
            "wall_s": time.perf_counter() - start}


def print_report(r: dict) -> None:
    print(f"{r['name']}: {r['description']}\n  TOPP-RA {r['toppra_s']:.4f} s (no jerk limit), "
          f"S-curve {r['scurve_s']:.4f} s")
    for row in r["optimum"]:
        use = row["peak_over_limit"]
        print(f"  N={row['N']:<4} optimum {row['duration_s']:.4f} s  peak / limit: speed "
              f"{use['speed']:.4f} accel {use['accel']:.4f} jerk {use['jerk']:.4f}  "
              f"({row['status']} from {row['start']}, {row['iterations']} it, "
              f"{row['solve_s']:.1f} s)")
    if r["extrapolated_s"] is not None:
        coarse, fine = r["extrapolated_from_N"]
        print(f"  extrapolated 2 T({fine}) - T({coarse}) = {r['extrapolated_s']:.4f} s")
    print(f"  optimum (N = {r['optimum_N']}) / TOPP-RA {r['optimum_over_toppra']:.3f}, S-curve / "
          f"optimum {r['scurve_over_optimum']:.3f}   ({r['wall_s']:.1f} s)", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="*", metavar="PATH",
                        help=f"paths (default: all of {', '.join(TOPPRA_PATHS)})")
    parser.add_argument("--grid", type=lambda text: tuple(int(n) for n in text.split(",")),
                        default=GRID, help="the N of the solves (default: 80,160,320)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args(argv)
    if unknown := [name for name in args.paths if name not in TOPPRA_PATHS]:
        parser.error(f"unknown path {unknown[0]!r} (paths: {', '.join(TOPPRA_PATHS)})")
    try:
        import casadi
    except ImportError:
        sys.exit("jerk_optimum: needs CasADi (not a dependency of scaractl): pip install casadi")
    paths = []
    for name in args.paths or TOPPRA_PATHS:
        paths.append(report(name, args.grid))
        if not args.json:
            print_report(paths[-1])
    if args.json:
        print(json.dumps({"casadi_version": casadi.__version__, "paths": paths}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
