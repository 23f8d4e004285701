"""Designed postures: a move's keyframe pair (paper §4.3), from which its tangles' goals are measured.

The paper's animator designs the attack posture of both wrestlers and the FSM is built from it. A move
may carry such a pair (``designed_posture`` in the move file, ``shared/moves/README.md``)::

    "designed_posture": {
      "attacker": {"root": {"x": -0.3, "y": 0.0, "yaw": 0.0}, "joints": {"shoulder_r_flex": 1.2}},
      "defender": {"root": {"z": 0.9}, "joints": {"elbow_l_flex": 0.5}}
    }

Frame: the defender's root frame — origin on the floor under the defender's pelvis, x the way the
defender faces, y to its left, z up (metres); angles in radians. The attacker's ``root`` places its
pelvis there (``x``, ``y``, ``z`` metres; ``yaw`` relative to the defender's heading; ``pitch``,
``roll``); the defender's ``root`` may only set ``z``, ``pitch`` and ``roll`` (its x, y and yaw *are*
the frame). Omitted root entries keep the standing stance (x = y = yaw = pitch = roll = 0, z = the
neutral pelvis height); ``joints`` maps joint DOF names of ``shared/skeleton.json`` (e.g.
``shoulder_r_flex``) to angles within their limits; omitted joints stay neutral.

The move's tangles then name only their chain pairs; their goals (w, c, d) are the topology coordinates
of the posture's writhe matrix blocks (:func:`posture_goals`), so the attacker steers toward the shape
the animator drew instead of typed numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.control.geometry import segment_distances
from topowrestle.topology import TopologyCoordinates, topology_coordinates, writhe_matrix

ROOT_KEYS = ("x", "y", "z", "yaw", "pitch", "roll")
DEFENDER_ROOT_KEYS = ("z", "pitch", "roll")
#: The attacker's pelvis must lie within this distance (m) of the defender's, horizontally.
MAX_REACH = 1.5
#: Capsules of the two bodies may overlap by at most this much (m) in a designed posture.
MAX_OVERLAP = 0.01
#: A designed tangle whose writhe in the posture is below this is not tangled there: an error.
MIN_WRITHE = 0.05
#: The move format's writhe range (``shared/moves/README.md``).
MAX_WRITHE = 3.0


class PostureError(ValueError):
    """A designed posture is invalid; the message names the field and says why."""


@dataclass(frozen=True)
class WrestlerPosture:
    """One wrestler of a designed posture: root entries (by name, see ``ROOT_KEYS``) and joint angles
    (rad, by DOF name); both only as written (omitted ones are the neutral stance)."""

    root: tuple[tuple[str, float], ...]
    joints: tuple[tuple[str, float], ...]

    def to_dict(self) -> dict:
        return {"root": dict(self.root), "joints": dict(self.joints)}

    def configuration(self, skeleton: Skeleton) -> np.ndarray:
        """q (dof,) in the defender's root frame (the defender at the origin facing +x)."""
        q = skeleton.neutral()
        index = {name: k for k, name in enumerate(skeleton.dof_names)}
        for key, value in self.root:
            q[index[f"root_{key}"]] = value
        for name, value in self.joints:
            q[index[name]] = value
        return q


@dataclass(frozen=True)
class DesignedPosture:
    """A move's keyframe pair; ``configurations`` gives (q_attacker, q_defender) in the defender's frame."""

    attacker: WrestlerPosture
    defender: WrestlerPosture

    def to_dict(self) -> dict:
        return {"attacker": self.attacker.to_dict(), "defender": self.defender.to_dict()}

    def configurations(self, skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
        return self.attacker.configuration(skeleton), self.defender.configuration(skeleton)


def _angle_or_length(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise PostureError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _wrestler(raw: object, role: str, skeleton: Skeleton) -> WrestlerPosture:
    where = f"designed_posture.{role}"
    if not isinstance(raw, dict) or set(raw) - {"root", "joints"}:
        raise PostureError(f'{where} must be an object with "root" and/or "joints"')
    root_raw = raw.get("root", {})
    allowed = ROOT_KEYS if role == "attacker" else DEFENDER_ROOT_KEYS
    if not isinstance(root_raw, dict):
        raise PostureError(f"{where}.root must be an object with keys among {allowed}")
    unknown = sorted(set(root_raw) - set(allowed))
    if unknown:
        frame = "" if role == "attacker" else " (the defender's x, y and yaw are the frame itself)"
        raise PostureError(f"{where}.root: unknown key(s) {unknown}; allowed {allowed}{frame}")
    root = tuple((key, _angle_or_length(root_raw[key], f"{where}.root.{key}")) for key in allowed if key in root_raw)
    index = {name: k for k, name in enumerate(skeleton.dof_names)}
    lo, hi = skeleton.lower, skeleton.upper
    for key, value in root:
        k = index[f"root_{key}"]
        if key in ("x", "y", "yaw"):
            continue
        if not lo[k] <= value <= hi[k]:
            raise PostureError(f"{where}.root.{key} must lie in [{lo[k]:g}, {hi[k]:g}], got {value:g}")
    joints_raw = raw.get("joints", {})
    if not isinstance(joints_raw, dict):
        raise PostureError(f"{where}.joints must be an object of joint name → angle (rad)")
    joints = []
    for name, value in joints_raw.items():
        if name not in index or name.startswith("root_"):
            raise PostureError(f"{where}.joints: unknown joint {name!r} (joint DOF names of shared/skeleton.json, "
                               f"e.g. {skeleton.dof_names[6]!r})")
        angle = _angle_or_length(value, f"{where}.joints.{name}")
        k = index[name]
        if not lo[k] <= angle <= hi[k]:
            raise PostureError(f"{where}.joints.{name} must lie in its range [{lo[k]:.3f}, {hi[k]:.3f}] rad, "
                               f"got {angle:g}")
        joints.append((name, angle))
    return WrestlerPosture(root, tuple(joints))


def parse_designed_posture(raw: object, skeleton: Skeleton) -> DesignedPosture:
    """Validate a ``designed_posture`` object (decoded JSON): names, ranges, and that the pair is a
    posture two bodies can take (within reach, above the floor, not interpenetrating by > 1 cm)."""
    if not isinstance(raw, dict) or set(raw) != {"attacker", "defender"}:
        raise PostureError('designed_posture must be an object with exactly "attacker" and "defender"')
    posture = DesignedPosture(_wrestler(raw["attacker"], "attacker", skeleton),
                              _wrestler(raw["defender"], "defender", skeleton))
    q_att, q_def = posture.configurations(skeleton)
    if math.hypot(q_att[0], q_att[1]) > MAX_REACH:
        raise PostureError(f"designed_posture.attacker.root: the attacker's pelvis must lie within {MAX_REACH} m "
                           f"of the defender's (horizontally), got {math.hypot(q_att[0], q_att[1]):.2f} m")
    poses = [skeleton.pose(q) for q in (q_att, q_def)]
    for role, pose in zip(("attacker", "defender"), poses, strict=True):
        if skeleton.lowest_point(pose) < -MAX_OVERLAP:
            raise PostureError(f"designed_posture.{role}: the body goes {-skeleton.lowest_point(pose) * 100:.1f} cm "
                               f"under the floor")
    a, b = poses[0].segments, poses[1].segments
    dist = segment_distances(a[:, None, 0], a[:, None, 1], b[None, :, 0], b[None, :, 1]).distance
    clearance = dist - skeleton.radii[:, None] - skeleton.radii[None, :]
    i, j = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
    if clearance[i, j] < -MAX_OVERLAP:
        names = skeleton.segment_names
        raise PostureError(f"designed_posture: the attacker's {names[i]} is {-clearance[i, j] * 100:.1f} cm inside the "
                           f"defender's {names[j]} (at most {MAX_OVERLAP * 100:g} cm)")
    return posture


def posture_writhe_matrix(skeleton: Skeleton, posture: DesignedPosture) -> np.ndarray:
    """The attacker × defender writhe matrix (n_segments, n_segments) of the designed posture."""
    q_att, q_def = posture.configurations(skeleton)
    return writhe_matrix(skeleton.pose(q_att).segments, skeleton.pose(q_def).segments)


def posture_goals(skeleton: Skeleton, posture: DesignedPosture,
                  pairs: list[tuple[str, str]]) -> list[TopologyCoordinates]:
    """The topology coordinates of each chain pair (attacker chain, defender chain) in the posture:
    the goals of the move's tangles. A pair that the posture does not tangle (|w| < 0.05) is an error."""
    T = posture_writhe_matrix(skeleton, posture).reshape(-1)
    goals = []
    for k, (att, dfn) in enumerate(pairs):
        index, shape = skeleton.chain_pair_index(att, dfn)
        coords = topology_coordinates(T[index].reshape(shape))
        if abs(coords.writhe) < MIN_WRITHE:
            raise PostureError(f"tangles[{k}]: the designed posture does not tangle {att} × {dfn} "
                               f"(writhe {coords.writhe:+.3f}, needs |w| ≥ {MIN_WRITHE})")
        if abs(coords.writhe) > MAX_WRITHE:
            raise PostureError(f"tangles[{k}]: {att} × {dfn} has writhe {coords.writhe:+.3f} in the designed posture, "
                               f"beyond ±{MAX_WRITHE:g}")
        goals.append(coords)
    return goals
