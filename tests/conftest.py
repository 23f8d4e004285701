"""Suite-wide set-up: the posture editor's user move library is a fresh temporary directory, and every
test has a category marker (unit, process or browser; pyproject.toml).

Without this, servers started by tests would read (and the editor tests could write) the developer's
own ``var/`` library, and a move saved there would change catalogues the tests check. Set before any
``topowrestle`` import, so ``Settings.user_dir``'s default and every server subprocess see it.
"""

import atexit
import os
import shutil
import tempfile

import pytest

_USER_DIR = tempfile.mkdtemp(prefix="topowrestle-test-user-")
os.environ["TOPOWRESTLE_USER_DIR"] = _USER_DIR
atexit.register(shutil.rmtree, _USER_DIR, ignore_errors=True)

CATEGORIES = ("unit", "process", "browser")


def pytest_collection_modifyitems(config, items) -> None:
    """Refuse a test without a category: ``make test-quick`` selects by them, so none may go unnoticed."""
    missing = [item.nodeid for item in items if not any(item.get_closest_marker(c) for c in CATEGORIES)]
    if missing:
        raise pytest.UsageError(f"tests without a unit/process/browser marker (see pyproject.toml): {missing[:5]}")


@pytest.fixture(scope="module")
def skeleton():
    """The built-in skeleton (``shared/skeleton.json``); tests treat it as read-only."""
    from topowrestle.body import load_skeleton

    return load_skeleton()


@pytest.fixture(scope="module")
def moves(skeleton):
    """The built-in moves by name (``shared/moves``)."""
    from topowrestle.control.moves import load_moves

    return load_moves(skeleton)
