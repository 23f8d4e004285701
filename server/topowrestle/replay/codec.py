"""How a replay's frames are stored: quantised poses, delta-coded over time, zlib-compressed per chunk.

A *frame* is one spectator snapshot as recorded: the server tick, both wrestlers' configurations
``q`` (2, dof) in the skeleton's units, and the HUD fields of that instant (phase, round, score,
attack, progress, lock time, tangles, players…; ``HUD_FIELDS``). Frames come at the snapshot rate
(30 Hz by default) and are grouped in *chunks* of about one second (one flush of the writer).

Quantisation (the stated resolution of every stored pose):

* root translation (``root_x``, ``root_y``, ``root_z``): int16 millimetres (±32.767 m; the arena is
  ±4 m), so an error ≤ 0.5 mm;
* every angle (root yaw/pitch/roll and the joints): int16 steps of 2π/65536 rad (≈ 0.0055°), wrapping
  at ±π, so an error ≤ π/65536 ≈ 4.8e-5 rad — about 0.05 mm at the end of a 1 m limb. A decoded yaw
  lies in [−π, π): equal modulo 2π to the one sent.

Each chunk stores its first frame's integers and then the frame-to-frame differences (modulo 2¹⁶,
so a wrap costs nothing): a body that moves little gives small numbers. They are laid out for
zlib: ordered by wrestler and dof, then time (one dof's differences side by side), zigzag-mapped
(0, −1, 1, −2 … → 0, 1, 2, 3 …, so small either way means a high byte of 0) and split into a plane
of low bytes followed by a plane of high bytes — 19 % smaller than the plain int16 array on the
benchmark's match. The chunk blob is ``zlib(msgpack({"format", "ticks", "dof", "q", "hud"}))``.
Measured: ``make bench BENCH_ARGS="--only replay"`` (bytes per match-minute).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import msgpack
import numpy as np

#: The configuration entries stored in millimetres (the others are angles).
LINEAR_DOFS = ("root_x", "root_y", "root_z")
POSITION_STEP_M = 0.001
ANGLE_STEP_RAD = 2 * math.pi / 65536
#: The snapshot fields kept per frame for the HUD of that time (the poses travel separately).
HUD_FIELDS = ("clock", "phase", "paused", "round", "round_left", "countdown", "score", "escapes", "attacker", "move",
              "ik", "progress", "lock", "node", "tangles", "drags", "players")
#: zlib level of the chunks: 6 packs within a few per cent of 9 at a third of the time.
ZLIB_LEVEL = 6
CHUNK_FORMAT = 1


class ReplayFormatError(ValueError):
    """A stored chunk cannot be decoded (damaged, or written by an unknown format)."""


@dataclass(frozen=True)
class Frame:
    """One recorded instant: server ``tick``, ``q`` (2, dof) float64 by seat, the HUD fields."""

    tick: int
    q: np.ndarray
    hud: dict


class Quantiser:
    """Configurations ↔ int16 at the resolutions above, for one skeleton's dof layout."""

    def __init__(self, dof_names: Sequence[str]) -> None:
        self.dof = len(dof_names)
        step = np.full(self.dof, ANGLE_STEP_RAD)
        linear = np.array([name in LINEAR_DOFS for name in dof_names])
        step[linear] = POSITION_STEP_M
        self.step = step
        self.linear = linear

    def encode(self, q: np.ndarray) -> np.ndarray:
        """(…, dof) configurations → (…, dof) int16. Translations saturate at ±32.767 m; angles wrap."""
        steps = np.rint(np.asarray(q, np.float64) / self.step)
        steps = np.where(self.linear, np.clip(steps, -32768, 32767), steps)
        return (steps.astype(np.int64) & 0xFFFF).astype(np.uint16).view(np.int16)

    def decode(self, codes: np.ndarray) -> np.ndarray:
        """(…, dof) int16 → configurations, float64 (angles in [−π, π))."""
        return codes.astype(np.float64) * self.step


def encode_chunk(quantiser: Quantiser, frames: Sequence[Frame]) -> bytes:
    """``frames`` (at least one) as one compressed chunk blob."""
    codes = quantiser.encode(np.stack([f.q for f in frames])).view(np.uint16)  # (n, 2, dof)
    deltas = codes.copy()
    # Frame-to-frame differences, wrapping modulo 2^16 (uint16 arithmetic): decoded by a cumulative sum.
    deltas[1:] = codes[1:] - codes[:-1]
    body = {"format": CHUNK_FORMAT, "ticks": [f.tick for f in frames], "q": _planes(deltas),
            "dof": quantiser.dof, "hud": [f.hud for f in frames]}
    return zlib.compress(msgpack.packb(body, use_bin_type=True), ZLIB_LEVEL)


def decode_chunk(quantiser: Quantiser, blob: bytes) -> list[Frame]:
    """A chunk blob back to its frames (poses within the quantisation above). Raises ``ReplayFormatError``."""
    try:
        body = msgpack.unpackb(zlib.decompress(blob), raw=False)
        ticks, hud = body["ticks"], body["hud"]
        if body.get("format") != CHUNK_FORMAT or body.get("dof") != quantiser.dof:
            raise ReplayFormatError(f"chunk format {body.get('format')!r} with {body.get('dof')!r} dofs: this server "
                                    f"reads format {CHUNK_FORMAT} with {quantiser.dof}")
        deltas = _unplanes(body["q"], len(ticks), quantiser.dof)
    except (zlib.error, msgpack.UnpackException, ValueError, KeyError, TypeError) as exc:
        if isinstance(exc, ReplayFormatError):
            raise
        raise ReplayFormatError(f"a stored chunk cannot be decoded: {exc}") from exc
    codes = np.cumsum(deltas, axis=0, dtype=np.uint16).view(np.int16)
    q = quantiser.decode(codes)
    return [Frame(int(t), q[k], h) for k, (t, h) in enumerate(zip(ticks, hud, strict=True))]


def _planes(deltas: np.ndarray) -> bytes:
    """(n, 2, dof) uint16 differences → zigzag, (wrestler, dof, time) order, low-byte plane + high-byte plane."""
    d = np.ascontiguousarray(deltas.transpose(1, 2, 0)).view(np.int16)
    zigzag = ((d.astype(np.int32) << 1) ^ (d.astype(np.int32) >> 15)).astype(np.uint16)  # sign into bit 0
    return (zigzag & 0xFF).astype(np.uint8).tobytes() + (zigzag >> 8).astype(np.uint8).tobytes()


def _unplanes(data: bytes, n: int, dof: int) -> np.ndarray:
    """``_planes``'s inverse: (n, 2, dof) uint16 differences. ValueError for a wrong length."""
    planes = np.frombuffer(data, np.uint8)
    if planes.size != 2 * n * 2 * dof:
        raise ValueError(f"{planes.size} pose bytes for {n} frames of {dof} dofs")
    half = planes.size // 2
    zigzag = planes[:half].astype(np.uint16) | (planes[half:].astype(np.uint16) << 8)
    d = (zigzag >> 1) ^ (np.uint16(0) - (zigzag & 1))  # back from zigzag, modulo 2^16
    return np.ascontiguousarray(d.reshape(2, dof, n).transpose(2, 0, 1))
