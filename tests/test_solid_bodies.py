"""Solid bodies in free play: two players walking straight into each other — forwards, backwards,
sideways, from eight directions, for 5 s at the top walking speed — never overlap by more than 1 cm.

Walking stops at contact (``Duel._stop_at_contact``, docs/control.md): the clearance is recomputed
here from what the clients see, the snapshots' capsule segments and the skeleton's radii."""

import math

import numpy as np
import pytest

from topowrestle.bots.client import poses
from topowrestle.control.geometry import segment_distances
from topowrestle.match import Settings, build_logic
from topowrestle.match.headless import HeadlessMatch
from topowrestle.match.intents import Walk

pytestmark = [pytest.mark.unit, pytest.mark.slow]


@pytest.fixture(scope="module")
def logic():
    return build_logic(Settings(countdown_s=0.5))


def clearance(segments: np.ndarray, radii: np.ndarray) -> float:
    """The smallest capsule clearance (m) between the two bodies of one snapshot (segments (2, n, 2, 3))."""
    a, b = segments
    d = segment_distances(a[:, None, 0], a[:, None, 1], b[None, :, 0], b[None, :, 1]).distance
    return float((d - radii[:, None] - radii[None, :]).min())


@pytest.mark.parametrize("direction", [k * math.pi / 4 for k in range(8)])
def test_two_players_walking_into_each_other_never_overlap_by_more_than_a_centimetre(logic, direction):
    skeleton, settings = logic.skeleton, logic.settings
    m = HeadlessMatch(logic)
    m.start()
    # Seat 0 faces +x and walks (forwards, backwards or sideways in its own frame) at seat 1, which stands
    # 1.2 m away in ``direction`` facing it and walks straight ahead.
    m.place(skeleton.placed(0.0, 0.0, 0.0),
            skeleton.placed(1.2 * math.cos(direction), 1.2 * math.sin(direction), direction + math.pi))
    speed = settings.max_walk_speed
    toward = Walk(speed * math.cos(direction), speed * math.sin(direction), 0.0)
    seen = len(m.sent)
    m.run(int(5 * settings.tick_hz), each=lambda s: [(0, toward), (1, Walk(speed, 0.0, 0.0))])
    dof = skeleton.dof
    snapshots = [o.payload for o in m.sent[seen:] if o.kind == "snapshot" and o.to == 0]
    assert len(snapshots) >= 5 * settings.snapshot_hz - 2
    worst = min(clearance(poses(s, skeleton.n_segments, dof).segments, skeleton.radii) for s in snapshots)
    closest = min(math.dist(poses(s, skeleton.n_segments, dof).q[0][:2], poses(s, skeleton.n_segments, dof).q[1][:2])
                  for s in snapshots)
    assert closest < 0.6, "they did walk up to each other"
    assert worst >= -0.01, f"overlap of {-worst * 100:.1f} cm"
