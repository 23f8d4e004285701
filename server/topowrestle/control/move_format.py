"""The move format's rules, in one place: every range, name rule and relation a move file must obey.

``control/moves.py`` validates move files with them, ``editor/library.py`` and the editor's websocket
validate saves and drafts with them, and the web editor reads them from the server
(``spec(skeleton)``, served in ``editor_welcome`` / ``GET /api/editor`` as ``format`` and alone at
``GET /api/moves/format``, shared/protocol.md §10) instead of copying them. The format itself is
documented in ``shared/moves/README.md``.

Units: ``distance`` in metres between the two roots; writhe in turns-like GLI units (eq. 1); center
coordinates are fractions along each chain (−½ root … ½ end); density in radians (eq. 6's angle).
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from topowrestle.body import Skeleton

#: The version written in every move file's ``format`` field.
MOVE_FORMAT = 1
#: Move names: a lower-case letter, then lower-case letters, digits and ``_`` (no path separators,
#: ``..`` or hidden files can pass), at most ``MAX_NAME_CHARS`` characters.
MAX_NAME_CHARS = 48
NAME_PATTERN = re.compile(rf"^[a-z][a-z0-9_]{{0,{MAX_NAME_CHARS - 1}}}$")
#: A move's display name (its icon's label), after stripping spaces; its free-text description (the
#: latter's bound is checked on saves from the editor: built-in files are the project's own).
MAX_DISPLAY_CHARS = 40
MAX_DESCRIPTION_CHARS = 400
#: Where the attacker starts relative to the defender's root frame (the placement table is
#: ``control/placement.py``).
RELATIONS = ("behind", "front", "left", "right")
#: Closed ranges [lo, hi] of a move's numbers.
DISTANCE = (0.2, 1.5)  # m, start.distance
WRITHE = (-3.0, 3.0)  # each tangle's target writhe
CENTER = (-0.5, 0.5)  # each of a tangle's two center coordinates
DENSITY = (-math.pi / 4, math.pi / 4)  # rad, each tangle's density
TANGLES = (1, 6)  # how many tangles a move has


def spec(skeleton: Skeleton) -> dict:
    """The format as JSON for clients: versions, name rules, relations, the skeleton's chain names
    (each with its segment count) and every range."""
    return {
        "format": MOVE_FORMAT,
        "name_pattern": NAME_PATTERN.pattern,
        "max_name_chars": MAX_NAME_CHARS,
        "max_display_chars": MAX_DISPLAY_CHARS,
        "max_description_chars": MAX_DESCRIPTION_CHARS,
        "relations": list(RELATIONS),
        "chains": {name: len(segments) for name, segments in skeleton.chains.items()},
        "ranges": {"distance": list(DISTANCE), "writhe": list(WRITHE), "center": list(CENTER),
                   "density": list(DENSITY), "tangles": list(TANGLES)},
        "shape": shape_spec(),
    }


# --- shape checks (``"shape"`` in a move file; geometry in ``control/shapes.py``) -------------------

#: Named body parts a shape check may point at, on either wrestler. Each is a list of points, a point
#: being (segment, fraction along it start → end, offset in metres in the frame the segment is attached
#: to: at rest x forward, y to the wrestler's left, z up) — the grips' landmark convention. One point
#: is a spot on the body (e.g. the throat: the neck's front surface); two or more points are a capsule
#: part (a limb, the trunk), measured at its surface with its segments' radii.
_SIDES = (("left", "l", 1.0), ("right", "r", -1.0))
LANDMARKS: dict[str, tuple[tuple[str, float, tuple[float, float, float]], ...]] = {
    "head": (("head", 0.0, (0.0, 0.0, 0.0)), ("head", 1.0, (0.0, 0.0, 0.0))),
    "back_of_head": (("head", 0.45, (-0.095, 0.0, 0.0)),),
    "face": (("head", 0.45, (0.095, 0.0, 0.0)),),
    "neck": (("neck", 0.0, (0.0, 0.0, 0.0)), ("neck", 1.0, (0.0, 0.0, 0.0))),
    "throat": (("neck", 0.5, (0.05, 0.0, 0.0)),),
    "back_of_neck": (("neck", 0.5, (-0.05, 0.0, 0.0)),),
    "chest": (("chest", 0.55, (0.13, 0.0, 0.0)),),
    "upper_back": (("chest", 0.55, (-0.13, 0.0, 0.0)),),
    "waist": (("abdomen", 0.4, (0.0, 0.0, 0.0)),),
    "belly": (("abdomen", 0.4, (0.12, 0.0, 0.0)),),
    "small_of_back": (("abdomen", 0.4, (-0.12, 0.0, 0.0)),),
    "pelvis": (("pelvis_l", 0.0, (0.0, 0.0, 0.0)),),
    "trunk": (("abdomen", 0.0, (0.0, 0.0, 0.0)), ("abdomen", 1.0, (0.0, 0.0, 0.0)), ("chest", 1.0, (0.0, 0.0, 0.0))),
    **{name: points for side, s, sign in _SIDES for name, points in {
        f"{side}_shoulder": ((f"upperarm_{s}", 0.0, (0.0, 0.0, 0.0)),),
        # The armpit: just below the shoulder on the inner (body) side of the upper arm.
        f"{side}_armpit": ((f"upperarm_{s}", 0.2, (0.0, -sign * 0.05, 0.0)),),
        f"{side}_elbow": ((f"upperarm_{s}", 1.0, (0.0, 0.0, 0.0)),),
        f"{side}_wrist": ((f"forearm_{s}", 1.0, (0.0, 0.0, 0.0)),),
        f"{side}_hip": ((f"pelvis_{s}", 1.0, (0.0, 0.0, 0.0)),),
        f"{side}_knee": ((f"thigh_{s}", 1.0, (0.0, 0.0, 0.0)),),
        f"{side}_upper_arm": ((f"upperarm_{s}", 0.0, (0.0, 0.0, 0.0)), (f"upperarm_{s}", 1.0, (0.0, 0.0, 0.0))),
        f"{side}_forearm": ((f"forearm_{s}", 0.0, (0.0, 0.0, 0.0)), (f"forearm_{s}", 1.0, (0.0, 0.0, 0.0))),
        f"{side}_hand": ((f"hand_{s}", 0.0, (0.0, 0.0, 0.0)), (f"hand_{s}", 1.0, (0.0, 0.0, 0.0))),
        # The whole arm, shoulder to fingertips (upper arm, forearm, hand).
        f"{side}_arm": ((f"upperarm_{s}", 0.0, (0.0, 0.0, 0.0)), (f"forearm_{s}", 0.0, (0.0, 0.0, 0.0)),
                        (f"hand_{s}", 0.0, (0.0, 0.0, 0.0)), (f"hand_{s}", 1.0, (0.0, 0.0, 0.0))),
        f"{side}_thigh": ((f"thigh_{s}", 0.0, (0.0, 0.0, 0.0)), (f"thigh_{s}", 1.0, (0.0, 0.0, 0.0))),
    }.items()},
}
#: The check kinds and what each needs (documented in shared/moves/README.md, "Shape checks").
SHAPE_KINDS = ("near", "apart", "side", "between", "angle")
#: ``side`` directions, in the defender's heading frame (its facing direction on the floor, its left, up).
SIDE_DIRECTIONS = ("in_front_of", "behind", "left_of", "right_of", "above", "below")
#: ``angle`` measures of a capsule part (degrees): ``elevation`` of its first segment from hanging straight
#: down (0 hanging, 90 horizontal, 180 straight up); ``lean`` of its whole axis from upright (0 upright,
#: 90 horizontal); ``lean_forward`` the same signed toward its owner's facing direction (negative:
#: leaning back); ``bend`` the angle between its first two segments (0 straight; an arm's elbow).
ANGLE_MEASURES = ("elevation", "lean", "lean_forward", "bend")
#: Each move has at most this many checks; ``says`` at most this many characters.
MAX_SHAPE_CHECKS = 24
MAX_SAYS_CHARS = 160
SHAPE_CM = (-100.0, 200.0)  # any centimetre bound of a check
SHAPE_DEG = (-180.0, 180.0)  # any degree bound of a check


def shape_spec() -> dict:
    """The shape-check vocabulary as JSON for clients (part of :func:`spec`)."""
    return {
        "kinds": list(SHAPE_KINDS), "parts": sorted(LANDMARKS),
        "point_parts": sorted(n for n, p in LANDMARKS.items() if len(p) == 1),
        "capsule_parts": sorted(n for n, p in LANDMARKS.items() if len(p) > 1),
        "directions": list(SIDE_DIRECTIONS), "measures": list(ANGLE_MEASURES), "gaps": ["left", "right"],
        "max_checks": MAX_SHAPE_CHECKS, "max_says_chars": MAX_SAYS_CHARS,
        "ranges": {"cm": list(SHAPE_CM), "deg": list(SHAPE_DEG)},
    }
