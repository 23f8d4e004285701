"""Where one wrestler stands relative to the other (the FSM is split by it, like the paper's Fig. 5).

The paper's Fig. 5 is "a finite state machine of two people wrestling when one character is at the back
of the other": the same tangles mean different holds from behind and from the front, and the tangle list
alone cannot tell them apart when nothing is tangled yet. So every FSM state carries the relation of
the attacker A to the defender B, the four placements of ``shared/moves`` (``behind``, ``front``,
``left``, ``right``), read from the two root placements only (no forward kinematics, a few µs):

* the sector of A's root in B's heading frame: front |φ| ≤ 45°, left 45° < φ < 135°, right
  −135° < φ < −45°, behind otherwise (φ = atan2 of A's root in B's frame, x forward, y left);
* ``None`` ("not in the FSM", paper §4.3: "when the characters are separate from each other ... they
  are not in the state of the FSM") when the roots are farther apart than ``ENGAGE_DISTANCE``, or when
  A does not face B (the angle between A's heading and the direction to B's root exceeds
  ``FACING_ANGLE``): a wrestler cannot launch an attack on someone at its back. (ours)
"""

from __future__ import annotations

import math

import numpy as np

from topowrestle.body import Skeleton

#: Roots (pelvis centres) farther apart than this, in metres, are not engaged. Every move starts at
#: ``move_format.DISTANCE`` (0.2–1.5 m); ours start within 0.5 m and the builder checks they are engaged.
ENGAGE_DISTANCE = 0.9
#: A faces B when its heading is within this angle (radians) of the direction to B's root. Holds turn
#: the attacker's root by up to ~45° (side holds); 75° leaves room without counting a sideways stance.
FACING_ANGLE = math.radians(75.0)
_COS_FACING = math.cos(FACING_ANGLE)


def relation(skeleton: Skeleton, q_a: np.ndarray, q_b: np.ndarray) -> str | None:
    """Where A stands relative to B: "behind" | "front" | "left" | "right", or None (apart, or A not
    facing B). ``q_a``, ``q_b`` (dof,) configurations; only the root x, y (m) and heading (rad) are read."""
    # ``skeleton`` is part of the contract for bodies whose root layout differs; ours is x, y, z, yaw, ...
    dx, dy = float(q_a[0] - q_b[0]), float(q_a[1] - q_b[1])
    distance = math.hypot(dx, dy)
    if distance > ENGAGE_DISTANCE:
        return None
    # A faces B: A's heading vector · the unit direction from A to B (roots at one spot count as facing)
    if distance > 1e-9 and (-dx * math.cos(q_a[3]) - dy * math.sin(q_a[3])) / distance < _COS_FACING:
        return None
    heading_b = float(q_b[3])
    x = dx * math.cos(heading_b) + dy * math.sin(heading_b)  # A's root in B's heading frame
    y = -dx * math.sin(heading_b) + dy * math.cos(heading_b)
    phi = math.degrees(math.atan2(y, x))
    if abs(phi) <= 45.0:
        return "front"
    if 45.0 < phi < 135.0:
        return "left"
    if -135.0 < phi < -45.0:
        return "right"
    return "behind"
