"""Pictures of a hold: front, side and top views of both wrestlers' capsules, written to PNG.

``topowrestle render --move NAME|PATH`` simulates the move against an idle defender with the same
headless scenario as ``topowrestle sim`` (:func:`topowrestle.control.simulate.run_scenario`) and
draws the final poses; ``scripts/render-holds.py`` does it for every built-in move into
``docs/holds/``.

Why a renderer of our own (numpy only) rather than matplotlib or three.js in Chromium: a picture is a
few thousand shaded spheres and some lines, which numpy draws in about a second with no new
dependency to pin, no browser to start and no GPU, driver or font variance — the same poses always
give the same bytes, so regenerating the pictures changes only those whose holds changed. The cost
is that this is not pixel-for-pixel what a player sees in the web client (which draws the same
capsules from the same ``shared/skeleton.json``, with perspective and lighting of its own).

How: each view is an orthographic projection onto a camera basis (right r, up u, toward the viewer
b) fixed to the defender's heading: *front* looks at the defender's chest (its left on the image's
right), *side* looks at its left side (it faces the image's left), *top* looks down (its front up).
Each capsule (segment with radius, metres) is drawn as spheres spaced a third of its radius apart
along its axis; a sphere fills the pixels of its disc with the depth of its near surface and a
Lambert shade of its normal, through one depth buffer per view, so nearer parts hide farther ones.
Outlines mark depth steps > 3 cm and body changes, so overlapping limbs of one colour stay
distinct. A grid with 25 cm spacing (``GRID_M``) lies behind the bodies: the floor in the top view,
heights and distances in the two elevations (the floor line, z = 0, drawn thicker).

Text is drawn with a 5×7 bitmap font kept here (upper case, digits and a little punctuation).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.moves import Move
from topowrestle.control.simulate import idle_hold

#: Pixels per metre (every picture uses the same scale so they compare).
PX_PER_M = 170.0
#: One view's panel, pixels (width, height): 2.47 m × 2.47 m.
PANEL = (420, 420)
MARGIN = 10
TITLE_H = 56
#: The picture's size, pixels (width, height).
IMAGE_SIZE = (3 * PANEL[0] + 4 * MARGIN, TITLE_H + PANEL[1] + MARGIN)
#: Floor / height grid spacing, metres.
GRID_M = 0.25
#: Base colours (RGB 0..255): attacker red, defender blue.
ATTACKER_RGB = (214, 72, 52)
DEFENDER_RGB = (52, 104, 214)
BACKGROUND_RGB = (250, 250, 246)
GRID_RGB = (214, 214, 206)
FLOOR_RGB = (120, 120, 112)
TEXT_RGB = (30, 30, 30)
#: Light direction in camera coordinates (right, up, toward the viewer), normalised below.
LIGHT = np.array([-0.4, 0.6, 0.7])
LIGHT = LIGHT / np.linalg.norm(LIGHT)
#: Depth step (metres) that draws an outline between neighbouring pixels.
EDGE_DEPTH_M = 0.03

VIEWS = ("front", "side", "top")
VIEW_LABELS = {"front": "FRONT (FACING THE DEFENDER)", "side": "SIDE (DEFENDER'S LEFT)",
               "top": "TOP (DEFENDER FACES UP)"}


def render_hold(skeleton: Skeleton, move: Move, ticks: int = 600, dt: float = 1 / 60,
                move_path: str | None = None) -> np.ndarray:
    """Simulate ``move`` against an idle defender for ``ticks`` ticks (``simulate.idle_hold``, the ``sim``
    command's scenario) and draw both wrestlers' final poses: (H, W, 3) uint8, size ``IMAGE_SIZE``."""
    result = idle_hold(skeleton, move, ticks, dt, move_path)
    q_att, q_def = (np.asarray(q, float) for q in result.records[-1]["q"])
    subtitle = f"{move.name}: {ticks} ticks ({ticks * dt:.1f} s) against an idle defender"
    return render_views(skeleton, q_att, q_def, move.display_name, subtitle)


def view_basis(view: str, heading: float) -> np.ndarray:
    """Camera basis rows (right, up, toward the viewer), (3, 3) world unit vectors, for a view fixed to
    the defender's heading (radians about +z, 0 = facing +x)."""
    f = np.array([np.cos(heading), np.sin(heading), 0.0])  # defender's forward
    left = np.array([-np.sin(heading), np.cos(heading), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    toward, up = {"front": (f, z), "side": (left, z), "top": (z, f)}[view]
    return np.stack([np.cross(up, toward), up, toward])


def render_views(skeleton: Skeleton, q_attacker: np.ndarray, q_defender: np.ndarray,
                 title: str, subtitle: str = "") -> np.ndarray:
    """The picture of two configurations ((dof,) each): (H, W, 3) uint8 RGB, size ``IMAGE_SIZE``."""
    width, height = IMAGE_SIZE
    image = np.empty((height, width, 3), np.uint8)
    image[:] = BACKGROUND_RGB
    bodies = [skeleton.segments(q_attacker), skeleton.segments(q_defender)]  # (n_segments, 2, 3) each
    heading = float(q_defender[skeleton.dof_names.index("root_yaw")])
    for i, view in enumerate(VIEWS):
        x0 = MARGIN + i * (PANEL[0] + MARGIN)
        panel = _render_panel(skeleton, bodies, view_basis(view, heading), elevation=view != "top")
        image[TITLE_H:TITLE_H + PANEL[1], x0:x0 + PANEL[0]] = panel
        draw_text(image, VIEW_LABELS[view], x0 + 6, TITLE_H + 6, scale=2)
    draw_text(image, title, MARGIN, 8, scale=3)
    draw_text(image, subtitle, MARGIN, 8 + 7 * 3 + 6, scale=2)
    # The legend, right-aligned in the title strip.
    x = width - MARGIN
    for name, rgb in (("DEFENDER", DEFENDER_RGB), ("ATTACKER", ATTACKER_RGB)):
        x -= text_width(name, 2)
        draw_text(image, name, x, 14, scale=2)
        x -= 22
        image[12:30, x:x + 18] = rgb
        x -= 18
    return image


def _render_panel(skeleton: Skeleton, bodies: Sequence[np.ndarray], basis: np.ndarray, elevation: bool) -> np.ndarray:
    w, h = PANEL
    rgb = np.empty((h, w, 3), np.float64)
    rgb[:] = BACKGROUND_RGB
    depth = np.full((h, w), -np.inf)
    owner = np.full((h, w), -1, np.int16)
    # Screen coordinates (metres) of the panel's centre: the bodies' middle across, and in the
    # elevations the floor a little above the bottom edge (so every picture has its floor at one place).
    cam = [b.reshape(-1, 3) @ basis.T for b in bodies]  # (2 n_segments, 3) (right, up, toward)
    pts = np.concatenate(cam)
    centre_r = 0.5 * (pts[:, 0].min() + pts[:, 0].max())
    centre_u = (h / 2 - 24) / PX_PER_M if elevation else 0.5 * (pts[:, 1].min() + pts[:, 1].max())

    def to_px(r: np.ndarray | float, u: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        return (np.asarray(r) - centre_r) * PX_PER_M + w / 2, h / 2 - (np.asarray(u) - centre_u) * PX_PER_M

    _draw_grid(rgb, to_px, centre_r, centre_u, elevation)
    for body_id, (segments, shade) in enumerate(zip(cam, (ATTACKER_RGB, DEFENDER_RGB), strict=True)):
        segs = segments.reshape(-1, 2, 3)
        for (a, b), radius in zip(segs, skeleton.radii, strict=True):
            n = max(2, int(np.ceil(np.linalg.norm(b - a) / (radius / 3))) + 1)
            for c in a + np.linspace(0.0, 1.0, n)[:, None] * (b - a):
                _splat_sphere(rgb, depth, owner, to_px, c, float(radius), np.asarray(shade, float), body_id)
    # Outlines: a depth step or a change of body between 4-neighbours.
    edge = np.zeros((h, w), bool)
    finite = np.where(np.isfinite(depth), depth, -1e3)
    for axis in (0, 1):
        step = (np.abs(np.diff(finite, axis=axis)) > EDGE_DEPTH_M) | (np.diff(owner, axis=axis) != 0)
        if axis == 0:
            edge[1:] |= step
        else:
            edge[:, 1:] |= step
    rgb[edge & (owner >= 0)] *= 0.35
    return np.clip(rgb, 0, 255).astype(np.uint8)


def _splat_sphere(rgb: np.ndarray, depth: np.ndarray, owner: np.ndarray, to_px, centre: np.ndarray,
                  radius: float, colour: np.ndarray, body_id: int) -> None:
    h, w = depth.shape
    px, py = to_px(centre[0], centre[1])
    rp = radius * PX_PER_M
    x0, x1 = max(0, int(px - rp)), min(w, int(px + rp) + 2)
    y0, y1 = max(0, int(py - rp)), min(h, int(py + rp) + 2)
    if x0 >= x1 or y0 >= y1:
        return
    xs, ys = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
    dx, dy = (xs - px) / rp, (py - ys) / rp  # unit-sphere coordinates, right and up
    rr = dx * dx + dy * dy
    inside = rr < 1.0
    dz = np.sqrt(np.where(inside, 1.0 - rr, 0.0))
    d = centre[2] + dz * radius  # the near surface's depth, metres toward the viewer
    region = depth[y0:y1, x0:x1]
    nearer = inside & (d > region)
    if not nearer.any():
        return
    lambert = np.clip(dx * LIGHT[0] + dy * LIGHT[1] + dz * LIGHT[2], 0.0, 1.0)
    region[nearer] = d[nearer]
    owner[y0:y1, x0:x1][nearer] = body_id
    rgb[y0:y1, x0:x1][nearer] = colour * (0.45 + 0.6 * lambert[nearer])[:, None]


def _draw_grid(rgb: np.ndarray, to_px, centre_r: float, centre_u: float, elevation: bool) -> None:
    h, w = rgb.shape[:2]
    half_r, half_u = w / 2 / PX_PER_M, h / 2 / PX_PER_M
    for k in range(int(np.floor((centre_r - half_r) / GRID_M)), int(np.ceil((centre_r + half_r) / GRID_M)) + 1):
        x = round(float(to_px(k * GRID_M, 0.0)[0]))
        if 0 <= x < w:
            rgb[:, x] = GRID_RGB
    for k in range(int(np.floor((centre_u - half_u) / GRID_M)), int(np.ceil((centre_u + half_u) / GRID_M)) + 1):
        y = round(float(to_px(0.0, k * GRID_M)[1]))
        if 0 <= y < h:
            rgb[y, :] = GRID_RGB
    if elevation:  # the floor: z = 0 is the screen's up coordinate 0 (up = world +z)
        y = round(float(to_px(0.0, 0.0)[1]))
        rgb[y + 2:, :] = np.asarray(BACKGROUND_RGB) * 0.93
        rgb[max(0, y - 1):y + 2, :] = FLOOR_RGB
    draw_text(rgb, "GRID 25 CM", w - text_width("GRID 25 CM", 1) - 6, h - 12, scale=1, rgb=FLOOR_RGB)


def contact_sheet(images: Sequence[np.ndarray], columns: int = 3, shrink: int = 2) -> np.ndarray:
    """Tile pictures ((H, W, 3) uint8, all one size), each shrunk by ``shrink`` (box average), into
    rows of ``columns`` with a margin between: (rows·(H/shrink + m) + m, columns·(W/shrink + m) + m, 3)."""
    h, w = images[0].shape[0] // shrink, images[0].shape[1] // shrink
    rows = -(-len(images) // columns)
    sheet = np.empty((rows * (h + MARGIN) + MARGIN, columns * (w + MARGIN) + MARGIN, 3), np.uint8)
    sheet[:] = (225, 225, 218)
    for k, img in enumerate(images):
        small = img[:h * shrink, :w * shrink].reshape(h, shrink, w, shrink, 3).mean(axis=(1, 3))
        y, x = MARGIN + (k // columns) * (h + MARGIN), MARGIN + (k % columns) * (w + MARGIN)
        sheet[y:y + h, x:x + w] = np.round(small).astype(np.uint8)
    return sheet


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 RGB array as an 8-bit truecolour PNG (no filtering, zlib level 9)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    h, w, channels = image.shape
    if channels != 3:
        raise ValueError(f"write_png takes (H, W, 3) RGB, got {image.shape}")
    raw = np.concatenate([np.zeros((h, 1), np.uint8), image.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


# --- text ------------------------------------------------------------------------------------------

# 5×7 glyphs, one string per row, '#' = ink.
_GLYPHS: dict[str, tuple[str, ...]] = {
    "A": (".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "B": ("####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."),
    "C": (".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."),
    "D": ("####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."),
    "E": ("#####", "#....", "#....", "####.", "#....", "#....", "#####"),
    "F": ("#####", "#....", "#....", "####.", "#....", "#....", "#...."),
    "G": (".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"),
    "H": ("#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"),
    "I": (".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "J": ("..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."),
    "K": ("#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"),
    "L": ("#....", "#....", "#....", "#....", "#....", "#....", "#####"),
    "M": ("#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"),
    "N": ("#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"),
    "O": (".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "P": ("####.", "#...#", "#...#", "####.", "#....", "#....", "#...."),
    "Q": (".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"),
    "R": ("####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"),
    "S": (".####", "#....", "#....", ".###.", "....#", "....#", "####."),
    "T": ("#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."),
    "U": ("#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."),
    "V": ("#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."),
    "W": ("#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."),
    "X": ("#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"),
    "Y": ("#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."),
    "Z": ("#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"),
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("####.", "....#", "....#", ".###.", "....#", "....#", "####."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": (".###.", "#....", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "....#", ".###."),
    " ": (".....",) * 7,
    "-": (".....", ".....", ".....", "#####", ".....", ".....", "....."),
    "_": (".....", ".....", ".....", ".....", ".....", ".....", "#####"),
    ".": (".....", ".....", ".....", ".....", ".....", ".##..", ".##.."),
    ",": (".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."),
    ":": (".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."),
    "'": ("..#..", "..#..", ".#...", ".....", ".....", ".....", "....."),
    "(": ("...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."),
    ")": (".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."),
    "/": (".....", "....#", "...#.", "..#..", ".#...", "#....", "....."),
    "=": (".....", ".....", "#####", ".....", "#####", ".....", "....."),
    "+": (".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."),
    "?": (".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."),
}
_UNKNOWN = _GLYPHS["?"]


def text_width(text: str, scale: int) -> int:
    """Width in pixels of ``text`` drawn at ``scale`` (6·scale per character, the last gap included)."""
    return 6 * scale * len(text)


def draw_text(image: np.ndarray, text: str, x: int, y: int, scale: int = 2,
              rgb: Sequence[int] = TEXT_RGB) -> None:
    """Draw ``text`` (upper-cased; characters without a glyph show as '?') with its top-left corner at
    pixel (x, y), clipped to the image; each font pixel is a scale × scale block."""
    h, w = image.shape[:2]
    for k, ch in enumerate(text.upper()):
        glyph = _GLYPHS.get(ch, _UNKNOWN)
        for row, bits in enumerate(glyph):
            for col, bit in enumerate(bits):
                if bit == "#":
                    px, py = x + (6 * k + col) * scale, y + row * scale
                    if 0 <= px < w and 0 <= py < h:
                        image[py:py + scale, px:px + scale] = rgb
