"""Writhe matrix of two full bodies, and with its Jacobian w.r.t. both wrestlers' 84 DOF."""

from __future__ import annotations

import numpy as np

from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import load_skeleton
from topowrestle.topology import writhe_jacobian, writhe_matrix


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    rng = np.random.default_rng(0)
    q_a = skeleton.placed(-0.3, 0.0, 0.0)
    q_b = skeleton.neutral()
    q_a[6:] += rng.normal(0, 0.2, skeleton.dof - 6)
    Q = np.stack([q_a, q_b])
    repeats = 300 if quick else 3000

    seg_a, seg_b = skeleton.segments(q_a), skeleton.segments(q_b)
    n = skeleton.n_segments
    a_med, a_p99 = time_calls(lambda: writhe_matrix(seg_a, seg_b), repeats)

    def full() -> object:
        pose = skeleton.pose(Q)  # both wrestlers' FK in one batched pass
        jac = skeleton.segment_jacobian(pose)
        return writhe_jacobian(pose.segments[0], pose.segments[1], jac[0], jac[1])

    b_med, b_p99 = time_calls(full, repeats)
    print(f"(a) writhe matrix {n}×{n} segments: median {a_med:.3f} ms, p99 {a_p99:.3f} ms")
    print(f"(b) FK + segment Jacobians + writhe matrix + ∂T/∂q for 2×{skeleton.dof} DOF: "
          f"median {b_med:.3f} ms, p99 {b_p99:.3f} ms (target ≤ 1 ms median)")
    return [Row(f"writhe matrix {n}x{n}", a_med, a_p99),
            Row("writhe matrix + dT/dq (84 DOF, FK included)", b_med, b_p99, "target ≤ 1 ms")]
