"""One wrestler's step: build the QP from tasks and limits, solve it, accept the step safely.

Attacker step = eq. (10)–(14), defender step = eq. (15)–(18); the difference is only which tasks are
passed. The step never raises: a failed or infeasible solve, or one that keeps tunnelling after every
halving, leaves the wrestler where it was and says so in the report.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from topowrestle import kernels
from topowrestle.body import Skeleton
from topowrestle.control.context import BodyState, PairState, StepContext
from topowrestle.control.limits import Limit, StepBound
from topowrestle.control.qp import QProblem, QPSolver
from topowrestle.control.tasks import Task

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepSettings:
    """Numbers of the step. ``regularisation`` is W_q (eq. 10's ‖Δq‖² weight, per rad² or m²);
    ``prediction_tolerance`` the largest |T_new − (t + G x)| accepted before the step is halved;
    ``jump_limit`` the largest change of any T_ij in one step (a pass-through changes it by ~1)."""

    regularisation: float = 0.02
    prediction_tolerance: float = 0.08
    jump_limit: float = 0.25
    max_halvings: int = 4


@dataclass(frozen=True)
class StepReport:
    """What one step did: ``status`` "ok" | "reduced" (accepted after halvings) | "kept" (no move)."""

    status: str
    solver_status: str
    halvings: int
    rows: int
    prediction_error: float
    solve_seconds: float
    total_seconds: float

    @property
    def failed(self) -> bool:
        return self.status == "kept"


def assemble_qp(A: np.ndarray, w: np.ndarray, b: np.ndarray, regularisation: float, box_lo: np.ndarray,
                box_hi: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
    """The QP's arrays from the step's stacked rows (the numpy reference of the compiled
    ``_kernels.assemble_qp``): P = 2 W_q + 2 AᵀWA and q = −2 AᵀWb from the task rows A (m, dof),
    weights w (m,) and targets b (m,); the box lb, ub (dof,) the tightest of the limits' boxes
    box_lo, box_hi (k, dof); every bound widened to admit x = 0. Returns (P, q, lb, ub, lo, hi)."""
    if kernels.compiled():
        from topowrestle.control._kernels import assemble_qp as kernel

        return kernel(A, w, b, regularisation, box_lo, box_hi, lo, hi)
    dof = A.shape[1]
    # All task rows stacked, so the cost is two products whatever the number of tasks.
    WA = w[:, None] * A
    P = A.T @ WA
    P *= 2.0
    q = WA.T @ b
    q *= -2.0
    P.flat[:: dof + 1] += 2.0 * regularisation  # W_q on the diagonal
    lb, ub = np.full(dof, -np.inf), np.full(dof, np.inf)
    for low, high in zip(box_lo, box_hi, strict=True):
        lb, ub = np.maximum(lb, low), np.minimum(ub, high)
    # Conflicting boxes (a joint outside its range and a step bound) resolve toward "no motion", and
    # every row must admit x = 0 (so the QP is never infeasible by construction).
    return P, q, np.minimum(lb, 0.0), np.maximum(ub, 0.0), np.minimum(lo, 0.0), np.maximum(hi, 0.0)


def build_problem(ctx: StepContext, tasks: Sequence[Task], limits: Sequence[Limit],
                  regularisation: float) -> QProblem:
    """Assemble the QP of one step from its tasks (cost) and limits (rows and box): the objects give
    their row blocks, ``assemble_qp`` turns the stacked blocks into the problem in one call."""
    dof = ctx.dof
    task_rows = [r for r in (task.rows(ctx) for task in tasks) if r is not None]
    step = next((lim.vector(dof) for lim in limits if isinstance(lim, StepBound)), np.full(dof, 0.1))
    lows, highs, blocks, groups, start = [], [], [], {}, 0
    for limit in limits:
        box = limit.box(ctx)
        if box is not None:
            lows.append(box[0])
            highs.append(box[1])
        rows = limit.rows(ctx, step)
        if rows is not None and len(rows.l):
            blocks.append(rows)
            groups[limit.name] = slice(start, start + len(rows.l))
            start += len(rows.l)
    A_t, w, b = _stacked(task_rows, ("A", "weight", "b"), dof)
    A, lo, hi = _stacked(blocks, ("A", "l", "u"), dof)
    box_lo = np.array(lows, float) if lows else np.zeros((0, dof))
    box_hi = np.array(highs, float) if highs else np.zeros((0, dof))
    P, q, lb, ub, lo, hi = assemble_qp(A_t, w, b, regularisation, box_lo, box_hi, lo, hi)
    return QProblem(P, q, A, lo, hi, lb, ub, groups)


def _stacked(blocks: Sequence[object], fields: tuple[str, str, str], dof: int
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The row blocks' ``fields`` (a (k, dof) matrix, then two (k,) vectors) stacked; empty without any."""
    if not blocks:
        return np.zeros((0, dof)), np.zeros(0), np.zeros(0)
    matrix, first, second = ([getattr(r, f) for r in blocks] for f in fields)
    return np.concatenate(matrix), np.concatenate(first), np.concatenate(second)


def take_step(skeleton: Skeleton, pair: PairState, side: int, tasks: Sequence[Task], limits: Sequence[Limit],
              solver: QPSolver, dt: float, settings: StepSettings | None = None) -> tuple[PairState, StepReport]:
    """Solve and apply one step of wrestler ``side`` (0 attacker, 1 defender); returns the new pair.

    Step acceptance: after the step the writhe matrix is recomputed; if it departs from the linear
    prediction t + G x by more than the tolerance, or any element jumps by more than ``jump_limit``
    (a segment tunnelling through another), the step is halved and retried.
    """
    settings = settings or StepSettings()
    started = time.perf_counter()
    solve_seconds, rows, solver_status = 0.0, 0, "not-run"
    try:
        ctx = StepContext.of(skeleton, pair, side, dt)
        problem = build_problem(ctx, tasks, limits, settings.regularisation)
        rows = problem.m
        t0 = time.perf_counter()
        result = solver.solve(problem)
        solve_seconds = time.perf_counter() - t0
        solver_status = result.status
        if not result.ok:
            return pair, StepReport("kept", solver_status, 0, rows, 0.0, solve_seconds,
                                    time.perf_counter() - started)
        x = np.minimum(np.maximum(result.x, problem.lb), problem.ub)  # np.clip's wrapper costs more
        me = ctx.me
        alpha, error = 1.0, np.inf
        change = (ctx.dT_dq_flat @ x).reshape(ctx.T.shape)  # the linear prediction of ΔT; halvings scale it
        for halvings in range(settings.max_halvings + 1):
            candidate = pair.with_body(side, BodyState.of(skeleton, me.q + alpha * x))
            moved = candidate.T - ctx.T  # the actual ΔT against its prediction alpha·change
            jump = float(np.abs(moved).max())
            moved -= alpha * change
            error = float(np.abs(moved).max())
            if error <= settings.prediction_tolerance and jump <= settings.jump_limit:
                status = "ok" if halvings == 0 else "reduced"
                return candidate, StepReport(status, solver_status, halvings, rows, error, solve_seconds,
                                             time.perf_counter() - started)
            alpha *= 0.5
        return pair, StepReport("kept", solver_status + ":tunnelling", settings.max_halvings, rows, error,
                                solve_seconds, time.perf_counter() - started)
    except Exception:  # a tick never fails: keep the pose, count it, log it once with the traceback
        log.exception("control step of side %d failed; keeping the pose", side)
        return pair, StepReport("kept", "exception", 0, rows, 0.0, solve_seconds, time.perf_counter() - started)
