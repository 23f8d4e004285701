"""Quadratic programs and the solver backends that solve them.

Every step of the control layer is one QP in the standard form

    minimise ½ xᵀ P x + qᵀ x   subject to   lb ≤ x ≤ ub,   l ≤ A x ≤ u

with x = Δq (dof,) of one wrestler. Tasks add to (P, q), limits add rows to (A, l, u) or tighten the
box (lb, ub). The problem is a plain object: tests can inspect it, benchmarks can hand the same one to
every backend. Backends are small classes behind ``QPSolver``; ``make bench`` compares them.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

INF = 1e20  # what the solvers treat as "no bound"


@dataclass
class QProblem:
    """minimise ½xᵀPx + qᵀx  s.t.  lb ≤ x ≤ ub,  l ≤ Ax ≤ u.  P (n, n), A (m, n); ``row_groups`` maps
    each limit's name to its slice of rows (for inspection and tests)."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    row_groups: dict[str, slice] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.q)

    @property
    def m(self) -> int:
        return len(self.l)

    def violation(self, x: np.ndarray) -> float:
        """Largest constraint violation of x (0 when feasible)."""
        Ax = self.A @ x
        return float(max(0.0, np.max(self.lb - x, initial=0.0), np.max(x - self.ub, initial=0.0),
                         np.max(self.l - Ax, initial=0.0), np.max(Ax - self.u, initial=0.0)))

    def objective(self, x: np.ndarray) -> float:
        return float(0.5 * x @ self.P @ x + self.q @ x)


@dataclass(frozen=True)
class QPResult:
    """x (n,) the step (zeros when failed), ok whether it is usable, status the backend's own word."""

    x: np.ndarray
    ok: bool
    status: str
    iterations: int = 0


class QPSolver(ABC):
    """A QP backend. One instance per wrestler, so it may keep state (factorisations, warm starts)."""

    name: str = "abstract"

    @abstractmethod
    def solve(self, problem: QProblem) -> QPResult:
        """Solve ``problem``; never raises for numerical trouble — reports it in the result."""


class DAQPSolver(QPSolver):
    """DAQP: a dense dual active-set solver; exact and fast for our ~42-variable problems."""

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-7) -> None:
        import daqp

        self._daqp = daqp
        self._primal_tol = primal_tol

    def solve(self, problem: QProblem) -> QPResult:
        # DAQP takes the simple bounds as the first n entries of the bound vectors.
        upper = np.concatenate([problem.ub, problem.u])
        lower = np.concatenate([problem.lb, problem.l])
        sense = np.zeros(len(upper), dtype=np.int32)
        x, _, exitflag, info = self._daqp.solve(
            problem.P, problem.q, np.ascontiguousarray(problem.A), upper, lower, sense,
            primal_tol=self._primal_tol,
        )
        ok = exitflag >= 1 and np.all(np.isfinite(x))
        iterations = int(info.get("iterations", 0)) if isinstance(info, dict) else 0
        return QPResult(np.asarray(x, float) if ok else np.zeros(problem.n), bool(ok), f"daqp:{exitflag}", iterations)


class OSQPSolver(QPSolver):
    """OSQP (ADMM), set up once per wrestler and warm-started.

    OSQP keeps a fixed sparsity pattern between ``update`` calls, so the problem is embedded in a
    fixed-capacity layout: the box as identity rows, then ``capacity`` dense general rows; unused
    rows have zero coefficients and infinite bounds. Capacity grows (with a fresh setup) when a problem
    has more rows than fit. Each tick updates the values and re-solves from the previous solution.
    """

    name = "osqp"

    def __init__(self, capacity: int = 96, eps: float = 1e-6, max_iter: int = 4000) -> None:
        import osqp

        self._osqp = osqp
        self._capacity = capacity
        self._settings = dict(eps_abs=eps, eps_rel=eps, max_iter=max_iter, polishing=False, verbose=False,
                              warm_starting=True, adaptive_rho=True)
        self._solver: Any = None  # an osqp.OSQP once set up (osqp ships no types)
        self._n = -1

    def _layout(self, problem: QProblem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n, m, cap = problem.n, problem.m, self._capacity
        A = np.zeros((n + cap, n))
        A[:n] = np.eye(n)
        A[n:n + m] = problem.A
        l = np.full(n + cap, -INF)
        u = np.full(n + cap, INF)
        l[:n], u[:n] = problem.lb, problem.ub
        l[n:n + m], u[n:n + m] = problem.l, problem.u
        P_upper = np.triu(problem.P)
        return P_upper, A, l, u

    def solve(self, problem: QProblem) -> QPResult:
        if problem.m > self._capacity or problem.n != self._n:
            self._capacity = max(self._capacity, 2 * problem.m)
            self._solver = None
        P_upper, A, l, u = self._layout(problem)
        # Dense patterns: every entry is stored (explicit zeros included) so updates keep the layout.
        P_csc = _dense_csc(P_upper, upper=True)
        A_csc = _dense_csc(A)
        try:
            if self._solver is None:
                self._solver = self._osqp.OSQP()
                self._solver.setup(P_csc, problem.q, A_csc, l, u, **self._settings)
                self._n = problem.n
            else:
                self._solver.update(Px=P_csc.data, Ax=A_csc.data, q=problem.q, l=l, u=u)
            result = self._solver.solve(raise_error=False)
        except Exception as exc:  # OSQP raises ValueError on non-finite data; a tick must not fail
            self._solver = None
            return QPResult(np.zeros(problem.n), False, f"osqp:error:{exc}")
        status = str(result.info.status)
        ok = result.info.status_val in (1, 2) and result.x is not None and np.all(np.isfinite(result.x))
        x = np.asarray(result.x, float) if ok else np.zeros(problem.n)
        return QPResult(x, bool(ok), f"osqp:{status}", int(result.info.iter))


@functools.cache
def _dense_pattern(rows: int, cols: int, upper: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row indices, column indices and indptr of a CSC layout holding every entry (or the upper triangle)."""
    c, r = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")
    keep = (r <= c) if upper else np.ones_like(r, bool)
    r, c = r[keep], c[keep]
    indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=cols))])
    return r, c, indptr


def _dense_csc(M: np.ndarray, upper: bool = False) -> sp.csc_matrix:
    """CSC matrix storing every entry of M (or of its upper triangle), zeros included, column-major."""
    r, c, indptr = _dense_pattern(*M.shape, upper)
    return sp.csc_matrix((M[r, c], r, indptr), shape=M.shape)


SOLVERS: dict[str, type[QPSolver]] = {"daqp": DAQPSolver, "osqp": OSQPSolver}
DEFAULT_SOLVER = "daqp"


def make_solver(name: str = DEFAULT_SOLVER) -> QPSolver:
    """A fresh solver instance by backend name (``SOLVERS`` lists them)."""
    try:
        return SOLVERS[name]()
    except KeyError:
        raise ValueError(f"unknown QP solver {name!r}; choose one of {sorted(SOLVERS)}") from None
