"""One posture-editor session's live solve: the attacker QP tracking a draft move (paper §4.2–4.3).

The editor shows what the FSM builder will make of the draft: the same ``Duel`` from the move's start
placement (defender at the origin facing +x, ``start_configurations``), stepped at the builder's 60 Hz
(``fsm.solve.DT``) against an idle defender, exactly as ``solve_designed`` does. Changing the tangles
keeps the current pose and retargets it (the targets approach at the Duel's bounded rates, §4.2);
changing the placement starts over from it. After ``DESIGNED_TICKS`` without a change the posture is
the one the builder computes, and stepping stops (``settled``) until the draft changes again.

Each session owns its ``EditorSolver``: nothing here is shared with matches or other sessions.
"""

from __future__ import annotations

import time

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.moves import Move
from topowrestle.control.qp import DEFAULT_SOLVER
from topowrestle.control.simulate import start_configurations
from topowrestle.control.tasks import tangle_block
from topowrestle.fsm.solve import DESIGNED_TICKS, DT
from topowrestle.match.messages import POSE_DTYPE, pose_payload, tangle_entry
from topowrestle.topology import desired_writhe_matrix, topology_coordinates

#: Ticks after the last change at which the draft's posture counts as solved (the builder's count).
SETTLE_TICKS = DESIGNED_TICKS


class EditorSolver:
    """The draft's two wrestlers: 0 the attacker (rows of every writhe matrix), 1 the defender."""

    def __init__(self, skeleton: Skeleton, solver: str = DEFAULT_SOLVER) -> None:
        self.skeleton = skeleton
        self.solver = solver
        self.move: Move | None = None
        self.duel: Duel | None = None
        self.selected = 0
        self.seq = 0
        self.ticks = 0  # since the last change of the draft
        self.solve_seconds = 0.0  # of the last ``advance``

    @property
    def settled(self) -> bool:
        return self.ticks >= SETTLE_TICKS

    def set_draft(self, move: Move, selected: int, seq: int) -> None:
        """Track ``move``'s tangles; a new placement (or the first draft) restarts from its start pose."""
        if self.duel is None or self.move is None or move.start != self.move.start:
            self.duel = Duel(self.skeleton, *start_configurations(self.skeleton, move), dt=DT, solver=self.solver)
        if move != self.move:
            self.duel.set_roles(0, move)
            self.ticks = 0
        self.move, self.seq = move, seq
        self.selected = min(max(0, selected), len(move.tangles) - 1)

    def reset(self) -> None:
        """Back to the start placement, untangled; the draft is solved again from there."""
        if self.move is not None:
            self.duel = None
            move, self.move = self.move, None
            self.set_draft(move, self.selected, self.seq)

    def advance(self, ticks: int, turn=None) -> None:
        """Step ``ticks`` builder ticks (fewer once settled). ``turn`` (optional) is a context manager
        factory entered around each tick: the server's tick gate, so editor ticks take turns with
        match ticks instead of fighting them for the GIL."""
        started = time.perf_counter()
        for _ in range(min(ticks, max(0, SETTLE_TICKS - self.ticks))):
            if turn is None:
                self._tick()
            else:
                with turn():
                    self._tick()
        self.solve_seconds = time.perf_counter() - started

    def _solving(self) -> tuple[Duel, Move]:
        """The duel and the draft being solved; ``RuntimeError`` before the first ``set_draft``."""
        if self.duel is None or self.move is None:
            raise RuntimeError("the editor solver has no draft yet (set_draft first)")
        return self.duel, self.move

    def _tick(self) -> None:
        duel, _ = self._solving()
        duel.tick()
        self.ticks += 1

    def frame(self) -> dict:
        """The ``editor_frame`` message: both poses, every tangle's coordinates vs its target, and the
        selected tangle's writhe matrix (attacker chain segments × defender chain segments, Fig. 3)."""
        duel, move = self._solving()
        segments, q = pose_payload(duel)
        T = duel.pair.T
        tangles = [tangle_entry(t, topology_coordinates(tangle_block(self.skeleton, T, t))) for t in move.tangles]
        chosen = move.tangles[self.selected]
        block = tangle_block(self.skeleton, T, chosen)
        n1, n2 = block.shape
        target = desired_writhe_matrix(n1, n2, chosen.writhe, chosen.center, chosen.density)
        return {
            "type": "editor_frame", "seq": self.seq, "tick": self.ticks, "settled": self.settled,
            "segments": segments, "q": q, "tangles": tangles, "selected": self.selected,
            "progress": round(float(duel.progress() or 0.0), 4),
            "matrix": {"rows": n1, "cols": n2, "values": np.asarray(block, POSE_DTYPE).tobytes(),
                       "target": np.asarray(target, POSE_DTYPE).tobytes()},
            "solve_ms": round(1000 * self.solve_seconds, 2),
        }
