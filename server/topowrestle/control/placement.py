"""Where wrestlers stand: the start placement of each relation, and the escapes' drags (kneel, dive).

The one table of both, read by the control layer (``Placement``, headless scenarios), the FSM builder
(through ``Placement``) and the bots (``topowrestle.bots.brains``), so a bot walks to exactly the spot
the FSM was built from.

Frames: a wrestler's root frame has x forward (its heading), y to its left, z up; headings in radians,
counter-clockwise seen from above; distances in metres between the two roots (pelvis centres).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from topowrestle.control.move_format import RELATIONS

#: relation → (the attacker's offset direction in the defender's root frame (forward, left), the
#: attacker's heading relative to the defender's): ``behind`` same heading, ``distance`` metres back;
#: ``front`` facing it; ``left`` / ``right`` at its side, facing it.
PLACEMENTS: dict[str, tuple[tuple[float, float], float]] = {
    "behind": ((-1.0, 0.0), 0.0),
    "front": ((1.0, 0.0), math.pi),
    "left": ((0.0, 1.0), -math.pi / 2),
    "right": ((0.0, -1.0), math.pi / 2),
}
assert tuple(PLACEMENTS) == RELATIONS  # one entry per relation of the move format

#: The kneeling escape (paper §4.4, the rear choke: drop quickly to the knees, ducking the head forward
#: and down out of the attacker's arm): (segment, fraction along it, offset in the defender's root
#: frame — forward, left, up, metres), each reached over ``KNEEL_SECONDS``.
KNEEL_DRAGS: tuple[tuple[str, float, tuple[float, float, float]], ...] = (
    ("pelvis_l", 0.0, (0.15, 0.0, -0.5)),
    ("head", 0.5, (0.45, 0.0, -0.75)),
)
KNEEL_SECONDS = 0.35
#: The escape from a hold round the neck taken from behind (a rear choke, a rear headlock): dive forward
#: out of it, away from the attacker — the pelvis forward and down, the head forward and down out of the
#: reach of the attacker's arm (offsets as ``KNEEL_DRAGS``, reached over ``KNEEL_SECONDS``). The attacker
#: stands 0.3 m behind with 0.74 m of arm (upper arm, forearm, hand) from shoulders about level with the
#: neck; the head pulled 0.85 m forward and 0.85 m down is well beyond it. Kneeling straight down instead
#: (``KNEEL_DRAGS``) leaves the neck under the attacker's arm, which follows it down and wraps it again:
#: the escaping bot's kneel never got out of the rear choke in a match (10 of 10 tries locked).
DIVE_DRAGS: tuple[tuple[str, float, tuple[float, float, float]], ...] = (
    ("pelvis_l", 0.0, (0.45, 0.0, -0.5)),
    ("head", 0.5, (0.85, 0.0, -0.85)),
)
#: The escape from a hold round the neck taken from the front (a front headlock: the head under the
#: attacker's armpit, the defender bent forward): sit back out of it, away from the attacker — the pelvis
#: 0.5 m back and 0.5 m down, the head 0.9 m back and 0.5 m down, out from under the arm (offsets as
#: ``KNEEL_DRAGS``, reached over ``KNEEL_SECONDS``). Kneeling forward (``KNEEL_DRAGS``) drives the head
#: further under the arm: headless, kneeling at 1 s left the arm × neck tangle at 0.4 of its goal and a
#: match attacker wrapped it again (the escaping bots were locked in 10 of 10 tries at both levels);
#: sitting back at 1.5 s undid it (+0.006 against a goal of −0.109).
BACK_OUT_DRAGS: tuple[tuple[str, float, tuple[float, float, float]], ...] = (
    ("pelvis_l", 0.0, (-0.5, 0.0, -0.5)),
    ("head", 0.5, (-0.9, 0.0, -0.5)),
)
#: The escape from arms locked round the torso from behind (a rear bear hug, under the arms): drop the
#: weight and slip down out of the arms with one arm raised — the pelvis 0.7 m straight down, the right
#: hand 0.6 m up (offsets as ``KNEEL_DRAGS``, reached over ``KNEEL_SECONDS``; two drags, as a player's two
#: pointers). Kneeling, the defender's arms (over the hug) caught on the attacker's arms: its pelvis went
#: from 0.90 m to 0.75 m and was lifted back to 0.81 m, and the escaping bots were locked in 10 of 10
#: tries at both levels; headless, slipping out at 0.7, 1.0 or 1.5 s took both arm × torso tangles back
#: to ≤ 0.07 of their goals (0.36).
SLIP_OUT_DRAGS: tuple[tuple[str, float, tuple[float, float, float]], ...] = (
    ("pelvis_l", 0.0, (0.0, 0.0, -0.7)),
    ("hand_r", 1.0, (0.0, 0.0, 0.6)),
)


def attacker_root(relation: str, distance: float, defender: tuple[float, float, float]) -> tuple[float, float, float]:
    """World (x, y, heading) of the attacker's root starting at ``relation``, ``distance`` metres from a
    defender whose root is at ``defender`` = (x, y, heading). The heading is not wrapped."""
    x, y, heading = defender
    (forward, left), turn = PLACEMENTS[relation]
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = c * forward - s * left, s * forward + c * left  # the offset direction in the world
    return float(x + distance * dx), float(y + distance * dy), float(heading + turn)


@dataclass(frozen=True)
class Placement:
    """Where a move's attacker starts, relative to the defender's root frame."""

    relation: str
    distance: float

    def attacker_root(self, defender_xy: np.ndarray, defender_heading: float) -> tuple[float, float, float]:
        """World (x, y, heading) of the attacker's root for a defender at ``defender_xy``, facing
        ``defender_heading`` (rad)."""
        return attacker_root(self.relation, self.distance,
                             (float(defender_xy[0]), float(defender_xy[1]), float(defender_heading)))
