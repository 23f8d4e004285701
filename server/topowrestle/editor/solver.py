"""One posture-editor session's live solve: the attacker QP tracking a draft move (paper §4.2–4.3), or
both wrestlers posed by the user's drags.

The editor shows what the FSM builder will make of the draft: the same ``Duel`` from the move's start
placement (defender at the origin facing +x, ``start_configurations``), stepped at the builder's 60 Hz
(``fsm.solve.DT``) against an idle defender, exactly as ``solve_designed`` does. Changing the tangles
keeps the current pose and retargets it (the targets approach at the Duel's bounded rates, §4.2);
changing the placement starts over from it. After ``DESIGNED_TICKS`` without a change the solve stops
until the draft changes again; the posture is *settled* when every tangle's writhe, center and density
are within ``TOLERANCE`` of their targets (``misses`` says which one is not).

**Pose mode** (``mode="pose"``): nobody tracks tangles; the user drags segments of *both* wrestlers
(``drag``: the match's drag IK, eq. 15–18 under the σ bound, for the attacker as for the defender) and
moves or turns the attacker (``place``). While posing, each wrestler's joint reference is its current
pose, so a limb let go stays where it was put instead of drifting back to the stance. Once posed, the
bodies are the user's: a change of the start placement no longer restarts them (``reset`` does), and
tune mode steers the posed attacker from there, holding the posed joints as its reference. Every frame
carries the coordinates of all 6 × 6 chain pairs, once posed the ``designed_posture`` measured from the
two bodies, and for a draft with ``shape`` checks (``control/shapes.py``) each check's verdict on them.

Each session owns its ``EditorSolver``: nothing here is shared with matches or other sessions.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.moves import Move
from topowrestle.control.postures import DesignedPosture, PostureError, parse_designed_posture
from topowrestle.control.qp import DEFAULT_SOLVER
from topowrestle.control.shapes import check_shape
from topowrestle.control.simulate import start_configurations
from topowrestle.control.tasks import Tangle, tangle_block
from topowrestle.editor.posing import chain_pair_table, posture_dict, replaced_attacker
from topowrestle.fsm.solve import DESIGNED_TICKS, DT
from topowrestle.match.messages import POSE_DTYPE, pose_payload, tangle_entry
from topowrestle.topology import TopologyCoordinates, desired_writhe_matrix, topology_coordinates

#: Ticks after the last change at which the solve stops (the builder's count for a designed state).
SETTLE_TICKS = DESIGNED_TICKS
MODES = ("tune", "pose")
ATTACKER, DEFENDER = 0, 1
#: How close each coordinate must come to its target for the posture to count as settled: writhe,
#: center (each of c1, c2) and density. The writhe's is the one the move's progress can tell apart.
TOLERANCE = {"writhe": 0.03, "center": 0.05, "density": 0.1}


def misses(tangle: Tangle, measured: TopologyCoordinates) -> list[str]:
    """The coordinates of ``tangle`` not within ``TOLERANCE`` of its target, as "density 0.52 vs −0.68"."""
    pairs = [("writhe", "writhe", measured.writhe, tangle.writhe),
             ("center", "center (attacker)", measured.center[0], tangle.center[0]),
             ("center", "center (defender)", measured.center[1], tangle.center[1]),
             ("density", "density", measured.density, tangle.density)]
    return [f"{label} {now:.2f} vs {goal:.2f}".replace("-", "−")
            for kind, label, now, goal in pairs if abs(now - goal) > TOLERANCE[kind]]


class EditorSolver:
    """The draft's two wrestlers: 0 the attacker (rows of every writhe matrix), 1 the defender."""

    def __init__(self, skeleton: Skeleton, solver: str = DEFAULT_SOLVER) -> None:
        self.skeleton = skeleton
        self.solver = solver
        self.move: Move | None = None
        self.duel: Duel | None = None
        self.mode = "tune"
        self.posed = False  # the bodies were dragged or placed since the last (re)start
        self.selected = 0
        self.seq = 0
        self.ticks = 0  # since the last change of the draft or the pose
        self.solve_seconds = 0.0  # of the last ``advance``

    @property
    def stopped(self) -> bool:
        """The solve has run ``SETTLE_TICKS`` since the last change and nobody drags: it waits."""
        return self.ticks >= SETTLE_TICKS and not self._dragging()

    @property
    def settled(self) -> bool:
        """Stopped, and (in tune mode) every tangle within ``TOLERANCE`` of its target."""
        return self.stopped and not (self.mode == "tune" and self.misses())

    def misses(self) -> list[str]:
        """In tune mode, what keeps the posture from its targets ("right arm × neck head: density …")."""
        if self.duel is None or self.move is None or self.mode != "tune":
            return []
        T = self.duel.pair.T
        out = []
        for t in self.move.tangles:
            missed = misses(t, topology_coordinates(tangle_block(self.skeleton, T, t)))
            if missed:
                out.append(f"{t.attacker_chain} × {t.defender_chain}: {', '.join(missed)}".replace("_", " "))
        return out

    def set_draft(self, move: Move, selected: int, seq: int, mode: str = "tune") -> None:
        """Track ``move``'s tangles (``mode="tune"``) or only name them while the user poses
        (``"pose"``). A new placement (or the first draft) restarts from its start pose, unless the
        bodies have been posed: then they stay (``reset`` restarts)."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}")
        restart = self.duel is None or self.move is None or (move.start != self.move.start and not self.posed)
        if restart:
            self._restart(move)
        assert self.duel is not None
        if restart or move != self.move or mode != self.mode:
            if mode == "tune":
                self.duel.set_roles(ATTACKER, move)
                if self.posed:  # steer from the posed joints, not back toward the stance
                    self._hold_pose()
            else:
                self.duel.set_roles(ATTACKER, None)
            self.ticks = 0
        self.move, self.seq, self.mode = move, seq, mode
        self.selected = min(max(0, selected), len(move.tangles) - 1)

    def _restart(self, move: Move) -> None:
        self.duel = Duel(self.skeleton, *start_configurations(self.skeleton, move), dt=DT, solver=self.solver)
        self.posed = False

    def reset(self) -> None:
        """Back to the start placement, untangled and unposed; the draft is solved again from there."""
        if self.move is not None:
            self.duel = None
            move, self.move = self.move, None
            self.set_draft(move, self.selected, self.seq, self.mode)

    # ------------------------------------------------------------------ posing
    def drag(self, wrestler: int, drag_id: int, segment: int, fraction: float, target: np.ndarray) -> None:
        """Start or move drag ``drag_id`` of ``wrestler`` (0 attacker, 1 defender): the point at
        ``fraction`` along ``segment`` pulled toward ``target`` (world metres; the defender stands at the
        origin facing +x). ``ValueError`` for a bad segment, fraction or target."""
        duel, _ = self._solving()
        duel.set_drag(wrestler, drag_id, segment, fraction, target)
        self.posed = True
        self.ticks = 0

    def release(self, wrestler: int, drag_id: int) -> None:
        """Let go of a drag (no error if it was not held): the limb stays where it is."""
        duel, _ = self._solving()
        self._hold_pose()
        duel.end_drag(wrestler, drag_id)
        self.ticks = 0

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the attacker's pelvis at (x, y) m, heading ``yaw`` rad, in the defender's root frame, its
        joints kept. ``PostureError`` (saying why) when the bodies would overlap or be out of reach."""
        duel, move = self._solving()
        q_att, q_def = duel.q(ATTACKER), duel.q(DEFENDER)
        q_att = replaced_attacker(self.skeleton, q_att, q_def, x, y, yaw)
        # A fresh Duel on the moved bodies: new foot anchors under the new placement, no drags.
        self.duel = Duel(self.skeleton, q_att, q_def, dt=DT, solver=self.solver)
        self.duel.set_roles(ATTACKER, move if self.mode == "tune" else None)
        self.posed = True
        self._hold_pose()
        self.ticks = 0

    def load(self, posture: DesignedPosture) -> None:
        """Put both bodies into ``posture`` (a saved move's ``designed_posture``, validated): the defender
        at the origin facing +x, as it was posed. The bodies count as posed."""
        _, move = self._solving()
        self.duel = Duel(self.skeleton, *posture.configurations(self.skeleton), dt=DT, solver=self.solver)
        self.duel.set_roles(ATTACKER, move if self.mode == "tune" else None)
        self.posed = True
        self._hold_pose()
        self.ticks = 0

    def _dragging(self) -> bool:
        return self.duel is not None and any(w.drags for w in self.duel.wrestlers)

    def _hold_pose(self) -> None:
        """Each wrestler's joint reference becomes its current pose (the Duel's ``Wrestler.posture``,
        which the posture task pulls toward), so a posed limb stays put."""
        if self.duel is not None:
            for k, w in enumerate(self.duel.wrestlers):
                w.posture = self.duel.q(k)

    # ------------------------------------------------------------------ solving
    def advance(self, ticks: int, turn: Callable[[], AbstractContextManager[object]] | None = None) -> None:
        """Step ``ticks`` builder ticks (fewer once stopped). ``turn`` (optional) is a context manager
        factory entered around each tick: the server's tick gate, so editor ticks take turns with
        match ticks instead of fighting them for the GIL."""
        started = time.perf_counter()
        count = ticks if self._dragging() else min(ticks, max(0, SETTLE_TICKS - self.ticks))
        for _ in range(count):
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
        if self.mode == "pose" or self._dragging():
            self._hold_pose()
        duel.tick()
        self.ticks += 1

    def posture(self) -> dict | None:
        """The ``designed_posture`` of the two bodies now (defender's root frame), once posed; None
        before (an unposed draft is saved with its typed goals)."""
        if not self.posed or self.duel is None:
            return None
        return posture_dict(self.skeleton, self.duel.q(ATTACKER), self.duel.q(DEFENDER))

    def posture_problem(self, posture: dict | None) -> str | None:
        """Why ``posture`` (``posture()``'s) could not be saved (``PostureError``'s reason), or None."""
        if posture is None:
            return None
        try:
            parse_designed_posture(posture, self.skeleton)
        except PostureError as exc:
            return str(exc)
        return None

    def frame(self) -> dict:
        """The ``editor_frame`` message: both poses, every tangle's coordinates vs its target, all chain
        pairs' coordinates, and the selected tangle's writhe matrix (attacker chain segments × defender
        chain segments, Fig. 3)."""
        duel, move = self._solving()
        segments, q = pose_payload(duel)
        T = duel.pair.T
        tangles = [tangle_entry(t, topology_coordinates(tangle_block(self.skeleton, T, t))) for t in move.tangles]
        chosen = move.tangles[self.selected]
        block = tangle_block(self.skeleton, T, chosen)
        n1, n2 = block.shape
        target = desired_writhe_matrix(n1, n2, chosen.writhe, chosen.center, chosen.density)
        stopped = self.stopped
        missed = self.misses() if stopped else []
        posture = self.posture()
        return {
            "type": "editor_frame", "seq": self.seq, "tick": self.ticks, "mode": self.mode,
            "stopped": stopped, "settled": stopped and not missed, "misses": missed,
            "segments": segments, "q": q, "tangles": tangles, "selected": self.selected,
            "progress": round(float(duel.progress() or 0.0), 4),  # 0 in pose mode: nothing is tracked
            "matrix": {"rows": n1, "cols": n2, "values": np.asarray(block, POSE_DTYPE).tobytes(),
                       "target": np.asarray(target, POSE_DTYPE).tobytes()},
            "pairs": chain_pair_table(self.skeleton, T).payload(),
            "shape": [r.to_dict() for r in check_shape(self.skeleton, move, duel.q(ATTACKER), duel.q(DEFENDER))]
            if move.shape else [],
            "posed": self.posed, "posture": posture, "posture_problem": self.posture_problem(posture),
            "solve_ms": round(1000 * self.solve_seconds, 2),
        }

