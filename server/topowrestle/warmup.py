"""Compile (or load from numba's cache) every hot-path kernel ahead of use: ``make setup``, the Docker
build and a starting server run it, so no match or editor frame pays the compile.

Kept apart from :mod:`topowrestle.kernels` (the switch and the cache directory, which the core's kernel
modules import) because it imports the core itself: the two together would be an import circle.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from topowrestle.kernels import cache_dir, compiled, use


def warm() -> dict[str, float]:
    """Compile (or load from the cache) every kernel by calling it once on real data.

    Returns seconds per kernel group. Runs the compiled path whatever the switch says."""
    import numpy as np

    from topowrestle.body import load_skeleton
    from topowrestle.control.context import BodyState, PairState, StepContext
    from topowrestle.control.geometry import segment_distance_rows
    from topowrestle.topology import desired_writhe_matrix, topology_coordinates, writhe_matrix

    timings: dict[str, float] = {}

    def timed(name: str, fn: Callable[[], object]) -> None:
        t0 = time.perf_counter()
        fn()
        timings[name] = time.perf_counter() - t0

    with use("numba"):
        t_import = time.perf_counter()
        import numba  # noqa: F401 — the import's own cost is reported

        timings["import numba"] = time.perf_counter() - t_import
        skeleton = load_skeleton()
        q0 = skeleton.neutral()
        q1 = skeleton.placed(0.5, 0.0, np.pi)
        bodies: list[BodyState] = []

        def fk() -> None:
            skeleton.segment_jacobian(skeleton.pose(np.stack([q0, q1])))
            bodies.extend(BodyState.of(skeleton, q) for q in (q0, q1))
            for body in bodies:
                body.com, body.com_jacobian  # noqa: B018 — cached properties: compiled on first use

        timed("forward kinematics + segment Jacobian", fk)
        a, b = bodies
        timed("writhe matrix + gradient", lambda: (PairState.of(a, b), writhe_matrix(a.segments, b.segments)))
        pair = PairState.of(a, b)
        ctx = StepContext.of(skeleton, pair, 0, 1 / 60)

        def capsules() -> None:
            near = ctx.near_pairs
            ctx.clearance_jacobian(near)
            StepContext.of(skeleton, pair, 1, 1 / 60).clearance_jacobian(near)
            segment_distance_rows(a.segments[:, 0], a.segments[:, 1], b.segments[:, 0], b.segments[:, 1])

        timed("capsule distances", capsules)
        timed("T_d and topology coordinates",
              lambda: (desired_writhe_matrix(4, 5, 1.0, (0.1, 0.0), 0.3), topology_coordinates(pair.T[:4, :5])))

        def row_builders() -> None:  # the tasks' and limits' kernels, through the objects that call them
            from topowrestle.control.limits import (
                CapsuleClearance,
                Compliance,
                Floor,
                SelfClearance,
                StepBound,
                SupportLimit,
                WritheBound,
            )
            from topowrestle.control.tasks import Tangle, WritheTask
            from topowrestle.topology import TopologyCoordinates

            compliance = Compliance.of(skeleton)
            step = StepBound().vector(skeleton.dof)
            tangle = Tangle("right_arm", "neck_head", 0.4, (0.0, 0.0), 0.0)
            for side in (0, 1):
                c = StepContext.of(skeleton, pair, side, 1 / 60)
                WritheTask(tangle, TopologyCoordinates(0.4, (0.0, 0.0), 0.0)).rows(c)
                for limit in (WritheBound(), WritheBound(compliance=compliance), CapsuleClearance(), SelfClearance(),
                              Floor(), SupportLimit(a.segments[[0, 1]])):
                    limit.rows(c, step)

        timed("task and limit rows", row_builders)

        def assembly() -> None:  # the step's QP assembly, through build_problem
            from topowrestle.control.limits import JointLimits, StepBound
            from topowrestle.control.step import build_problem
            from topowrestle.control.tasks import PostureTask

            build_problem(ctx, [PostureTask(q0)], [StepBound(), JointLimits()], 0.02)

        timed("QP assembly", assembly)
    return timings


def preload() -> float:
    """Load every kernel from the cache (compiling what is missing) before a server listens, so that
    a server that answers /healthz is warm: its first match or editor frame does not stall for the
    ~1 s of loading. Returns the seconds it took; does nothing (0.0) on the reference path."""
    if not compiled():
        return 0.0
    started = time.perf_counter()
    warm()
    return time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    """``python -m topowrestle.warmup``: compile every kernel into the cache, print the times."""
    args = sys.argv[1:] if argv is None else argv
    if args not in ([], ["warm"]):
        print("usage: python -m topowrestle.warmup", file=sys.stderr)
        return 2
    started = time.perf_counter()
    timings = warm()
    for name, seconds in timings.items():
        print(f"  {name}: {seconds:.2f} s")
    print(f"kernels ready in {time.perf_counter() - started:.2f} s (cache: {cache_dir()})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
