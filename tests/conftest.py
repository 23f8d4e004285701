"""Suite-wide set-up: the posture editor's user move library is a fresh temporary directory.

Without this, servers started by tests would read (and the editor tests could write) the developer's
own ``var/`` library, and a move saved there would change catalogues the tests check. Set before any
``topowrestle`` import, so ``Settings.user_dir``'s default and every server subprocess see it.
"""

import atexit
import os
import shutil
import tempfile

_USER_DIR = tempfile.mkdtemp(prefix="topowrestle-test-user-")
os.environ["TOPOWRESTLE_USER_DIR"] = _USER_DIR
atexit.register(shutil.rmtree, _USER_DIR, ignore_errors=True)
