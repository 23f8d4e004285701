"""Writhe matrices and topology coordinates between named chains of two wrestlers.

A chain is a list of segments of ``shared/skeleton.json`` oriented root → end effector (``left_arm``,
``right_arm``, ``neck_head``, ``torso``, ``left_leg``, ``right_leg``); the rows of the result follow the
first wrestler's chain, the columns the second's (paper §4.2: T is n1 × n2 for chains S1, S2).
"""

from __future__ import annotations

import numpy as np

from topowrestle.body import Skeleton
from topowrestle.topology.coordinates import TopologyCoordinates, topology_coordinates
from topowrestle.topology.gli import writhe_matrix


def chain_writhe_matrix(skeleton: Skeleton, q1: np.ndarray, q2: np.ndarray, chain1: str, chain2: str) -> np.ndarray:
    """T (n1, n2) between ``chain1`` of the wrestler at q1 and ``chain2`` of the wrestler at q2 (42,)."""
    for name in (chain1, chain2):
        if name not in skeleton.chains:
            raise ValueError(f"unknown chain {name!r}; chains are {sorted(skeleton.chains)}")
    Q = skeleton.pose(np.stack([q1, q2])).segments
    return writhe_matrix(Q[0][skeleton.chains[chain1]], Q[1][skeleton.chains[chain2]])


def chain_topology_coordinates(skeleton: Skeleton, q1: np.ndarray, q2: np.ndarray, chain1: str,
                               chain2: str) -> TopologyCoordinates:
    """Writhe, center and density of :func:`chain_writhe_matrix`."""
    return topology_coordinates(chain_writhe_matrix(skeleton, q1, q2, chain1, chain2))
