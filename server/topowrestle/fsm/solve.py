"""The postures of the FSM's states, solved by the real control QPs (paper §4.3–4.4).

* ``solve_designed``: the designed posture of a move — the attacker's QP (eq. 10–14) tracks the move's
  tangles from its start placement against an idle defender (eq. 15–18 with no drags), exactly like
  ``topowrestle sim --move NAME``.
* ``untangle``: from a solved posture, one tangle is undone in the attacker's IK mode (§4.4 end): the
  kept tangles hold their writhe and the removed one's held writhe is lowered to 0 at the Duel's writhe
  rate (targets move gradually, §4.2), so "the limbs are untangled one by one" (§4.3). Every tick's
  tangle list is returned: the builder takes transit states from it when one step is too large for the
  0.5 rule.

Both are deterministic (same inputs, same floating-point results) and take ~4 ms per tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.duel import WRITHE_RATE, Duel
from topowrestle.control.moves import Move
from topowrestle.control.simulate import start_configurations
from topowrestle.control.tasks import Tangle
from topowrestle.fsm.routes import tangle_list

#: Simulated ticks (60 Hz) to solve a designed posture: writhe targets approach at 0.35/s, so a 0.4
#: tangle is commanded in ~1.2 s; the rest lets center and density settle.
DESIGNED_TICKS = 240
#: Ticks to untangle one tangle: the held writhe reaches 0 within ~1.2 s, the rest lets the limb settle.
UNTANGLE_TICKS = 120
#: Ticks of a ``release_all`` untangling: several pairs ramp down together, then the limbs settle.
RELEASE_TICKS = 240
DT = 1.0 / 60.0


@dataclass(frozen=True)
class Posture:
    """Both wrestlers' configurations (attacker, defender), each (dof,), and their writhe matrix T_ab
    (n_segments, n_segments), rows the attacker's segments."""

    q_att: np.ndarray
    q_def: np.ndarray
    T: np.ndarray

    @classmethod
    def of(cls, duel: Duel) -> Posture:
        return cls(duel.q(duel.attacker), duel.q(duel.defender), duel.pair.T.copy())


def start_posture(skeleton: Skeleton, move: Move) -> Posture:
    """The move's start placement: both standing, nothing tangled (the untangled state)."""
    duel = Duel(skeleton, *start_configurations(skeleton, move), dt=DT)
    return Posture.of(duel)


def solve_designed(skeleton: Skeleton, move: Move, ticks: int = DESIGNED_TICKS) -> Posture:
    """The designed posture of ``move``: its attack simulated from the start placement, idle defender."""
    duel = Duel(skeleton, *start_configurations(skeleton, move), dt=DT)
    duel.set_roles(0, move)
    for _ in range(ticks):
        duel.tick()
    return Posture.of(duel)


#: An untangling (not ``release_all``) lets go of the move once its progress — having been at least
#: ``LET_GO_PEAK`` — falls below ``LET_GO_PROGRESS``: the builder's own fixed choice, independent of the
#: match's escape settings (the built FSM must not depend on how a server is configured).
LET_GO_PEAK = 0.3
LET_GO_PROGRESS = 0.12

#: A chain pair the move does not design but whose writhe is above this in a posture counts as tangled
#: by the way (e.g. the attacker's arms crossing the defender's arms in front of it): ``release_all``.
INCIDENTAL_WRITHE = 0.05


def incidental_tangles(skeleton: Skeleton, move: Move, T: np.ndarray) -> tuple[Tangle, ...]:
    """The chain pairs (attacker chain, defender chain) not among ``move``'s tangles whose writhe in T
    (n_segments, n_segments; rows the attacker's) exceeds ``INCIDENTAL_WRITHE``, as tangles with goal 0."""
    designed = {(t.attacker_chain, t.defender_chain) for t in move.tangles}
    found = []
    for a in skeleton.chains:
        for d in skeleton.chains:
            index, _ = skeleton.chain_pair_index(a, d)
            if (a, d) not in designed and abs(float(T.reshape(-1)[index].sum())) > INCIDENTAL_WRITHE:
                found.append(Tangle(a, d, 0.0, (0.0, 0.0), 0.0))
    return tuple(found)


def approach(skeleton: Skeleton, move: Move, start: Posture, tangles: tuple[Tangle, ...], S: np.ndarray,
             ticks: int = DESIGNED_TICKS) -> tuple[np.ndarray, list[Posture]]:
    """The attack itself from ``start``: the attacker's QP tracking ``tangles`` (all of ``move``'s: the
    very walk of ``solve_designed``) against an idle defender. The tangle list (ticks, n_routes²) and
    the posture after every tick."""
    duel = Duel(skeleton, start.q_att, start.q_def, dt=DT)
    duel.set_roles(0, move)
    duel.track(tangles)
    lists, postures = np.empty((ticks, S.shape[0] ** 2)), []
    for k in range(ticks):
        duel.tick()
        postures.append(Posture.of(duel))
        lists[k] = tangle_list(postures[-1].T, S)
    return lists, postures


def untangle(skeleton: Skeleton, move: Move, start: Posture, keep: tuple[Tangle, ...], remove: Tangle,
             S: np.ndarray, ticks: int = UNTANGLE_TICKS, release_all: bool = False,
             ) -> tuple[Posture, np.ndarray, list[Posture]]:
    """Undo ``remove`` from ``start`` in IK mode while ``keep`` hold their writhe.

    ``release_all`` (ours; the step into the untangled state, ``keep`` empty): a designed posture often
    tangles other chain pairs by the way — arms wrapped round the defender's arms — and releasing the
    move's own tangle alone leaves them wrapped, far (in route writhes) from the untangled start. Then
    every incidental pair is lowered to 0 together with ``remove`` and all are held there to the end.
    Without it the untangling lets go once the move is undone (``LET_GO_PEAK`` / ``LET_GO_PROGRESS``):
    the attacker's QP stops tracking and the released limb settles where it is.

    ``S`` is the route incidence matrix. Returns the final posture, the tangle list after every tick
    (ticks, n_routes²) and the posture after every tick (for transit states).
    """
    duel = Duel(skeleton, start.q_att, start.q_def, dt=DT)
    released = (remove, *incidental_tangles(skeleton, move, start.T)) if release_all else (remove,)
    tracked = (*keep, *released)
    duel.set_roles(0, move)
    duel.track(tracked)
    duel.set_ik_mode(True)
    held = dict(duel.wrestlers[0].ik_writhes)  # kept tangles: their writhe now; the released ones ramp to 0
    step = WRITHE_RATE * DT
    lists, postures = np.empty((ticks, S.shape[0] ** 2)), []
    peak = 0.0
    for k in range(ticks):
        for tangle in released:
            w = held[tangle]
            held[tangle] = w - float(np.clip(w, -step, step))
        if duel.move is not None:
            duel.set_ik_mode(True, held)
        progress = duel.tick().progress
        if duel.move is not None and progress is not None and not release_all:
            peak = max(peak, progress)
            if peak >= LET_GO_PEAK and progress < LET_GO_PROGRESS:  # undone: stop tracking, let the limb settle
                duel.set_roles(0, None)
        posture = Posture.of(duel)
        lists[k] = tangle_list(posture.T, S)
        postures.append(posture)
    return postures[-1], lists, postures

