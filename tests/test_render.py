"""``topowrestle render``: a move's simulated hold drawn from the front, the side and above, to PNG.

The PNGs are read back with a decoder written here from the PNG specification (signature, chunk
CRCs, IHDR, zlib stream, per-row filter bytes), so the test checks the file a browser or image viewer
would get, not the renderer's own arrays."""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from topowrestle.control.moves import MOVES_DIR
from topowrestle.render import IMAGE_SIZE, MARGIN, PANEL, TITLE_H, contact_sheet, write_png


def read_png(path: Path) -> np.ndarray:
    """Decode an 8-bit truecolour, non-interlaced PNG whose rows use filter 0: (H, W, 3) uint8."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    pos, chunks = 8, []
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert crc == zlib.crc32(kind + body), f"bad CRC in {kind!r}"
        chunks.append((kind, body))
        pos += 12 + length
    assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
    w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    assert (depth, colour, interlace) == (8, 2, 0)
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    rows = np.frombuffer(raw, np.uint8).reshape(h, 1 + 3 * w)
    assert not rows[:, 0].any(), "rows use a filter this reader does not undo"
    return rows[:, 1:].reshape(h, w, 3)


def colour_pixels(image: np.ndarray) -> tuple[int, int]:
    """Pixels shaded in the attacker's (red) and the defender's (blue) colour."""
    r, g, b = (image[..., k].astype(int) for k in range(3))
    red = (r > 60) & (2 * r > 3 * g) & (2 * r > 3 * b)
    blue = (b > 60) & (2 * b > 3 * r) & (10 * b > 13 * g)
    return int(red.sum()), int(blue.sum())


def run(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "topowrestle", "render", *argv], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


@pytest.mark.process
@pytest.mark.slow
def test_render_writes_three_views_of_both_wrestlers(tmp_path):
    proc = run("--move", "front_bear_hug", "--ticks", "60", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    image = read_png(tmp_path / "front_bear_hug.png")  # the default name, in the working directory
    assert (image.shape[1], image.shape[0]) == IMAGE_SIZE
    for k in range(3):  # every view shows both bodies, each a sizeable area (capsules, not specks)
        x0 = MARGIN + k * (PANEL[0] + MARGIN)
        red, blue = colour_pixels(image[TITLE_H:TITLE_H + PANEL[1], x0:x0 + PANEL[0]])
        assert red > 1000 and blue > 1000, f"view {k}: {red} attacker and {blue} defender pixels"
    # A move file from anywhere, named freely, renders under its own move's name to --out.
    variant = tmp_path / "variants" / "my_hug.json"
    variant.parent.mkdir()
    shutil.copy(MOVES_DIR / "rear_bear_hug.json", variant)
    proc = run("--move", str(variant), "--ticks", "60", "--out", str(tmp_path / "v.png"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("rear_bear_hug:")
    assert not np.array_equal(read_png(tmp_path / "v.png"), image)  # another hold, another picture


@pytest.mark.process
def test_render_refuses_an_unknown_move_or_an_unwritable_place_clearly(tmp_path):
    proc = run("--move", "flying_armbar", cwd=tmp_path)
    assert proc.returncode == 2
    assert "unknown move 'flying_armbar'" in proc.stderr and "rear_choke" in proc.stderr
    proc = run("--move", "rear_choke", "--out", str(tmp_path / "nowhere" / "x.png"), cwd=tmp_path)
    assert proc.returncode == 2 and "no directory" in proc.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.unit
def test_png_writer_and_contact_sheet_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    pictures = [rng.integers(0, 256, (40, 60, 3), dtype=np.uint8) for _ in range(5)]
    write_png(tmp_path / "one.png", pictures[0])
    assert np.array_equal(read_png(tmp_path / "one.png"), pictures[0])
    sheet = contact_sheet(pictures, columns=3, shrink=2)
    assert sheet.shape == (2 * (20 + MARGIN) + MARGIN, 3 * (30 + MARGIN) + MARGIN, 3)
    top_left = pictures[0].reshape(20, 2, 30, 2, 3).mean(axis=(1, 3))
    assert np.abs(sheet[MARGIN:MARGIN + 20, MARGIN:MARGIN + 30].astype(float) - top_left).max() <= 0.5
