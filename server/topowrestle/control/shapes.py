"""Shape checks: what a hold must look like, in geometry a wrestling fan would use (no writhe numbers).

A move file may list checks under ``"shape"`` (format: ``shared/moves/README.md``, "Shape checks";
vocabulary: ``control/move_format.py``'s ``LANDMARKS``, ``SHAPE_KINDS``, ``SIDE_DIRECTIONS``,
``ANGLE_MEASURES``). Each says, in its required ``says`` text, which body part of one wrestler is where
relative to which of the other's, within how many centimetres or degrees::

    {"check": "near", "part": {"attacker": "right_forearm"}, "to": {"defender": "throat"},
     "within_cm": 3, "says": "the right forearm lies across the throat"}

Kinds (distances in cm, angles in degrees; all measured on one pair of configurations):

* ``near`` — the gap between ``part`` and ``to``: between surfaces for capsule parts (a limb, the
  head, the trunk: axis distance minus the segments' radii), to the spot itself for point parts (the
  throat, the back of the neck). Negative: pressed in. Passes when ≤ ``within_cm``.
* ``apart`` — the same gap between ``part`` and ``from``; passes when ≥ ``by_cm`` (a part kept off
  another: the choking forearm off the face).
* ``side`` — how far ``part`` is ``is`` (``behind``, ``above``, …) ``of`` the other part, along that
  direction of the **defender's heading frame** (its facing direction on the floor, its left, world
  up). Capsule parts count at their middle. Passes when ≥ ``by_cm`` (and ≤ ``at_most_cm`` if given).
* ``between`` — whether the capsule ``part`` passes between the other wrestler's upper arm and trunk
  on the ``gap`` side (under the arm): the gap is the triangle of that shoulder, elbow and the base of
  the trunk (the pelvis). Measured: 0 when the part's axis pierces it, else the part's axis's distance
  to it. Passes when ≤ ``within_cm`` (default 0).
* ``angle`` — a capsule part's ``measure``: ``elevation`` (its first segment from hanging straight
  down), ``lean`` (its whole axis from upright), ``lean_forward`` (the same, signed toward its owner's
  facing direction), ``bend`` (between its first two segments: an elbow). Passes within
  ``at_least_deg`` … ``at_most_deg``.

:func:`check_shape` evaluates a move's checks on one pair of configurations; :func:`check_shape_frames`
on a sequence of frames, where a check passes only if it holds on every frame (the hold's last second
in ``topowrestle shapes`` and the tests). Results are :class:`ShapeResult`, JSON-able with ``to_dict``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from topowrestle.body import Pose, Skeleton
from topowrestle.control.geometry import segment_distances, segment_point
from topowrestle.control.move_format import (
    ANGLE_MEASURES,
    LANDMARKS,
    MAX_SAYS_CHARS,
    MAX_SHAPE_CHECKS,
    SHAPE_CM,
    SHAPE_DEG,
    SHAPE_KINDS,
    SIDE_DIRECTIONS,
)


class Shaped(Protocol):
    """Anything with shape checks (a ``Move``; named structurally, as moves.py imports this module)."""

    @property
    def shape(self) -> tuple[ShapeCheck, ...]: ...

ROLES = ("attacker", "defender")
#: Keys each kind takes (beside ``check`` and ``says``); the ones without a default are required.
_KEYS = {
    "near": ({"part", "to", "within_cm"}, set()),
    "apart": ({"part", "from", "by_cm"}, set()),
    "side": ({"part", "is", "of", "by_cm"}, {"at_most_cm"}),
    "between": ({"part", "gap"}, {"within_cm"}),
    "angle": ({"part", "measure"}, {"at_least_deg", "at_most_deg"}),
}


class ShapeError(ValueError):
    """A shape check is invalid; the message names the field and says why."""


@dataclass(frozen=True)
class PartRef:
    """A named body part (a key of ``LANDMARKS``) of the ``role`` wrestler ("attacker" / "defender")."""

    role: str
    name: str

    @property
    def capsule(self) -> bool:
        """True for a capsule part (a limb, the trunk: two or more points), False for a spot."""
        return len(LANDMARKS[self.name]) > 1

    def to_dict(self) -> dict:
        return {self.role: self.name}

    def words(self) -> str:
        return f"the {self.role}'s {self.name.replace('_', ' ')}"


@dataclass(frozen=True)
class ShapeCheck:
    """One parsed check. ``lo`` ≤ measured ≤ ``hi`` passes (±inf: unbounded); ``unit`` "cm" or "deg".
    ``other`` is the second part (``near``, ``apart``, ``side``), ``direction`` the ``side`` direction,
    ``measure`` the ``angle`` measure, ``gap`` the side ("left" / "right") of a ``between`` gap."""

    kind: str
    says: str
    part: PartRef
    lo: float
    hi: float
    other: PartRef | None = None
    direction: str = ""
    measure: str = ""
    gap: str = ""

    @property
    def unit(self) -> str:
        return "deg" if self.kind == "angle" else "cm"

    def to_dict(self) -> dict:
        """The check as written in a move file."""
        data: dict = {"check": self.kind, "part": self.part.to_dict()}
        if self.kind == "near":
            data |= {"to": self.other.to_dict() if self.other else {}, "within_cm": self.hi}
        elif self.kind == "apart":
            data |= {"from": self.other.to_dict() if self.other else {}, "by_cm": self.lo}
        elif self.kind == "side":
            data |= {"is": self.direction, "of": self.other.to_dict() if self.other else {}, "by_cm": self.lo}
            if math.isfinite(self.hi):
                data["at_most_cm"] = self.hi
        elif self.kind == "between":
            data |= {"gap": {_other_role(self.part.role): self.gap}, "within_cm": self.hi}
        else:
            data["measure"] = self.measure
            if math.isfinite(self.lo):
                data["at_least_deg"] = self.lo
            if math.isfinite(self.hi):
                data["at_most_deg"] = self.hi
        data["says"] = self.says
        return data

    def needed(self) -> str:
        """The passing range in words, e.g. "≤ 3 cm", "≥ 45°", "0 to 20 cm"."""
        unit = "°" if self.unit == "deg" else " cm"
        if self.kind == "between":
            return "through the gap" if self.hi == 0 else f"within {self.hi:g} cm of the gap"
        if math.isfinite(self.lo) and math.isfinite(self.hi):
            return f"{self.lo:g} to {self.hi:g}{unit}"
        return f"≥ {self.lo:g}{unit}" if math.isfinite(self.lo) else f"≤ {self.hi:g}{unit}"

    def margin(self, value: float) -> float:
        """How far inside the passing range ``value`` is (negative: failing by that much)."""
        return min(value - self.lo, self.hi - value)


@dataclass(frozen=True)
class ShapeResult:
    """A check's verdict: ``measured`` (cm or degrees, ``unit``) on the worst frame of ``frames``
    (the one closest to failing, or failing by most), ``failed_frames`` how many failed."""

    says: str
    kind: str
    passed: bool
    measured: float
    needed: str
    unit: str
    frames: int = 1
    failed_frames: int = 0

    def to_dict(self) -> dict:
        return {"says": self.says, "check": self.kind, "passed": self.passed, "measured": round(self.measured, 2),
                "needed": self.needed, "unit": self.unit, "frames": self.frames, "failed_frames": self.failed_frames}


# --- parsing ---------------------------------------------------------------------------------------

def _other_role(role: str) -> str:
    return "defender" if role == "attacker" else "attacker"


def _number(raw: dict, key: str, where: str, bounds: tuple[float, float]) -> float:
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ShapeError(f"{where}.{key} must be a finite number, got {value!r}")
    if not bounds[0] <= value <= bounds[1]:
        raise ShapeError(f"{where}.{key} must lie in [{bounds[0]:g}, {bounds[1]:g}], got {value:g}")
    return float(value)


def _part(raw: object, where: str) -> PartRef:
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in ROLES:
        raise ShapeError(f'{where} must be {{"attacker": PART}} or {{"defender": PART}}, got {raw!r}')
    role, name = next(iter(raw.items()))
    if not isinstance(name, str) or name not in LANDMARKS:
        raise ShapeError(f"{where}.{role} must be one of the body parts {sorted(LANDMARKS)}, got {name!r}")
    return PartRef(role, name)


def _choice(raw: dict, key: str, where: str, options: tuple[str, ...]) -> str:
    value = raw[key]
    if value not in options:
        raise ShapeError(f"{where}.{key} must be one of {list(options)}, got {value!r}")
    return str(value)


def parse_check(raw: object, where: str = "shape[0]") -> ShapeCheck:
    """Validate one check (decoded JSON); ``where`` names it in errors."""
    if not isinstance(raw, dict):
        raise ShapeError(f"{where} must be an object")
    kind = raw.get("check")
    if kind not in SHAPE_KINDS:
        raise ShapeError(f"{where}.check must be one of {list(SHAPE_KINDS)}, got {kind!r}")
    says = raw.get("says")
    if not isinstance(says, str) or not 0 < len(says.strip()) <= MAX_SAYS_CHARS:
        raise ShapeError(f"{where}.says must say in words what the check wants (1 to {MAX_SAYS_CHARS} characters)")
    required, optional = _KEYS[kind]
    keys = set(raw) - {"check", "says"}
    if required - keys:
        raise ShapeError(f"{where}: a {kind} check needs {sorted(required - keys)}")
    if keys - required - optional:
        raise ShapeError(f"{where}: unknown key(s) {sorted(keys - required - optional)} for a {kind} check "
                         f"(it takes {sorted(required | optional)})")
    part = _part(raw["part"], f"{where}.part")
    inf = math.inf
    if kind == "near":
        return ShapeCheck(kind, says.strip(), part, -inf, _number(raw, "within_cm", where, SHAPE_CM),
                          other=_part(raw["to"], f"{where}.to"))
    if kind == "apart":
        return ShapeCheck(kind, says.strip(), part, _number(raw, "by_cm", where, SHAPE_CM), inf,
                          other=_part(raw["from"], f"{where}.from"))
    if kind == "side":
        lo = _number(raw, "by_cm", where, SHAPE_CM)
        hi = _number(raw, "at_most_cm", where, SHAPE_CM) if "at_most_cm" in raw else inf
        if hi < lo:
            raise ShapeError(f"{where}.at_most_cm ({hi:g}) must not be below by_cm ({lo:g})")
        return ShapeCheck(kind, says.strip(), part, lo, hi, other=_part(raw["of"], f"{where}.of"),
                          direction=_choice(raw, "is", where, SIDE_DIRECTIONS))
    if not part.capsule:
        raise ShapeError(f"{where}.part: a {kind} check needs a capsule part (a limb or the trunk), "
                         f"not the spot {part.name!r}")
    if kind == "between":
        gap, other_role = raw["gap"], _other_role(part.role)
        if not isinstance(gap, dict) or set(gap) != {other_role} or gap[other_role] not in ("left", "right"):
            raise ShapeError(f'{where}.gap must be {{"{other_role}": "left"}} or {{"{other_role}": "right"}} '
                             f"(the {other_role}'s arm the part passes under), got {gap!r}")
        hi = _number(raw, "within_cm", where, (0.0, SHAPE_CM[1])) if "within_cm" in raw else 0.0
        return ShapeCheck(kind, says.strip(), part, -inf, hi, gap=gap[other_role])
    measure = _choice(raw, "measure", where, ANGLE_MEASURES)
    if measure == "bend" and len(LANDMARKS[part.name]) < 3:
        raise ShapeError(f"{where}.part: bend needs a part of two segments or more (an arm), not {part.name!r}")
    if not {"at_least_deg", "at_most_deg"} & keys:
        raise ShapeError(f"{where}: an angle check needs at_least_deg and/or at_most_deg")
    lo = _number(raw, "at_least_deg", where, SHAPE_DEG) if "at_least_deg" in raw else -inf
    hi = _number(raw, "at_most_deg", where, SHAPE_DEG) if "at_most_deg" in raw else inf
    if hi < lo:
        raise ShapeError(f"{where}.at_most_deg ({hi:g}) must not be below at_least_deg ({lo:g})")
    return ShapeCheck(kind, says.strip(), part, lo, hi, measure=measure)


def parse_shape(raw: object) -> tuple[ShapeCheck, ...]:
    """Validate a move's ``shape`` list (decoded JSON); ShapeError names the field."""
    if not isinstance(raw, list) or len(raw) > MAX_SHAPE_CHECKS:
        raise ShapeError(f"shape must be a list of at most {MAX_SHAPE_CHECKS} checks")
    return tuple(parse_check(check, f"shape[{k}]") for k, check in enumerate(raw))


# --- geometry --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Bodies:
    """Both wrestlers' poses and the defender's heading frame (forward, left, up: world unit vectors)."""

    poses: dict[str, Pose]
    headings: dict[str, np.ndarray]  # role → (3,) facing direction on the floor

    @property
    def frame(self) -> dict[str, np.ndarray]:
        f = self.headings["defender"]
        left = np.array([-f[1], f[0], 0.0])
        up = np.array([0.0, 0.0, 1.0])
        return {"in_front_of": f, "behind": -f, "left_of": left, "right_of": -left, "above": up, "below": -up}


def _bodies(skeleton: Skeleton, q_attacker: np.ndarray, q_defender: np.ndarray) -> _Bodies:
    yaw = skeleton.dof_names.index("root_yaw")
    qs = {"attacker": np.asarray(q_attacker, float), "defender": np.asarray(q_defender, float)}
    return _Bodies({role: skeleton.pose(q) for role, q in qs.items()},
                   {role: np.array([math.cos(q[yaw]), math.sin(q[yaw]), 0.0]) for role, q in qs.items()})


def part_points(skeleton: Skeleton, pose: Pose, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A body part's points (k, 3) world metres and the radii (max(k − 1, 1),) of the pieces between
    consecutive points (piece i: the radius of point i + 1's segment); a spot (k = 1) has radius 0."""
    spec = LANDMARKS[name]
    index = skeleton.segment_index
    points = np.array([segment_point(skeleton, pose, index[seg], f, off) for seg, f, off in spec])
    if len(spec) == 1:
        return points, np.zeros(1)
    return points, np.array([skeleton.radii[index[seg]] for seg, _, _ in spec[1:]])


def _pieces(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3) starts and ends of a part's pieces (a spot: one degenerate piece)."""
    if len(points) == 1:
        return points, points
    return points[:-1], points[1:]


def _centre(points: np.ndarray) -> np.ndarray:
    """A part's middle: the spot, or the length-weighted mean of its pieces' midpoints."""
    if len(points) == 1:
        return points[0]
    a, b = _pieces(points)
    lengths = np.linalg.norm(b - a, axis=1)
    return ((a + b) / 2 * lengths[:, None]).sum(axis=0) / max(lengths.sum(), 1e-9)


def _gap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Smallest surface gap (m) between two parts ((points, radii) each)."""
    if len(b[0]) == 1:  # a spot goes first: segment_distances clamps a degenerate a→b, not c→d
        a, b = b, a
    (pa, ra), (pb, rb) = a, b
    a0, a1 = _pieces(pa)
    b0, b1 = _pieces(pb)
    dist = segment_distances(a0[:, None], a1[:, None], b0[None, :], b1[None, :]).distance
    return float((dist - ra[:, None] - rb[None, :]).min())


def _degrees(cosine: float) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, cosine))))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _angle(measure: str, points: np.ndarray, heading: np.ndarray) -> float:
    first = _unit(points[1] - points[0])
    axis = _unit(points[-1] - points[0])
    if measure == "elevation":
        return _degrees(-first[2])
    if measure == "lean":
        return _degrees(axis[2])
    if measure == "lean_forward":
        return math.degrees(math.atan2(float(axis @ heading), float(axis[2])))
    return _degrees(float(first @ _unit(points[2] - points[1])))  # bend


def _segments_pierce_triangle(p0: np.ndarray, p1: np.ndarray, tri: np.ndarray) -> bool:
    """Whether any segment p0[i] → p1[i] ((m, 3) each) crosses the triangle tri (3, 3) (Möller–Trumbore
    on the segment's line, the crossing parameter within [0, 1])."""
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    d = p1 - p0
    h = np.cross(d, e2)
    det = h @ e1
    ok = np.abs(det) > 1e-12
    inv = 1.0 / np.where(ok, det, 1.0)
    s = p0 - tri[0]
    u = inv * np.einsum("ij,ij->i", s, h)
    qv = np.cross(s, e1)
    v = inv * np.einsum("ij,ij->i", qv, d)
    t = inv * (qv @ e2)
    return bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)))


#: Samples per side of the gap's triangle and along each piece for the miss distance.
_GAP_SAMPLES = 9


def _between(skeleton: Skeleton, part: np.ndarray, pose: Pose, side: str) -> float:
    """0 if the part's axis (points (k, 3)) passes through the ``side`` arm's gap of ``pose`` — the
    triangle of that shoulder, elbow and the base of the trunk (the pelvis): under the upper arm, beside
    the trunk, whichever way the arm is raised — else its distance (m) to the triangle (sampled: exact
    to about an eighth of the triangle's size)."""
    s = side[0]
    index = skeleton.segment_index
    shoulder, elbow = pose.segments[index[f"upperarm_{s}"]]
    tri = np.stack([shoulder, elbow, pose.segments[index["abdomen"], 0]])
    a, b = _pieces(part)
    if _segments_pierce_triangle(a, b, tri):
        return 0.0
    g = np.linspace(0.0, 1.0, _GAP_SAMPLES)
    u, v = (w.reshape(-1, 1) for w in np.meshgrid(g, g))
    grid = tri[0] + u * (tri[1] - tri[0]) + (1 - u) * v * (tri[2] - tri[0])  # covers the triangle
    samples = (a[:, None] + g[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
    return float(np.sqrt(((samples[:, None] - grid[None]) ** 2).sum(axis=2)).min())


def _measure(skeleton: Skeleton, check: ShapeCheck, bodies: _Bodies) -> float:
    """The check's measured value (cm or degrees) on one pair of poses."""
    part = part_points(skeleton, bodies.poses[check.part.role], check.part.name)
    if check.kind == "angle":
        return _angle(check.measure, part[0], bodies.headings[check.part.role])
    if check.kind == "between":
        return 100.0 * _between(skeleton, part[0], bodies.poses[_other_role(check.part.role)], check.gap)
    assert check.other is not None
    other = part_points(skeleton, bodies.poses[check.other.role], check.other.name)
    if check.kind in ("near", "apart"):
        return 100.0 * _gap(part, other)
    return 100.0 * float((_centre(part[0]) - _centre(other[0])) @ bodies.frame[check.direction])


def measure_checks(skeleton: Skeleton, checks: Iterable[ShapeCheck], q_attacker: np.ndarray,
                   q_defender: np.ndarray) -> list[float]:
    """Each check's measured value (cm or degrees) on one pair of configurations ((dof,) each, one
    world frame)."""
    bodies = _bodies(skeleton, q_attacker, q_defender)
    return [_measure(skeleton, check, bodies) for check in checks]


def check_shape(skeleton: Skeleton, move: Shaped | Iterable[ShapeCheck], q_attacker: np.ndarray,
                q_defender: np.ndarray) -> list[ShapeResult]:
    """Evaluate a move's shape checks (``move.shape``, or the checks themselves) on one pair of
    configurations ((dof,) each, in one world frame — a simulated tick, or a designed posture in the
    defender's frame): one :class:`ShapeResult` per check, in order."""
    return check_shape_frames(skeleton, move, [(q_attacker, q_defender)])


def check_shape_frames(skeleton: Skeleton, move: Shaped | Iterable[ShapeCheck],
                       frames: Iterable[tuple[np.ndarray, np.ndarray]]) -> list[ShapeResult]:
    """Evaluate the checks on every frame ((q_attacker, q_defender) pairs): a check passes when it
    holds on every frame; its ``measured`` is the worst frame's value (failing by most, or closest to
    failing)."""
    checks = tuple(move.shape) if hasattr(move, "shape") else tuple(move)
    values = np.array([measure_checks(skeleton, checks, qa, qd) for qa, qd in frames]).reshape(-1, len(checks))
    if len(values) == 0:
        raise ValueError("check_shape_frames needs at least one frame")
    results = []
    for k, check in enumerate(checks):
        margins = np.array([check.margin(v) for v in values[:, k]])
        worst = int(np.argmin(margins))
        results.append(ShapeResult(check.says, check.kind, bool(margins.min() >= 0), float(values[worst, k]),
                                   check.needed(), check.unit, len(values), int((margins < 0).sum())))
    return results
