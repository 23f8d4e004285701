"""The wrestler's body: a tree of rigid frames carrying line segments (paper §4.2, Fig. 2).

Frames and units
----------------
World frame: metres, z up, the floor is the plane z = 0. At rest a body's own frame has x forward,
y to the wrestler's left and z up. A configuration ``q`` (shape ``(dof,)``) holds the root placement
first — translation ``root_x, root_y, root_z`` in metres (the pelvis centre in world coordinates) and
the intrinsic rotation ``yaw (z) · pitch (y) · roll (x)`` in radians — followed by every joint angle in
radians, in the order of ``shared/skeleton.json``. Two wrestlers are two ``q`` vectors of one skeleton.

Each rotational degree of freedom turns its frame about a fixed axis expressed in the frame it is
attached to after the joint's earlier axes have been applied (intrinsic order), so the world-frame axis
of DOF k is ``R_parent · R(a_1, q_1) ⋯ R(a_{k−1}, q_{k−1}) · a_k`` and the positional Jacobian column of
a point p downstream of it is ``ω_k × (p − o_k)``, o_k being the joint's origin.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topowrestle import SHARED_DIR, kernels

DEFAULT_SKELETON_PATH = SHARED_DIR / "skeleton.json"


class SkeletonError(ValueError):
    """The skeleton file is malformed or inconsistent (names, parents, axes, limits)."""


@dataclass(frozen=True)
class Frame:
    """One rigid frame of the tree: the root or a joint.

    ``dofs`` are indices into q; for the root the first three are translations.
    ``offset`` is the frame origin in the parent frame at rest (metres); ``axes`` (k, 3) unit axes.
    """

    name: str
    parent: int  # index into Skeleton.frames, −1 for the root
    offset: np.ndarray
    dofs: tuple[int, ...]
    axes: np.ndarray


# Levi-Civita tensor as a (3, 9) matrix: (w @ _LEVI_CIVITA).reshape(3, 3) is the skew matrix [w]×.
_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
_EPSILON = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPSILON[_i, _j, _k], _EPSILON[_i, _k, _j] = -1.0, 1.0  # [w]×[j, k] = −ε_ijk w_i summed
_LEVI_CIVITA = _EPSILON.reshape(3, 9)


def skew_matrices(w: np.ndarray) -> np.ndarray:
    """[w]× for many vectors: (k, 3) → (k, 3, 3), so that [w]× v = w × v. One matmul, no np.cross."""
    return (w @ _LEVI_CIVITA).reshape(-1, 3, 3)


@dataclass(frozen=True)
class Pose:
    """Forward kinematics of one configuration, everything in the world frame (metres).

    ``segments`` (n_segments, 2, 3): both endpoints of every segment.
    ``frames`` (n_frames, 4, 4): homogeneous world transform of every frame (rotation, origin).
    ``axes`` (dof, 3): world-frame rotation axis of each rotational DOF (translation DOFs: the
    translation direction). ``axis_origins`` (dof, 3): the origin each rotational axis passes through.
    """

    q: np.ndarray
    segments: np.ndarray
    frames: np.ndarray
    axes: np.ndarray
    axis_origins: np.ndarray


class Skeleton:
    """A human wrestler made of line segments, loaded from ``shared/skeleton.json``.

    Attributes: ``dof`` (42), ``dof_names``, ``segment_names``, ``radii`` (n_segments,) capsule radii
    in metres, ``masses`` (n_segments,) in kg, ``lower``/``upper`` (dof,) joint limits (±inf where
    unbounded), ``chains`` name → segment indices oriented root → end effector, ``end_effectors``
    name → segment index (the effector is that segment's end point).
    """

    def __init__(self, spec: dict) -> None:
        self.spec = spec
        try:
            self._build(spec)
        except (KeyError, TypeError, IndexError) as exc:
            raise SkeletonError(f"malformed skeleton: {exc!r}") from exc

    # ------------------------------------------------------------------ construction
    def _build(self, spec: dict) -> None:
        root = spec["root"]
        dof_specs = list(root["dofs"])
        if [d["kind"] for d in dof_specs] != ["translate"] * 3 + ["rotate"] * 3:
            raise SkeletonError("the root needs 3 translations then 3 rotations")
        frames = [Frame("root", -1, np.zeros(3), tuple(range(6)), np.array([d["axis"] for d in dof_specs], float))]
        frame_index = {"root": 0}
        for joint in spec["joints"]:
            name = joint["name"]
            if name in frame_index:
                raise SkeletonError(f"duplicate joint {name!r}")
            if joint["parent"] not in frame_index:
                raise SkeletonError(f"joint {name!r}: parent {joint['parent']!r} must come earlier")
            first = len(dof_specs)
            dof_specs.extend(joint["dofs"])
            axes = np.array([d["axis"] for d in joint["dofs"]], float).reshape(-1, 3)
            frame_index[name] = len(frames)
            frames.append(Frame(name, frame_index[joint["parent"]], np.array(joint["offset"], float),
                                tuple(range(first, len(dof_specs))), axes))
        for frame in frames:
            norms = np.linalg.norm(frame.axes, axis=1)
            if not np.allclose(norms, 1.0):
                raise SkeletonError(f"frame {frame.name!r}: axes must be unit vectors")

        self.frames: tuple[Frame, ...] = tuple(frames)
        self.frame_names = tuple(f.name for f in frames)
        self.dof_names = tuple(d["name"] for d in dof_specs)
        self.dof = len(dof_specs)

        def bound(value, default: float) -> float:
            return default if value is None else float(value)

        self.lower = np.array([bound(d["lower"], -np.inf) for d in dof_specs])
        self.upper = np.array([bound(d["upper"], np.inf) for d in dof_specs])
        self._neutral = np.array([float(d["neutral"]) for d in dof_specs])
        if np.any(self.lower > self.upper):
            raise SkeletonError("a joint's lower limit exceeds its upper limit")

        segs = spec["segments"]
        self.segment_names = tuple(s["name"] for s in segs)
        if len(set(self.segment_names)) != len(segs):
            raise SkeletonError("duplicate segment names")
        self.segment_index = {name: i for i, name in enumerate(self.segment_names)}
        self.segment_frames = np.array([frame_index[s["frame"]] for s in segs])
        self._local = np.array([[s["start"], s["end"]] for s in segs], float)  # (n, 2, 3) in own frame
        self.radii = np.array([float(s["radius"]) for s in segs])
        self.masses = np.array([float(s["mass"]) for s in segs])
        self.n_segments = len(segs)

        #: (dof,) bool: the trunk — the root's pitch and roll and the DOFs of the frames carrying the
        #: abdomen and chest segments. ``posture_dofs``: indices a posture may hold (all but the root's
        #: position and heading, which belong to the placement).
        trunk_frames = {self.segment_frames[self.segment_names.index(n)] for n in ("abdomen", "chest")
                        if n in self.segment_names}
        self.trunk_dofs = np.zeros(self.dof, bool)
        self.trunk_dofs[[4, 5]] = True
        for f in trunk_frames:
            self.trunk_dofs[list(frames[f].dofs)] = True
        self.posture_dofs = np.r_[4, 5, 6:self.dof]
        #: Rows of the identity selecting ``posture_dofs`` (read-only): x[posture_dofs] = selector @ x.
        self.posture_selector = np.eye(self.dof)[self.posture_dofs]
        self.posture_selector.setflags(write=False)
        self.chains = {name: np.array([self.segment_index[s] for s in names]) for name, names in spec["chains"].items()}
        self.end_effectors = {name: self.segment_index[s] for name, s in spec["end_effectors"].items()}
        self._chain_pair_cache: dict[tuple[str, str], tuple[np.ndarray, tuple[int, int]]] = {}
        #: Half of each (rigid) segment's length plus its radius: the radius of a sphere about the
        #: segment's midpoint that contains its capsule (metres).
        self.bounding_radii = 0.5 * np.linalg.norm(self._local[:, 1] - self._local[:, 0], axis=1) + self.radii

        # Ancestry: DOF k moves segment s iff k belongs to s's frame or to one of its ancestors.
        ancestors = []
        for f in range(len(frames)):
            chain, cur = set(), f
            while cur >= 0:
                chain.add(cur)
                cur = frames[cur].parent
            ancestors.append(chain)
        dof_frame = np.empty(self.dof, int)
        for fi, frame in enumerate(frames):
            dof_frame[list(frame.dofs)] = fi
        self.dof_frame = dof_frame
        self._moves = np.array([[dof_frame[k] in ancestors[self.segment_frames[s]] for k in range(self.dof)]
                                for s in range(self.n_segments)])  # (n_segments, dof) bool
        # Vectorised FK tables. Every rotational DOF's local rotation is R = I + sin(q) K + (1 − cos q) K²
        # with K = [a]× fixed, so K and K² are precomputed. Each frame has at most 3 rotational DOFs
        # ("slots"); unused slots point at an identity stored after the last DOF rotation, so a joint's
        # local rotation is always a product of three matrices, and all frames of one tree depth are
        # composed in one batched matmul of 4×4 transforms.
        rot_axes = np.concatenate([f.axes if i else f.axes[3:] for i, f in enumerate(frames)])
        self._rot_axes = rot_axes
        self._K = skew_matrices(rot_axes)
        self._K2 = self._K @ self._K
        n_rot = self.dof - 3
        slots = np.full((len(frames), 3), n_rot)
        for fi, frame in enumerate(frames):
            rot = [k - 3 for k in frame.dofs if k >= 3]
            if len(rot) > 3:
                raise SkeletonError(f"frame {frame.name!r} has more than 3 rotational DOFs")
            slots[fi, : len(rot)] = rot
        self._slots = slots
        self._rot_frame = dof_frame[3:]
        self._rot_slot = np.array([list(slots[f]).index(r) for r, f in enumerate(self._rot_frame)])
        self._offsets = np.array([f.offset for f in frames])
        self._parents = np.array([f.parent for f in frames])
        depth = np.zeros(len(frames), int)
        for fi, frame in enumerate(frames):
            depth[fi] = 0 if frame.parent < 0 else depth[frame.parent] + 1
        # World transforms are prefix products along the tree, composed by pointer jumping: each round
        # every frame multiplies in the product accumulated by its current ancestor pointer, then the
        # pointer doubles, so ⌈log2(depth + 1)⌉ batched matmuls replace one matmul per tree level.
        # Index −1 holds an identity (the world), the parent of the root and a fixed point of the jumps.
        jumps, ancestor = [], np.append(self._parents, -1)
        for _ in range(int(np.ceil(np.log2(depth.max() + 2)))):
            jumps.append(ancestor.copy())
            ancestor = ancestor[ancestor]
        if np.any(ancestor != -1):
            raise SkeletonError("pointer-jumping tables do not reach the root")  # cannot happen for a tree
        self._jumps = jumps
        self._rot_parent = self._parents[self._rot_frame]
        # Segment endpoints in their frame, homogeneous and transposed for T @ p: (n, 4, 2).
        # Every frame's local transform but its rotation (and the root's translation): the offset from
        # its parent and the homogeneous row; the last entry is the world, an identity.
        template = np.zeros((len(frames) + 1, 4, 4))
        template[:-1, :3, 3] = self._offsets
        template[:, 3, 3] = 1.0
        template[-1, :3, :3] = np.eye(3)
        self._transform_template = template
        self._local_h = np.concatenate([self._local, np.ones((self.n_segments, 2, 1))], axis=2).transpose(0, 2, 1)
        self._moves_rows = np.repeat(self._moves[:, None, None, :], 2, axis=1)  # (n, 2, 1, dof)

    # ------------------------------------------------------------------ configurations
    def neutral(self) -> np.ndarray:
        """The standing rest configuration (dof,): at the world origin, facing +x, feet on the floor."""
        return self._neutral.copy()

    def placed(self, x: float = 0.0, y: float = 0.0, heading: float = 0.0, q: np.ndarray | None = None) -> np.ndarray:
        """A copy of ``q`` (default: neutral) with its root moved to (x, y) metres, facing ``heading`` rad."""
        out = self.neutral() if q is None else np.array(q, float)
        out[0], out[1], out[3] = x, y, heading
        return out

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` clipped to the joint limits."""
        return np.clip(q, self.lower, self.upper)

    def validate_q(self, q: np.ndarray) -> np.ndarray:
        """``q`` as a float array of shape (dof,) or (B, dof) with finite values, or ValueError."""
        q = np.asarray(q, dtype=float)
        if q.ndim not in (1, 2) or q.shape[-1] != self.dof:
            raise ValueError(f"q must have shape ({self.dof},) or (B, {self.dof}), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("q contains NaN or infinity")
        return q

    # ------------------------------------------------------------------ kinematics
    def pose(self, q: np.ndarray) -> Pose:
        """Forward kinematics of ``q`` (dof,) — or of a batch (B, dof), every field then gaining a
        leading B axis (one call for both wrestlers costs little more than for one). See ``Pose``."""
        q = self.validate_q(q)
        Q = q.reshape(-1, self.dof)
        if kernels.compiled():  # the same transforms from one compiled loop over the frames
            from topowrestle.body._fk_kernels import forward_kinematics

            frames, axes, origins, segments = forward_kinematics(
                np.ascontiguousarray(Q), self._parents, self._offsets, self._slots, self._rot_axes,
                self.segment_frames, self._local)
            if q.ndim == 1:
                return Pose(q, segments[0], frames[0], axes[0], origins[0])
            return Pose(q, segments, frames, axes, origins)
        B, n_frames = len(Q), len(self.frames)
        angles = Q[:, 3:, None, None]
        local = np.empty((B, self.dof - 2, 3, 3))
        local[:, :-1] = np.sin(angles) * self._K + (1.0 - np.cos(angles)) * self._K2
        local[:, :-1] += _EYE3
        local[:, -1] = _EYE3
        S = local[:, self._slots]  # (B, n_frames, 3 slots, 3, 3)
        # cumulative[:, :, s]: rotation by a joint's first s DOFs; slot s turns about cumulative_s @ a_s.
        cumulative = np.empty((B, n_frames, 4, 3, 3))
        cumulative[:, :, 0] = _EYE3
        cumulative[:, :, 1] = S[:, :, 0]
        np.matmul(cumulative[:, :, 1], S[:, :, 1], out=cumulative[:, :, 2])
        np.matmul(cumulative[:, :, 2], S[:, :, 2], out=cumulative[:, :, 3])

        # Local transforms (offset, joint rotation) of every frame, then the world (an identity).
        T = np.repeat(self._transform_template[None], B, axis=0)
        T[:, :-1, :3, :3] = cumulative[:, :, 3]
        T[:, 0, :3, 3] = Q[:, :3]
        for ancestor in self._jumps:  # pointer jumping: T_k ← T_ancestor(k) · T_k, all frames at once
            T = T[:, ancestor] @ T

        # World rotation in force just before each rotational DOF: its frame's parent rotation times
        # the joint's earlier slots; the DOF turns about that rotation applied to its local axis.
        before = T[:, self._rot_parent, :3, :3] @ cumulative[:, self._rot_frame, self._rot_slot]
        axes = np.empty((B, self.dof, 3))
        axis_origins = np.empty((B, self.dof, 3))
        axes[:, :3], axis_origins[:, :3] = _EYE3, 0.0
        axes[:, 3:] = (before @ self._rot_axes[:, :, None])[..., 0]
        axis_origins[:, 3:] = T[:, self._rot_frame, :3][..., 3]

        segments = (T[:, self.segment_frames] @ self._local_h)[:, :, :3, :].transpose(0, 1, 3, 2)
        T = T[:, :-1]
        if q.ndim == 1:
            return Pose(q, segments[0], T[0], axes[0], axis_origins[0])
        return Pose(q, segments, T, axes, axis_origins)

    def segments(self, q: np.ndarray) -> np.ndarray:
        """World-frame endpoints of every segment, (n_segments, 2, 3) metres: start, end."""
        return self.pose(q).segments

    def point_jacobian(self, pose: Pose, points: np.ndarray, segment_ids: np.ndarray) -> np.ndarray:
        """Positional Jacobian ∂p/∂q of world points rigidly attached to segments (one pose).

        ``points`` (m, 3) world metres, ``segment_ids`` (m,) the segment each point moves with.
        Returns (m, 3, dof): column k is ω_k × (p − o_k) for rotations, the unit direction for the
        root translations, and zero for DOFs that do not move that segment.
        """
        points = np.asarray(points, float)
        return self._jacobian_columns(pose, points) * self._moves[np.asarray(segment_ids)][:, None, :]

    def _jacobian_columns(self, pose: Pose, points: np.ndarray) -> np.ndarray:
        """Unmasked ω_k × (p − o_k) for points (..., m, 3) and every DOF: (..., m, 3, dof)."""
        skew = skew_matrices(pose.axes.reshape(-1, 3)).reshape(*pose.axes.shape, 3)  # (..., dof, 3, 3)
        # [ω]× p − [ω]× o as two matmuls; the lever arm is never formed per (point, DOF).
        cols = skew @ np.swapaxes(points, -1, -2)[..., None, :, :] - skew @ pose.axis_origins[..., None]
        cols[..., :3, :, :] = np.eye(3)[:, :, None]  # root translations
        return np.swapaxes(cols, -1, -3)

    def segment_jacobian(self, q_or_pose: np.ndarray | Pose) -> np.ndarray:
        """Jacobian of both endpoints of every segment w.r.t. q: (n_segments, 2, 3, dof), metres/rad
        (a batched pose gives (B, n_segments, 2, 3, dof)).

        Accepts a configuration or a ``Pose`` already computed for it (saves a forward pass).
        """
        pose = q_or_pose if isinstance(q_or_pose, Pose) else self.pose(q_or_pose)
        lead = pose.segments.shape[:-3]
        if kernels.compiled():
            from topowrestle.body._fk_kernels import segment_jacobian

            n_seg, dof = self.n_segments, self.dof
            jac = segment_jacobian(np.ascontiguousarray(pose.segments).reshape(-1, n_seg, 2, 3),
                                   np.ascontiguousarray(pose.axes).reshape(-1, dof, 3),
                                   np.ascontiguousarray(pose.axis_origins).reshape(-1, dof, 3), self._moves)
            return jac.reshape(*lead, n_seg, 2, 3, dof)
        n = self.n_segments
        points = pose.segments.reshape(*lead, 2 * n, 3)
        cols = self._jacobian_columns(pose, points).reshape(*lead, n, 2, 3, self.dof)
        return cols * self._moves_rows

    def center_of_mass(self, pose: Pose) -> np.ndarray:
        """Whole-body centre of mass (3,) in world metres; each segment's mass sits at its midpoint."""
        if kernels.compiled() and pose.segments.ndim == 3:
            from topowrestle.body._fk_kernels import center_of_mass

            return center_of_mass(np.ascontiguousarray(pose.segments), self.masses)
        mid = pose.segments.mean(axis=1)
        return self.masses @ mid / self.masses.sum()

    def com_jacobian(self, segment_jacobian: np.ndarray) -> np.ndarray:
        """∂(centre of mass)/∂q (3, dof) from ``segment_jacobian`` (n, 2, 3, dof)."""
        w = self.masses / self.masses.sum()
        if kernels.compiled() and segment_jacobian.ndim == 4:
            from topowrestle.body._fk_kernels import com_jacobian

            return com_jacobian(np.ascontiguousarray(segment_jacobian), w)
        return np.einsum("n,nkid->id", w, segment_jacobian) * 0.5

    def chain_pair_index(self, row_chain: str, col_chain: str) -> tuple[np.ndarray, tuple[int, int]]:
        """Flat indices of the (row chain × column chain) block of an (n_segments, n_segments) matrix,
        and the block's shape; ``M.reshape(-1)[index].reshape(shape)`` is the block (cached)."""
        key = (row_chain, col_chain)
        if key not in self._chain_pair_cache:
            rows, cols = self.chains[row_chain], self.chains[col_chain]
            self._chain_pair_cache[key] = ((rows[:, None] * self.n_segments + cols[None, :]).ravel(),
                                           (len(rows), len(cols)))
        return self._chain_pair_cache[key]

    def end_effector(self, pose: Pose, name: str) -> np.ndarray:
        """World position (3,) of a named end effector (the end of its segment)."""
        return pose.segments[self.end_effectors[name], 1]

    def lowest_point(self, pose: Pose) -> float:
        """Height (metres) of the lowest capsule surface: min over segments of endpoint z − radius."""
        return float(np.min(pose.segments[:, :, 2] - self.radii[:, None]))


def load_skeleton(path: str | Path | None = None) -> Skeleton:
    """Load a skeleton JSON file (default: the repository's ``shared/skeleton.json``)."""
    path = Path(path) if path is not None else DEFAULT_SKELETON_PATH
    try:
        spec = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SkeletonError(f"cannot read skeleton {path}: {exc}") from exc
    return Skeleton(spec)
