"""Headless scenarios: a move against a scripted defender, measured every tick (``topowrestle sim``).

A defender script is a list of timed drags (JSON, documented in ``shared/moves/README.md``)::

    {"format": 1, "drags": [{"segment": "pelvis_l", "fraction": 0.0, "start": 0.5, "duration": 0.4,
                             "offset": [0.0, 0.0, -0.45], "hold": 10.0}]}

Each drag grabs the point at ``fraction`` along ``segment`` at time ``start`` (s) and pulls it toward
its position then plus ``offset`` (world metres), reached linearly over ``duration`` seconds and held
for ``hold`` seconds more. ``idle`` is the empty script; ``kneel`` drops to the knees (the paper's
escape); ``dive`` dives forward out of a neck hold from behind (``placement.DIVE_DRAGS``).

A record (``--record FILE``) is JSON: ``{"format": "topowrestle-record", "version": 1, "dt": s,
"dof_names": [...42], "move": name, "move_path": the move file's absolute path or null (a built-in
move given by name), "ticks": [{"tick": k, "time": s, "attacker": 0|1,
"q": [[42 floats], [42 floats]]}, ...]}`` — wrestler 0 is the attacker, wrestler 1 the defender;
tick 0 is the start placement.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.duel import Duel
from topowrestle.control.geometry import segment_distance_rows, segment_distances, self_clearance_pairs
from topowrestle.control.moves import Move
from topowrestle.control.placement import DIVE_DRAGS, KNEEL_DRAGS, KNEEL_SECONDS
from topowrestle.control.qp import DEFAULT_SOLVER
from topowrestle.control.tasks import tangle_block
from topowrestle.topology import topology_coordinates

SCRIPT_FORMAT = 1


class ScriptError(ValueError):
    """A defender script is invalid."""


@dataclass(frozen=True)
class ScriptedDrag:
    segment: int
    fraction: float
    start: float
    duration: float
    offset: np.ndarray
    hold: float


def kneel_script(skeleton: Skeleton, react_at: float, duration: float = KNEEL_SECONDS) -> list[ScriptedDrag]:
    """The paper's escape from a rear choke (§4.4): at ``react_at`` seconds drop quickly to the knees,
    ducking the head forward and down out of the attacker's arm (``placement.KNEEL_DRAGS``: pelvis
    −0.5 m, head −0.75 m). The defender of a scenario stands at the origin facing +x, so its root
    frame's offsets are world offsets."""
    return [ScriptedDrag(skeleton.segment_index[segment], fraction, react_at, duration, np.array(offset), 1e9)
            for segment, fraction, offset in KNEEL_DRAGS]


def dive_script(skeleton: Skeleton, react_at: float, duration: float = KNEEL_SECONDS) -> list[ScriptedDrag]:
    """The escape from a hold round the neck taken from behind: at ``react_at`` seconds dive forward out
    of it, away from the attacker (``placement.DIVE_DRAGS``: the pelvis 0.45 m forward and 0.5 m down, the head
    0.85 m forward and down) — the escaping bot's, where kneeling straight down is wrapped again."""
    return [ScriptedDrag(skeleton.segment_index[segment], fraction, react_at, duration, np.array(offset), 1e9)
            for segment, fraction, offset in DIVE_DRAGS]


def parse_script(data: dict, skeleton: Skeleton) -> list[ScriptedDrag]:
    """Validate a defender drag script (decoded JSON)."""
    if not isinstance(data, dict) or data.get("format") != SCRIPT_FORMAT or not isinstance(data.get("drags"), list):
        raise ScriptError(f'a drag script is {{"format": {SCRIPT_FORMAT}, "drags": [...]}}')
    drags = []
    for k, raw in enumerate(data["drags"]):
        try:
            segment = skeleton.segment_index[raw["segment"]]
            values = [float(raw[key]) for key in ("fraction", "start", "duration", "hold")]
            offset = np.array(raw["offset"], float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ScriptError(f"drags[{k}]: needs segment (a segment name), fraction, start, duration, hold "
                              f"and offset [x, y, z]: {exc!r}") from exc
        if offset.shape != (3,) or not np.all(np.isfinite(offset)) or not all(map(math.isfinite, values)):
            raise ScriptError(f"drags[{k}]: offset must be three finite numbers and times finite")
        fraction, start, duration, hold = values
        if not 0 <= fraction <= 1 or start < 0 or duration <= 0 or hold < 0:
            raise ScriptError(f"drags[{k}]: fraction in [0, 1], start ≥ 0, duration > 0, hold ≥ 0")
        drags.append(ScriptedDrag(segment, fraction, start, duration, offset, hold))
    return drags


def load_script(path: Path, skeleton: Skeleton) -> list[ScriptedDrag]:
    try:
        return parse_script(json.loads(Path(path).read_text()), skeleton)
    except (OSError, json.JSONDecodeError) as exc:
        raise ScriptError(f"cannot read drag script {path}: {exc}") from exc


@dataclass
class ScenarioResult:
    """Measurements of a scenario; per-tick arrays have one entry per tick (after the tick)."""

    move: str
    dt: float
    ticks: int
    writhe: dict[str, np.ndarray]  # tangle label → (ticks,) measured writhe
    coordinates: dict[str, dict]  # tangle label → final measured vs target
    max_abs_T: np.ndarray
    max_jump: np.ndarray  # largest |T_ij(k) − T_ij(k−1)| over all pairs
    min_clearance: np.ndarray  # metres, capsule surfaces of the two bodies
    min_self_clearance: np.ndarray  # (ticks, 2) metres, each wrestler's own non-adjacent capsules
    min_floor: np.ndarray  # metres, lowest capsule surface of either body
    joint_violation: np.ndarray  # radians beyond a joint limit (0 when inside)
    finite: bool
    failures: int
    tick_seconds: np.ndarray
    records: list[dict] = field(default_factory=list)
    events: list[tuple[int, str]] = field(default_factory=list)  # (tick, event): ``ends``'s verdicts
    move_path: str | None = None  # the move file run (``sim --move PATH``); None for a built-in move by name

    def summary(self) -> dict:
        ms = self.tick_seconds * 1e3
        return {
            "move": self.move,
            "move_path": self.move_path,
            "ticks": self.ticks,
            "simulated_seconds": round(self.ticks * self.dt, 3),
            "tangles": self.coordinates,
            "min_clearance_m": float(self.min_clearance.min()),
            "min_self_clearance_m": [float(v) for v in self.min_self_clearance.min(axis=0)],
            "max_abs_T": float(self.max_abs_T.max()),
            "max_T_jump_per_tick": float(self.max_jump.max()),
            "lowest_point_m": float(self.min_floor.min()),
            "max_joint_violation_rad": float(self.joint_violation.max()),
            "all_finite": self.finite,
            "solver_failures": self.failures,
            "events": [{"tick": k, "event": e} for k, e in self.events],
            "tick_ms": {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())},
        }


def self_clearance(skeleton: Skeleton, segments: np.ndarray) -> float:
    """The smallest clearance (metres, negative: overlap) between one body's own capsules over the
    pairs that must stay apart (``geometry.self_clearance_pairs``); ``segments`` (n, 2, 3)."""
    i, j = self_clearance_pairs(skeleton)
    dist = segment_distance_rows(segments[i, 0], segments[i, 1], segments[j, 0], segments[j, 1]).distance
    return float((dist - skeleton.radii[i] - skeleton.radii[j]).min())


def tangle_label(tangle) -> str:
    return f"{tangle.attacker_chain}:{tangle.defender_chain}"


def start_configurations(skeleton: Skeleton, move: Move) -> tuple[np.ndarray, np.ndarray]:
    """Defender at the origin facing +x; attacker placed per the move's start relation."""
    q_def = skeleton.neutral()
    x, y, heading = move.start.attacker_root(q_def[:2], q_def[3])
    return skeleton.placed(x, y, heading), q_def


def run_scenario(skeleton: Skeleton, move: Move, script: list[ScriptedDrag], ticks: int, dt: float = 1 / 60,
                 solver: str = DEFAULT_SOLVER, record: bool = False,
                 on_progress: Callable[[int, int], None] | None = None,
                 ends: Callable[[float, float], str | None] | None = None, yielding: bool = True,
                 move_path: str | None = None) -> ScenarioResult:
    """Run ``move`` from its start placement against a scripted defender for ``ticks`` ticks.

    ``on_progress(tick, ticks)`` is called every 30 ticks (feedback for long runs). ``ends(progress,
    seconds)`` is the caller's rule for the attack (the Duel has none): called after every tick with the
    attack's progress (0..1) and the simulated time, a name it returns is recorded as an event and ends
    the attack (the attacker stops tracking); None, or no ``ends``: the attack goes on. ``yielding``
    False makes the defender rigid (``Duel``; yielding is the default). ``move_path`` (optional) names
    the file the move came from, for the report and the record."""
    q_att, q_def = start_configurations(skeleton, move)
    duel = Duel(skeleton, q_att, q_def, dt=dt, solver=solver, yielding=yielding)
    duel.set_roles(0, move)
    labels = [tangle_label(t) for t in move.tangles]
    writhe = {label: np.zeros(ticks) for label in labels}
    max_abs_T, max_jump = np.zeros(ticks), np.zeros(ticks)
    min_clearance, min_floor, joint_violation, tick_seconds = (np.zeros(ticks) for _ in range(4))
    min_self_clearance = np.zeros((ticks, 2))
    grabbed: dict[int, np.ndarray] = {}
    finite, records = True, []
    events: list[tuple[int, str]] = []
    radii = skeleton.radii
    previous_T = duel.pair.T.copy()
    if record:
        records.append({"tick": 0, "time": 0.0, "attacker": 0, "q": [duel.q(0).tolist(), duel.q(1).tolist()]})
    for k in range(ticks):
        now = k * dt
        for d, drag in enumerate(script):
            if drag.start <= now <= drag.start + drag.duration + drag.hold:
                seg = duel.body(1).segments[drag.segment]
                if d not in grabbed:
                    grabbed[d] = (1 - drag.fraction) * seg[0] + drag.fraction * seg[1]
                progress = min(1.0, (now - drag.start) / drag.duration)
                duel.set_drag(1, d, drag.segment, drag.fraction, grabbed[d] + progress * drag.offset)
            elif d in grabbed:
                duel.end_drag(1, d)
        t0 = time.perf_counter()
        report = duel.tick()
        tick_seconds[k] = time.perf_counter() - t0
        if ends is not None and report.progress is not None:
            verdict = ends(report.progress, (k + 1) * dt)
            if verdict is not None:
                events.append((k + 1, verdict))
                duel.set_roles(0, None)
        if on_progress is not None and (k + 1) % 30 == 0:
            on_progress(k + 1, ticks)

        pair = duel.pair
        T = pair.T
        for tangle, label in zip(move.tangles, labels, strict=True):
            writhe[label][k] = tangle_block(skeleton, T, tangle).sum()
        max_abs_T[k] = np.abs(T).max()
        max_jump[k] = np.abs(T - previous_T).max()
        previous_T = T.copy()
        a, b = pair.attacker.segments, pair.defender.segments
        dist = segment_distances(a[:, None, 0], a[:, None, 1], b[None, :, 0], b[None, :, 1]).distance
        min_clearance[k] = (dist - radii[:, None] - radii[None, :]).min()
        min_self_clearance[k] = self_clearance(skeleton, a), self_clearance(skeleton, b)
        min_floor[k] = min(skeleton.lowest_point(pair.attacker.pose), skeleton.lowest_point(pair.defender.pose))
        qs = np.stack([pair.attacker.q, pair.defender.q])
        joint_violation[k] = max(0.0, float(np.max(skeleton.lower - qs)), float(np.max(qs - skeleton.upper)))
        finite &= bool(np.all(np.isfinite(qs)) and np.all(np.isfinite(T)))
        if record:
            records.append({"tick": k + 1, "time": round((k + 1) * dt, 6), "attacker": 0,
                            "q": [duel.q(0).tolist(), duel.q(1).tolist()]})

    coordinates = {}
    for tangle, label in zip(move.tangles, labels, strict=True):
        measured = topology_coordinates(tangle_block(skeleton, duel.pair.T, tangle))
        coordinates[label] = {
            "writhe": round(measured.writhe, 4), "target_writhe": tangle.writhe,
            "center": [round(c, 4) for c in measured.center], "target_center": list(tangle.center),
            "density": round(measured.density, 4), "target_density": tangle.density,
        }
    failures = sum(w.failures for w in duel.wrestlers)
    return ScenarioResult(move.name, dt, ticks, writhe, coordinates, max_abs_T, max_jump, min_clearance,
                          min_self_clearance, min_floor, joint_violation, finite, failures, tick_seconds, records,
                          events, move_path)


def idle_hold(skeleton: Skeleton, move: Move, ticks: int = 600, dt: float = 1 / 60,
              move_path: str | None = None) -> ScenarioResult:
    """The move's hold against an idle defender, recorded (``records``: tick 0 … ``ticks``): the
    scenario ``topowrestle render`` draws and ``topowrestle shapes`` checks."""
    return run_scenario(skeleton, move, [], ticks, dt=dt, record=True, move_path=move_path)


def last_frames(result: ScenarioResult, seconds: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q_attacker, q_defender) of a recorded scenario's last ``seconds`` (at least its last tick)."""
    count = max(1, round(seconds / result.dt))
    return [(np.asarray(r["q"][0], float), np.asarray(r["q"][1], float)) for r in result.records[-count:]]


def write_record(path: Path, skeleton: Skeleton, result: ScenarioResult) -> None:
    """Write a scenario's per-tick configurations (format in this module's docstring)."""
    doc = {"format": "topowrestle-record", "version": 1, "dt": result.dt, "dof_names": list(skeleton.dof_names),
           "move": result.move, "move_path": result.move_path, "ticks": result.records}
    Path(path).write_text(json.dumps(doc))
