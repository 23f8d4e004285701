"""The reachable range of center and density per chain-pair kind (measured; documentation and tests).

Measured, not derived (``docs/control.md`` §"Steering center and density" gives the sweep): moves made
of typed tangles (``tests/data/topology_moves``) with their tangles' (c, d) goals set over a grid, 420
ticks against an idle defender — rigid (``REACHABLE``) or yielding, the default (``REACHABLE_YIELDING``,
narrower) — the reached coordinates read with ``topology_coordinates`` on the final poses. A box below
is where the sampled goals were reached within 0.1 (center) and 0.15 (density) with the writhe within
0.1 (sampled: the docs give the grid points that miss). Other placements reach further (the arm drag's
left arm × left arm reaches c1 = 0.21).

A goal outside the range is not clamped: it is steered toward on a best-effort basis, writhe first
(``WritheTask`` steers the shape only while the tangle's writhe is near its goal, and only along the
writhe's level set), so the hold is kept and the shape ends in the nearest local minimum the QP finds
(the fold of the density angle, the other body in the way). Pairs not measured (legs, torso × torso,
…) have the format's full range as their documented range: best effort.
"""

from __future__ import annotations

import math

from topowrestle.control.tasks import Tangle

#: (attacker chain kind, defender chain kind) → ((c1 lo, c2 lo, d lo), (c1 hi, c2 hi, d hi)).
#: Chain kinds: "arm" for left_arm / right_arm, else the chain's own name.
REACHABLE: dict[tuple[str, str], tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    ("arm", "torso"): ((-0.1, 0.05, 0.3), (0.05, 0.12, 0.5)),
    ("arm", "neck_head"): ((0.1, 0.1, -0.45), (0.15, 0.15, -0.3)),
    ("arm", "arm"): ((0.05, 0.05, -0.3), (0.15, 0.15, 0.4)),
}
#: Against the yielding defender (the default), where it is narrower than ``REACHABLE`` (measured the same
#: way, ``docs/control.md`` §"Steering center and density"); pairs not listed have their ``REACHABLE`` box.
REACHABLE_YIELDING: dict[tuple[str, str], tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    ("arm", "torso"): ((-0.02, 0.05, 0.3), (0.05, 0.12, 0.5)),
    ("arm", "neck_head"): ((0.1, 0.1, -0.45), (0.15, 0.12, -0.3)),
    ("arm", "arm"): ((0.05, 0.05, -0.15), (0.15, 0.15, 0.4)),
}
#: The move format's ranges: what an unmeasured pair may ask for.
FULL_RANGE = ((-0.5, -0.5, -math.pi / 4), (0.5, 0.5, math.pi / 4))


def chain_kind(chain: str) -> str:
    return "arm" if chain in ("left_arm", "right_arm") else chain


def reachable_range(tangle: Tangle, yielding: bool = True) -> tuple[tuple[float, float, float],
                                                                   tuple[float, float, float]]:
    """((c1, c2, d) lower, (c1, c2, d) upper) of the tangle's chain pair against the yielding defender
    (the default) or, ``yielding=False``, the rigid one (``FULL_RANGE`` if unmeasured)."""
    kind = (chain_kind(tangle.attacker_chain), chain_kind(tangle.defender_chain))
    if yielding and kind in REACHABLE_YIELDING:
        return REACHABLE_YIELDING[kind]
    return REACHABLE.get(kind, FULL_RANGE)
