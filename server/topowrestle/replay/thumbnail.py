"""A replay's highlight as a small picture: the lock (else the last attack's peak) drawn by ``render.py``.

The numpy renderer's three views (front, side, top, fixed to the defender's heading) are drawn for the
highlight frame and shrunk by ``SHRINK`` (box average) into a PNG of about 650 × 245 pixels. Drawing
takes about a second, so a thumbnail is made once, on its first request, and cached in the database.
"""

from __future__ import annotations

from topowrestle.body import Skeleton
from topowrestle.render import contact_sheet, png_bytes, render_views
from topowrestle.replay.codec import Quantiser
from topowrestle.replay.store import ReplayStore
from topowrestle.replay.views import highlight

SHRINK = 2


def render_thumbnail(store: ReplayStore, skeleton: Skeleton, row: dict) -> bytes | None:
    """The replay's thumbnail PNG (from the cache, or drawn and cached); None for a replay without frames."""
    cached = store.thumbnail(row["id"])
    if cached is not None:
        return cached
    frame = highlight(store, Quantiser(skeleton.dof_names), row)
    if frame is None:
        return None
    attacker = frame.hud.get("attacker")
    a = 0 if attacker is None else int(attacker)
    names = [p.get("name") or f"player {s + 1}" for s, p in enumerate(row["players"] or [{}, {}])]
    title = frame.hud.get("move") or "replay"
    subtitle = f"{' vs '.join(names)}: tick {frame.tick}, progress {round(100 * (frame.hud.get('progress') or 0))}"
    image = render_views(skeleton, frame.q[a], frame.q[1 - a], str(title), subtitle)
    png = png_bytes(contact_sheet([image], columns=1, shrink=SHRINK))
    store.save_thumbnail(row["id"], png)
    return png
