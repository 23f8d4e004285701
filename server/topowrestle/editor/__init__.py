"""The posture editor (paper §4.3, Fig. 4): author holds by topology coordinates, keep them in the user
move library, rebuild the FSM from built-in + user moves and offer them in new matches.

* :mod:`~topowrestle.editor.library` — validated, atomic saves of user moves (names, values, limits);
* :mod:`~topowrestle.editor.solver` — one editor session's live attacker QP on a draft move;
* :mod:`~topowrestle.editor.rebuild` — one FSM rebuild at a time in a low-priority subprocess, with
  progress, leaving the FSM in use untouched unless the new one is complete and fresh.

No FastAPI or websockets here: ``topowrestle.net`` serves these over HTTP and ``/ws/editor``.
The design is written down in ``docs/editor.md``.
"""

from topowrestle.editor.library import LibraryError, MoveLibrary, parse_draft
from topowrestle.editor.rebuild import Rebuilder, RebuildError, RebuildJob
from topowrestle.editor.solver import EditorSolver

__all__ = ["EditorSolver", "LibraryError", "MoveLibrary", "RebuildError", "RebuildJob", "Rebuilder", "parse_draft"]
