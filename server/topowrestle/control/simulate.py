"""Headless scenarios: a move against a scripted defender, measured every tick (``topowrestle sim``).

A defender script is a list of timed drags (JSON, documented in ``shared/moves/README.md``)::

    {"format": 1, "drags": [{"segment": "pelvis_l", "fraction": 0.0, "start": 0.5, "duration": 0.4,
                             "offset": [0.0, 0.0, -0.45], "hold": 10.0}]}

Each drag grabs the point at ``fraction`` along ``segment`` at time ``start`` (s) and pulls it toward
its position then plus ``offset`` (world metres), reached linearly over ``duration`` seconds and held
for ``hold`` seconds more. ``idle`` is the empty script; ``kneel`` drops the pelvis 0.45 m.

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
from topowrestle.control.geometry import segment_distances
from topowrestle.control.moves import Move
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


def kneel_script(skeleton: Skeleton, react_at: float, duration: float = 0.35) -> list[ScriptedDrag]:
    """The paper's escape from a rear choke (§4.4): at ``react_at`` seconds drop quickly to the knees,
    ducking the head forward and down out of the attacker's arm (pelvis −0.5 m, head −0.75 m).
    Offsets are world-frame: the defender of a scenario stands at the origin facing +x."""
    return [
        ScriptedDrag(skeleton.segment_index["pelvis_l"], 0.0, react_at, duration, np.array([0.15, 0.0, -0.5]), 1e9),
        ScriptedDrag(skeleton.segment_index["head"], 0.5, react_at, duration, np.array([0.45, 0.0, -0.75]), 1e9),
    ]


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
    min_floor: np.ndarray  # metres, lowest capsule surface of either body
    joint_violation: np.ndarray  # radians beyond a joint limit (0 when inside)
    finite: bool
    failures: int
    tick_seconds: np.ndarray
    records: list[dict] = field(default_factory=list)
    events: list[tuple[int, str]] = field(default_factory=list)  # (tick, event), e.g. "escaped"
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
            "max_abs_T": float(self.max_abs_T.max()),
            "max_T_jump_per_tick": float(self.max_jump.max()),
            "lowest_point_m": float(self.min_floor.min()),
            "max_joint_violation_rad": float(self.joint_violation.max()),
            "all_finite": self.finite,
            "solver_failures": self.failures,
            "events": [{"tick": k, "event": e} for k, e in self.events],
            "tick_ms": {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "max": float(ms.max())},
        }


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
                 move_path: str | None = None) -> ScenarioResult:
    """Run ``move`` from its start placement against a scripted defender for ``ticks`` ticks.

    ``move_path`` (optional) names the file the move came from, for the report and the record.
    ``on_progress(tick, ticks)`` is called every 30 ticks (feedback for long runs)."""
    q_att, q_def = start_configurations(skeleton, move)
    duel = Duel(skeleton, q_att, q_def, dt=dt, solver=solver)
    duel.set_roles(0, move)
    labels = [tangle_label(t) for t in move.tangles]
    writhe = {label: np.zeros(ticks) for label in labels}
    max_abs_T, max_jump = np.zeros(ticks), np.zeros(ticks)
    min_clearance, min_floor, joint_violation, tick_seconds = (np.zeros(ticks) for _ in range(4))
    grabbed: dict[int, np.ndarray] = {}
    finite, records, events = True, [], []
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
        events.extend((k + 1, e) for e in report.events)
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
                          min_floor, joint_violation, finite, failures, tick_seconds, records, events, move_path)


def write_record(path: Path, skeleton: Skeleton, result: ScenarioResult) -> None:
    """Write a scenario's per-tick configurations (format in this module's docstring)."""
    doc = {"format": "topowrestle-record", "version": 1, "dt": result.dt, "dof_names": list(skeleton.dof_names),
           "move": result.move, "move_path": result.move_path, "ticks": result.records}
    Path(path).write_text(json.dumps(doc))
