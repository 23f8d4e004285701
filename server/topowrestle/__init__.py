"""topowrestle: two-player online wrestling driven by topology coordinates (Ho & Komura).

Layers, lowest first: ``body`` (skeleton, forward kinematics), ``topology`` (Gauss linking
integral, writhe matrices, topology coordinates), ``control`` (the QPs), ``fsm`` (holds), then
``match`` and ``net``. The numerical core never imports the layers above it.
"""

from pathlib import Path

__version__ = "0.1.0"

#: The repository's root (``server/topowrestle/__init__.py`` → repo); data in ``shared/`` lives here.
REPO_ROOT = Path(__file__).resolve().parents[2]
SHARED_DIR = REPO_ROOT / "shared"
