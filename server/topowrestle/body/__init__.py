"""Body model: the 42-DOF wrestler skeleton, forward kinematics and analytic Jacobians."""

from topowrestle.body.skeleton import (
    DEFAULT_SKELETON_PATH,
    Pose,
    Skeleton,
    SkeletonError,
    load_skeleton,
)

__all__ = ["DEFAULT_SKELETON_PATH", "Pose", "Skeleton", "SkeletonError", "load_skeleton"]
