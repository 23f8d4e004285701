"""Posing a hold in the editor: both wrestlers' poses as a designed posture, every chain pair's topology
coordinates, and the attacker re-placed in the defender's frame (paper §4.3: the animator designs the
posture of both characters).

Pure functions on configurations; the editor's solver (``editor/solver.py``) calls them on its Duel's
bodies. Frames: a configuration ``q`` (dof,) is in world coordinates (root x, y, z metres, yaw, pitch,
roll radians, then the joints); a designed posture is in the **defender's root frame** (origin on the
floor under its pelvis, x the way it faces, y to its left, z up; ``shared/moves/README.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.postures import DesignedPosture, parse_designed_posture
from topowrestle.topology import topology_coordinates

#: Decimals a designed posture keeps (0.1 mm, 0.0001 rad): far below anything the writhe can see.
DECIMALS = 4
#: A joint within this of its neutral angle (rad) is left out of the posture (it is neutral).
NEUTRAL_EPS = 5e-4


def _wrap(angle: float) -> float:
    """``angle`` in (−π, π]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def _joints(skeleton: Skeleton, q: np.ndarray) -> dict[str, float]:
    """Joint angles (rad) that differ from neutral, rounded and kept within their limits."""
    neutral = skeleton.neutral()
    joints = {}
    for k, name in enumerate(skeleton.dof_names):
        if name.startswith("root_") or abs(q[k] - neutral[k]) < NEUTRAL_EPS:
            continue
        # Rounding may step just past a limit the QP kept exactly: clip after it.
        value = min(max(round(float(q[k]), DECIMALS), float(skeleton.lower[k])), float(skeleton.upper[k]))
        joints[name] = value
    return joints


def posture_dict(skeleton: Skeleton, q_attacker: np.ndarray, q_defender: np.ndarray) -> dict:
    """The ``designed_posture`` object (move file format) of two world configurations (dof,): the
    attacker's root expressed in the defender's root frame (a rotation about z and a translation, under
    which every writhe is unchanged), the defender's root reduced to its z, pitch and roll."""
    index = {name: k for k, name in enumerate(skeleton.dof_names)}
    r = {key: index[f"root_{key}"] for key in ("x", "y", "z", "yaw", "pitch", "roll")}
    dx, dy = q_attacker[r["x"]] - q_defender[r["x"]], q_attacker[r["y"]] - q_defender[r["y"]]
    c, s = math.cos(q_defender[r["yaw"]]), math.sin(q_defender[r["yaw"]])
    attacker_root = {"x": c * dx + s * dy, "y": -s * dx + c * dy, "z": float(q_attacker[r["z"]]),
                     "yaw": _wrap(float(q_attacker[r["yaw"]] - q_defender[r["yaw"]])),
                     "pitch": float(q_attacker[r["pitch"]]), "roll": float(q_attacker[r["roll"]])}
    defender_root = {key: float(q_defender[r[key]]) for key in ("z", "pitch", "roll")}
    return {
        "attacker": {"root": {k: round(float(v), DECIMALS) for k, v in attacker_root.items()},
                     "joints": _joints(skeleton, q_attacker)},
        "defender": {"root": {k: round(v, DECIMALS) for k, v in defender_root.items()},
                     "joints": _joints(skeleton, q_defender)},
    }


def measured_posture(skeleton: Skeleton, q_attacker: np.ndarray, q_defender: np.ndarray) -> DesignedPosture:
    """``posture_dict`` validated as a move file's ``designed_posture`` (``PostureError`` saying why not:
    out of reach, under the floor, the bodies overlapping)."""
    return parse_designed_posture(posture_dict(skeleton, q_attacker, q_defender), skeleton)


def replaced_attacker(skeleton: Skeleton, q_attacker: np.ndarray, q_defender: np.ndarray, x: float, y: float,
                      yaw: float) -> np.ndarray:
    """The attacker's configuration (dof,) with its pelvis at (x, y) and heading ``yaw`` in the defender's
    root frame (metres, radians relative to the defender's heading); height, pitch, roll and joints kept.
    ``PostureError`` when the two bodies could not take that posture (``parse_designed_posture``'s checks)."""
    index = {name: k for k, name in enumerate(skeleton.dof_names)}
    rx, ry, ryaw = index["root_x"], index["root_y"], index["root_yaw"]
    heading = float(q_defender[ryaw])
    c, s = math.cos(heading), math.sin(heading)
    q = np.array(q_attacker, dtype=float)
    q[rx], q[ry] = q_defender[rx] + c * x - s * y, q_defender[ry] + s * x + c * y
    q[ryaw] = _wrap(heading + yaw)
    measured_posture(skeleton, q, q_defender)  # refuses a placement inside the defender or out of reach
    return q


@dataclass(frozen=True)
class PairTable:
    """(w, c1, c2, d) of every attacker chain × defender chain: ``coords`` (n_chains, n_chains, 4), rows
    the attacker chains in ``chains`` order, columns the defender chains (writhe matrix rows: attacker)."""

    chains: tuple[str, ...]
    coords: np.ndarray

    def payload(self, digits: int = 3) -> dict:
        return {"chains": list(self.chains), "coords": np.round(self.coords, digits).tolist()}


def chain_pair_table(skeleton: Skeleton, T: np.ndarray) -> PairTable:
    """Every chain pair's topology coordinates (eq. 2, 4, 5) of the attacker × defender writhe matrix
    ``T`` (n_segments, n_segments)."""
    chains = tuple(skeleton.chains)
    flat = np.asarray(T).reshape(-1)
    coords = np.zeros((len(chains), len(chains), 4))
    for i, attacker in enumerate(chains):
        for j, defender in enumerate(chains):
            index, shape = skeleton.chain_pair_index(attacker, defender)
            tc = topology_coordinates(flat[index].reshape(shape))
            coords[i, j] = (tc.writhe, tc.center[0], tc.center[1], tc.density)
    return PairTable(chains, coords)
