"""One full tick (attacker QP + defender QP, all writhe work included, 42 DOF each), per backend."""

from __future__ import annotations

from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import load_skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.moves import load_moves
from topowrestle.control.qp import DEFAULT_SOLVER, SOLVERS
from topowrestle.control.simulate import start_configurations

#: The paper's figure (§5): 30 frames/s for two characters on a Pentium IV 3.2 GHz with CPLEX 9.1.
PAPER_FRAME_MS = 1000.0 / 30.0


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    move = load_moves(skeleton)["rear_choke"]
    ticks = 150 if quick else 900
    rows = []
    for name in sorted(SOLVERS, key=lambda n: n != DEFAULT_SOLVER):
        duel = Duel(skeleton, *start_configurations(skeleton, move), solver=name)
        duel.set_roles(0, move)
        # Time the approach and the hold alike: the tick loop runs the attack from its start.
        median, p99 = time_calls(duel.tick, ticks, warmup=5)
        ratio = PAPER_FRAME_MS / median
        print(f"{name:5s} full tick (rear choke closing and holding): median {median:.2f} ms, p99 {p99:.2f} ms "
              f"— {ratio:.1f}× faster than the paper's 33 ms per frame{' (default)' if name == DEFAULT_SOLVER else ''}")
        rows.append(Row(f"full tick, {name}{' (default)' if name == DEFAULT_SOLVER else ''}", median, p99,
                        f"target ≤ 2 ms; paper 33 ms → {ratio:.1f}×"))
    return rows
