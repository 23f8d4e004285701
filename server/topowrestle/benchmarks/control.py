"""The full tick (attacker QP + defender QP, all writhe work included, 2 × 42 DOF): compiled kernels
and the numpy reference side by side in one run, two scenarios, per-stage breakdown, per QP backend.

Side by side means interleaved: one Duel per implementation, stepped alternately tick by tick, so
a noisy neighbour on a shared machine slows both alike and the speed-up ratio stays meaningful.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from topowrestle import kernels
from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import Skeleton, load_skeleton
from topowrestle.control.context import BodyState, PairState, StepContext, chain_rule
from topowrestle.control.duel import Duel
from topowrestle.control.limits import Limit, StepBound, SupportLimit
from topowrestle.control.moves import Move, load_moves
from topowrestle.control.qp import DEFAULT_SOLVER, SOLVERS, make_solver
from topowrestle.control.simulate import start_configurations
from topowrestle.control.step import build_problem
from topowrestle.control.tasks import Task
from topowrestle.topology import desired_writhe_matrix, writhe_matrix_and_gradient

#: The paper's figure (§5): 30 frames/s for two characters on a Pentium IV 3.2 GHz with CPLEX 9.1.
PAPER_FRAME_MS = 1000.0 / 30.0
#: Issue 17's targets for the full tick (compiled path).
TARGET_MEDIAN_MS, TARGET_P99_MS, TARGET_SPEEDUP = 0.6, 1.5, 4.0


def _choke(skeleton: Skeleton, move: Move, solver: str) -> Callable[[], Duel]:
    def make() -> Duel:
        duel = Duel(skeleton, *start_configurations(skeleton, move), solver=solver)
        duel.set_roles(0, move)
        return duel

    return make


def _dragging(skeleton: Skeleton, move: Move, solver: str) -> tuple[Callable[[], Duel], Callable[[Duel], None]]:
    """Free play with both players dragging: each pulls its right hand around a circle in front of the
    other's chest (bodies in reach of each other, so clearance and writhe rows are live)."""
    hand = skeleton.end_effectors["right_hand"]

    def make() -> Duel:
        duel = Duel(skeleton, *start_configurations(skeleton, move), solver=solver)
        duel.set_roles(0, None)
        return duel

    def steer(duel: Duel) -> None:
        phase = duel.tick_count * duel.dt * 2.0
        for wrestler in (0, 1):
            other = duel.body(1 - wrestler).segments
            chest = other[skeleton.segment_index["chest"]].mean(axis=0)
            target = chest + np.array([0.25 * math.cos(phase + wrestler), 0.25 * math.sin(phase + wrestler), 0.05])
            duel.set_drag(wrestler, 0, hand, 1.0, target)

    return make, steer


def side_by_side(make: Callable[[], Duel], ticks: int, steer: Callable[[Duel], None] | None = None,
                 warmup: int = 5) -> dict[str, np.ndarray]:
    """Tick times (ms) of the same scenario under each backend, interleaved tick by tick: wall clock
    under the backend's name, the thread's CPU time under ``name + " cpu"`` (on a shared machine the
    wall clock also counts the time the other tenants hold the core; the CPU time is the tick's own)."""
    duels = {}
    for name in kernels.BACKENDS:
        with kernels.use(name):
            duels[name] = make()
    samples = {key: np.empty(ticks) for name in kernels.BACKENDS for key in (name, name + " cpu")}
    for k in range(-warmup, ticks):
        for name, duel in duels.items():
            with kernels.use(name):
                if steer is not None:
                    steer(duel)
                t0, c0 = time.perf_counter(), time.thread_time()
                duel.tick()
                elapsed, cpu = time.perf_counter() - t0, time.thread_time() - c0
            if k >= 0:
                samples[name][k] = elapsed * 1e3
                samples[name + " cpu"][k] = cpu * 1e3
    return samples


def _best(fn: Callable[[], object], repeats: int) -> float:
    """Median of ``repeats`` calls in µs (one warm-up call first)."""
    return time_calls(fn, repeats, warmup=1)[0] * 1e3


def stage_breakdown(skeleton: Skeleton, move: Move, repeats: int) -> dict[str, dict[str, float]]:
    """µs per stage of one wrestler's step, per backend, on states sampled from the rear choke (the
    attacker's steps and the yielding defender's alike).

    One step runs each stage once (FK and Jacobian and GLI once more per halving of the step); a tick
    is two steps."""
    duel = _choke(skeleton, move, DEFAULT_SOLVER)()
    states = []
    for k in range(240):
        duel.tick()
        if k % 40 == 39:  # both steps: the attacker's (tangles, grips) and the yielding defender's
            for side, wrestler in ((0, duel.attacker), (1, duel.defender)):
                limits = [*duel.limits, SupportLimit(duel.wrestlers[wrestler].foot_anchors)]
                if side == 0:
                    limits.append(duel._upright())
                states.append((duel.pair, side, duel._tasks(wrestler), limits))
    dt = duel.dt
    step = StepBound().vector(skeleton.dof)
    result: dict[str, dict[str, float]] = {}
    for name in kernels.BACKENDS:
        with kernels.use(name):
            rows: dict[str, list[float]] = {}
            for pair, side, tasks, limits in states:
                q = pair.body(side).q
                pose = skeleton.pose(q)
                ctx = StepContext.of(skeleton, pair, side, dt)
                # cached, so the assembly below excludes the capsule passes (timed on their own)
                ctx.near_pairs  # noqa: B018
                ctx.self_pairs  # noqa: B018
                problem = build_problem(ctx, tasks, limits, 0.02)
                solver = make_solver(DEFAULT_SOLVER)

                def fresh_near(pair: PairState = pair, side: int = side, ctx: StepContext = ctx) -> object:
                    c = StepContext(skeleton, pair, side, dt, ctx.dT_dq)
                    return c.clearance_jacobian(c.near_pairs)

                def fresh_self(pair: PairState = pair, side: int = side, ctx: StepContext = ctx) -> object:
                    c = StepContext(skeleton, pair, side, dt, ctx.dT_dq)
                    return c.clearance_jacobian(c.self_pairs, own=True)

                td_shapes = [skeleton.chain_pair_index(t.attacker_chain, t.defender_chain)[1] for t in move.tangles]
                stages: dict[str, Callable[[], object]] = {
                    "FK": partial(skeleton.pose, q),
                    "segment Jacobian": partial(skeleton.segment_jacobian, pose),
                    "GLI + gradient (400 pairs)": partial(writhe_matrix_and_gradient, pair.attacker.segments,
                                                          pair.defender.segments),
                    "chain rule ∂T/∂q": partial(chain_rule, pair.gradient, pair.body(side).jacobian, side),
                    "capsules (near pairs + clearance Jacobian)": fresh_near,
                    "self pairs (+ two-sided Jacobian)": fresh_self,
                    "T_d (per tracked tangle)": partial(_desired_all, td_shapes),
                    "task rows (every task's rows)": partial(_task_rows, ctx, tasks),
                    "limit rows (every limit's rows and box)": partial(_limit_rows, ctx, limits, step),
                    "assembly (tasks, limits, stacking; T_d in it)": partial(build_problem, ctx, tasks, limits, 0.02),
                    "solve (DAQP)": partial(solver.solve, problem),
                    "body state (FK + Jacobian + object)": partial(BodyState.of, skeleton, q),
                }
                for stage, fn in stages.items():
                    rows.setdefault(stage, []).append(_best(fn, repeats))
            result[name] = {stage: float(np.median(v)) for stage, v in rows.items()}
    return result


def _task_rows(ctx: StepContext, tasks: list[Task]) -> list[object]:
    ctx.__dict__.pop("_memo", None)  # what a step computes once (``StepContext.memo``) counts every time
    return [task.rows(ctx) for task in tasks]


def _limit_rows(ctx: StepContext, limits: list[Limit], step: np.ndarray) -> list[object]:
    return [(limit.rows(ctx, step), limit.box(ctx)) for limit in limits]


def _desired_all(shapes: list[tuple[int, int]]) -> list[np.ndarray]:
    """T_d of every tracked tangle's block shape (the per-tick T_d stage of the breakdown)."""
    return [desired_writhe_matrix(n1, n2, 1.0, (0.1, -0.1), 0.2) for n1, n2 in shapes]


def _summary(label: str, samples: dict[str, np.ndarray]) -> tuple[str, float, float, float]:
    fast, ref = samples["numba"], samples["numpy"]
    med, p99 = float(np.median(fast)), float(np.percentile(fast, 99))
    ref_med, ref_p99 = float(np.median(ref)), float(np.percentile(ref, 99))
    ratio = ref_med / med
    cpu, ref_cpu = float(np.median(samples["numba cpu"])), float(np.median(samples["numpy cpu"]))
    print(f"  {label}: compiled median {med:.3f} ms, p99 {p99:.3f} ms | reference median {ref_med:.3f} ms, "
          f"p99 {ref_p99:.3f} ms | speed-up {ratio:.1f}× | {PAPER_FRAME_MS / med:.0f}× faster than the paper's "
          f"33 ms per frame")
    print(f"    CPU time per tick (the thread's own): compiled median {cpu:.3f} ms, p99 "
          f"{float(np.percentile(samples['numba cpu'], 99)):.3f} ms | reference median {ref_cpu:.3f} ms | "
          f"speed-up {ref_cpu / cpu:.1f}×")
    return label, med, p99, ratio


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    move = load_moves(skeleton)["rear_choke"]
    ticks = 150 if quick else 900
    rows = []
    print(f"  kernels: TOPOWRESTLE_KERNELS={kernels.backend()} (both run below, interleaved tick by tick)")
    make_drag, steer = _dragging(skeleton, move, DEFAULT_SOLVER)
    for label, make, steer_fn in (("rear choke closing and holding", _choke(skeleton, move, DEFAULT_SOLVER), None),
                                  ("both players dragging in free play", make_drag, steer)):
        samples = side_by_side(make, ticks, steer_fn)
        label, med, p99, ratio = _summary(label, samples)
        ref = samples["numpy"]
        rows.append(Row(f"full tick, {label}, compiled", med, p99,
                        f"{ratio:.1f}× the reference; targets ≤ {TARGET_MEDIAN_MS} / ≤ {TARGET_P99_MS} ms, "
                        f"≥ {TARGET_SPEEDUP:.0f}×"))
        rows.append(Row(f"full tick, {label}, numpy reference", float(np.median(ref)), float(np.percentile(ref, 99))))
        for name, what in (("numba", "compiled"), ("numpy", "numpy reference")):
            cpu = samples[name + " cpu"]
            rows.append(Row(f"full tick CPU time, {label}, {what}", float(np.median(cpu)),
                            float(np.percentile(cpu, 99))))

    print("  per-stage cost of one step (µs, median over sampled rear-choke states; a tick is two steps):")
    breakdown = stage_breakdown(skeleton, move, 30 if quick else 200)
    print(f"    {'stage':48s} {'compiled':>9s} {'numpy':>9s} {'ratio':>6s}")
    for stage, us in breakdown["numba"].items():
        ref_us = breakdown["numpy"][stage]
        print(f"    {stage:48s} {us:9.1f} {ref_us:9.1f} {ref_us / us:6.1f}")

    # Every QP backend stays supported: the choke tick per backend, compiled kernels.
    for name in sorted(SOLVERS, key=lambda n: n != DEFAULT_SOLVER):
        with kernels.use("numba"):
            duel = _choke(skeleton, move, name)()
            for _ in range(5):
                duel.tick()
            times, cpu = np.empty(ticks), np.empty(ticks)
            for k in range(ticks):
                t0, c0 = time.perf_counter(), time.thread_time()
                duel.tick()
                times[k], cpu[k] = (time.perf_counter() - t0) * 1e3, (time.thread_time() - c0) * 1e3
        med, p99 = float(np.median(times)), float(np.percentile(times, 99))
        default = " (default)" if name == DEFAULT_SOLVER else ""
        print(f"  {name:5s}{default} full tick (rear choke, compiled kernels): median {med:.2f} ms, p99 {p99:.2f} ms "
              f"(CPU time median {float(np.median(cpu)):.2f} ms)")
        rows.append(Row(f"full tick, rear choke, {name}{default}, compiled", med, p99))
    return rows
