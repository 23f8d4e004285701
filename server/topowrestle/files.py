"""Writing files so that a reader never sees half of one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomically(target: Path, text: str) -> None:
    """``text`` (UTF-8) into ``target`` through a temporary file in the same directory — named
    ``.STEM.*.partial``, so no ``*.json`` glob sees it —, fsynced, then renamed over ``target``: a
    concurrent reader (a server loading the FSM, a rebuild reading moves) sees the old file or the new."""
    target = Path(target)
    fd, temporary = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=".partial", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            out.write(text)
            out.flush()
            os.fsync(out.fileno())
        os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
