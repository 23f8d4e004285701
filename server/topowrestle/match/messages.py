"""Outgoing messages as plain dicts (the network layer encodes them), and the pose payloads.

Poses travel as little-endian float32 ``bin`` fields laid out so the client can draw capsules without
any maths: ``segments`` is (2 wrestlers, 20 segments, 2 endpoints, xyz) and ``q`` is (2, 42), wrestler
index = seat. See ``shared/protocol.md`` for every field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from topowrestle.control.duel import Duel
from topowrestle.control.tasks import Tangle
from topowrestle.topology import TopologyCoordinates

#: Who receives a message: a seat (0 or 1), every connection, or the spectators only.
Audience = int | Literal["all", "spectators"]

#: "snapshot": a newer one replaces an unsent older one; "reliable": queued in order, never replaced.
Kind = Literal["snapshot", "reliable"]

POSE_DTYPE = np.dtype("<f4")


@dataclass(slots=True)
class Outgoing:
    """One message for an audience. ``encoded`` caches the wire bytes so that every recipient of the
    same message shares one encoding (filled in by the network layer)."""

    to: Audience
    kind: Kind
    payload: dict
    encoded: bytes | None = None


def pose_payload(duel: Duel) -> tuple[bytes, bytes]:
    """(segments, q) of both wrestlers by seat as little-endian float32 bytes: (2, n_seg, 2, 3), (2, dof)."""
    bodies = (duel.body(0), duel.body(1))
    segments = np.stack([b.segments for b in bodies]).astype(POSE_DTYPE, copy=False)
    q = np.stack([b.q for b in bodies]).astype(POSE_DTYPE, copy=False)
    return segments.tobytes(), q.tobytes()


def tangle_entry(tangle: Tangle, measured: TopologyCoordinates) -> dict:
    """One active tangle: its chains, measured (writhe, c1, c2, density) and the target it tracks."""
    return {
        "attacker_chain": tangle.attacker_chain,
        "defender_chain": tangle.defender_chain,
        "current": [round(measured.writhe, 4), round(measured.center[0], 4), round(measured.center[1], 4),
                    round(measured.density, 4)],
        "target": [tangle.writhe, tangle.center[0], tangle.center[1], tangle.density],
    }


def error_payload(code: str, message: str, ref: str | None = None) -> dict:
    return {"type": "error", "code": code, "message": message, "ref": ref}
