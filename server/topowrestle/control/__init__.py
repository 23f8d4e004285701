"""Topology-coordinate control (paper §4.2, §4.4): tasks and limits as QP rows, solver backends,
the attacker and defender steps, move definitions and headless scenarios.

Derivations of every task and limit as QP rows are in ``docs/control.md``.
"""

from topowrestle.control.context import BodyState, PairState, StepContext, chain_rule
from topowrestle.control.duel import Duel, TickReport, approach
from topowrestle.control.limits import (
    CapsuleClearance,
    Floor,
    JointLimits,
    Limit,
    SelfClearance,
    StepBound,
    WritheBound,
)
from topowrestle.control.moves import Move, MoveError, load_move, load_moves, parse_move
from topowrestle.control.placement import Placement
from topowrestle.control.qp import DEFAULT_SOLVER, SOLVERS, QPResult, QProblem, QPSolver, make_solver
from topowrestle.control.step import StepReport, StepSettings, build_problem, take_step
from topowrestle.control.tasks import (
    BalanceTask,
    DragTask,
    FootContactTask,
    Grip,
    GripTask,
    PostureTask,
    RootTask,
    Tangle,
    Task,
    WritheOnlyTask,
    WritheTask,
)

__all__ = [
    "DEFAULT_SOLVER", "SOLVERS", "BalanceTask", "BodyState", "CapsuleClearance", "DragTask", "Duel", "Floor",
    "FootContactTask", "Grip", "GripTask", "JointLimits", "Limit", "Move", "MoveError", "PairState", "Placement",
    "PostureTask", "QPResult", "QPSolver", "QProblem", "RootTask", "SelfClearance", "StepBound", "StepContext",
    "StepReport", "StepSettings", "Tangle", "Task", "TickReport", "WritheBound", "WritheOnlyTask", "WritheTask",
    "approach", "build_problem", "chain_rule", "load_move", "load_moves", "make_solver", "parse_move", "take_step",
]
