"""The wrestling FSM (paper §4.3): routes and tangle lists, the builder, and the per-tick runtime.

* :mod:`~topowrestle.fsm.routes` — routes between end effectors, their signed segment incidence and
  the tangle list (the 100 route-pair writhes) from the segment-level writhe matrix;
* :mod:`~topowrestle.fsm.relation` — where one wrestler stands relative to the other;
* :mod:`~topowrestle.fsm.solve`, :mod:`~topowrestle.fsm.plan`, :mod:`~topowrestle.fsm.build` — designed
  postures solved by the control QPs, untangling one tangle at a time, merging, edges, counters;
* :mod:`~topowrestle.fsm.store` — the versioned ``shared/fsm.json``; :mod:`~topowrestle.fsm.runtime` —
  ``locate``, ``attacks``, ``counters``, ``progress``, ``next_tangles``, ``switch``;
* :mod:`~topowrestle.fsm.draw` — the picture (the paper's Fig. 5); :mod:`~topowrestle.fsm.cli` —
  ``topowrestle fsm build | show | check``.

The design and file format are documented in ``docs/fsm.md``.
"""

from topowrestle.control.move_format import RELATIONS
from topowrestle.fsm.relation import ENGAGE_DISTANCE, FACING_ANGLE, relation
from topowrestle.fsm.routes import Route, incidence_matrix, route_writhes, skeleton_routes, tangle_list
from topowrestle.fsm.runtime import Fsm, Location, Where, load_fsm
from topowrestle.fsm.store import DEFAULT_FSM_PATH, FsmError

__all__ = [
    "DEFAULT_FSM_PATH", "ENGAGE_DISTANCE", "FACING_ANGLE", "RELATIONS", "Fsm", "FsmError", "Location", "Route", "Where",
    "incidence_matrix", "load_fsm", "relation", "route_writhes", "skeleton_routes", "tangle_list",
]
