"""Compiled kernels of the hot path: which implementation runs, and where numba keeps its cache.

The numerical core (``body``, ``topology``, ``control``) keeps every hot function in readable numpy —
the reference and the tests' oracle — and, beside it, a numba kernel with the same inputs and
outputs in a private module (``body/_fk_kernels.py``, ``topology/_gli_kernels.py``,
``topology/_td_kernels.py``, ``control/_kernels.py``, and the tasks' and limits' row builders in
``control/_row_kernels.py``). The public functions and the ``rows`` methods dispatch on
:func:`compiled`; nothing else in the code knows which ran.

Switch
------
``TOPOWRESTLE_KERNELS=numba`` (the default) runs the compiled kernels, ``TOPOWRESTLE_KERNELS=numpy``
the reference path (numba is then never imported). It is read once, at import;
:func:`use` switches inside one process (the benchmark's side-by-side, the tests).

Cache
-----
Kernels compile on first use (``cache=True``) and numba stores the machine code on disk, so a later
process loads it in milliseconds instead of compiling for seconds. Numba's default writes beside the
source (``__pycache__``), which an installed or read-only tree cannot take, so this module points
``NUMBA_CACHE_DIR`` — before numba is imported, hence here and only here — at, in order:
``$NUMBA_CACHE_DIR`` if already set, else ``$TOPOWRESTLE_NUMBA_CACHE``, else ``var/numba-cache``
under the repository (the same ``var/`` that holds the user move library). ``python -m
topowrestle.warmup`` (``make setup`` and the Docker build run it; ``topowrestle.warmup``, which
imports the layers whose kernels it compiles, so that this module stays a leaf they can all import)
compiles every kernel into that cache and prints the time each took.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from topowrestle import REPO_ROOT

#: The environment variable choosing the implementation, and its values.
ENV_VAR = "TOPOWRESTLE_KERNELS"
BACKENDS = ("numba", "numpy")
DEFAULT_BACKEND = "numba"
#: Where the compiled kernels are cached unless NUMBA_CACHE_DIR or TOPOWRESTLE_NUMBA_CACHE says otherwise.
DEFAULT_CACHE_DIR = REPO_ROOT / "var" / "numba-cache"


class KernelConfigError(ValueError):
    """TOPOWRESTLE_KERNELS holds something other than one of ``BACKENDS``."""


def _backend_from_env() -> str:
    value = os.environ.get(ENV_VAR, DEFAULT_BACKEND).strip().lower() or DEFAULT_BACKEND
    if value not in BACKENDS:
        raise KernelConfigError(f"{ENV_VAR}={value!r}: choose one of {', '.join(BACKENDS)}")
    return value


def cache_dir() -> Path:
    """The directory numba caches compiled kernels in (created when needed)."""
    chosen = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("TOPOWRESTLE_NUMBA_CACHE") or str(DEFAULT_CACHE_DIR)
    return Path(chosen)


def _configure_cache() -> None:
    # Must run before the first `import numba`: numba reads NUMBA_CACHE_DIR once, when imported.
    if "numba" in sys.modules:
        return
    os.environ["NUMBA_CACHE_DIR"] = str(cache_dir())


_backend = _backend_from_env()
_configure_cache()


def backend() -> str:
    """The implementation in force: ``"numba"`` (compiled kernels) or ``"numpy"`` (the reference)."""
    return _backend


def compiled() -> bool:
    """True when the public hot-path functions run their compiled kernels."""
    return _backend == "numba"


@contextmanager
def use(name: str) -> Iterator[None]:
    """Run the block with backend ``name`` (``"numba"`` or ``"numpy"``), then restore the previous one."""
    global _backend
    if name not in BACKENDS:
        raise KernelConfigError(f"unknown kernel backend {name!r}: choose one of {', '.join(BACKENDS)}")
    previous, _backend = _backend, name
    try:
        yield
    finally:
        _backend = previous


def jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    """numba.njit with the project's options: cached on disk, no fastmath (results must match the
    numpy reference to ~1e-10, so no reassociation), numpy's error model (1/0 gives inf like numpy,
    no ZeroDivisionError checks), and the GIL released (ticks of several matches may run in threads)."""
    import numba

    return numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)(fn)
