"""Topology coordinates (Ho & Komura): Gauss linking integral, writhe matrices, their derivatives.

Paper §4.1–4.2 and ``docs/topology.md`` §1–5:

* :mod:`~topowrestle.topology.gli` — the GLI of straight segment pairs (eq. 1 in closed form), its
  analytic gradient w.r.t. the endpoints, the writhe matrix T of two chains (eq. 2) and ∂T/∂q through
  the bodies' endpoint Jacobians (eq. 6);
* :mod:`~topowrestle.topology.coordinates` — writhe, center and density of a writhe matrix, and the
  desired writhe matrix T_d of eq. (3) built from the base matrix I of eq. (4).

Positions are in metres in the world frame; every topology quantity is dimensionless (density in
radians). No I/O; numpy vectorised over all segment pairs, with compiled (numba) kernels beside the
per-tick functions that the public ones dispatch to (``topowrestle.kernels``; the numpy code stays the
reference).

Note: re-exporting the function ``gli`` makes the attribute ``topowrestle.topology.gli`` the function,
not the submodule (``from topowrestle.topology.gli import writhe_matrix`` still works).
"""

from topowrestle.topology.chains import chain_topology_coordinates, chain_writhe_matrix
from topowrestle.topology.coordinates import (
    TopologyCoordinates,
    base_writhe_matrix,
    desired_writhe_matrix,
    topology_coordinates,
    topology_coordinates_and_gradient,
)
from topowrestle.topology.gli import (
    GLI_EPS,
    WritheJacobian,
    gli,
    gli_and_gradient,
    gli_gradient,
    writhe_jacobian,
    writhe_matrix,
    writhe_matrix_and_gradient,
)

__all__ = [
    "GLI_EPS",
    "TopologyCoordinates",
    "WritheJacobian",
    "base_writhe_matrix",
    "chain_topology_coordinates",
    "chain_writhe_matrix",
    "desired_writhe_matrix",
    "gli",
    "gli_and_gradient",
    "gli_gradient",
    "topology_coordinates",
    "topology_coordinates_and_gradient",
    "writhe_jacobian",
    "writhe_matrix",
    "writhe_matrix_and_gradient",
]
