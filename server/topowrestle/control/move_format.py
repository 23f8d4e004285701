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
    }
