"""The FSM's per-tick cost in a match: relation + locate + attacks + counters (free phase), and during
an attack next_tangles + progress as well (target ≤ 0.2 ms per tick)."""

from __future__ import annotations

import numpy as np

from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import load_skeleton
from topowrestle.fsm import load_fsm, relation
from topowrestle.topology import writhe_matrix


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    fsm = load_fsm(skeleton=skeleton)
    # A mid-attack posture: the rear choke's intermediate state with the right arm around the neck.
    node = next(n for n in fsm.nodes.values() if n["kind"] == "intermediate" and "rear_choke" in n["members"])
    q_a, q_b = np.array(node["q_att"]), np.array(node["q_def"])
    T = writhe_matrix(skeleton.segments(q_a), skeleton.segments(q_b))
    repeats = 500 if quick else 5000

    def free_phase() -> object:
        location = fsm.locate(T, relation(skeleton, q_a, q_b))
        return fsm.attacks(location.node), fsm.counters(location.node)

    def attack_tick() -> object:
        free_phase()
        return fsm.next_tangles("rear_choke", T), fsm.progress("rear_choke", T)

    l_med, l_p99 = time_calls(lambda: fsm.locate(T, "behind"), repeats)
    f_med, f_p99 = time_calls(free_phase, repeats)
    a_med, a_p99 = time_calls(attack_tick, repeats)
    print(f"FSM of {len(fsm.nodes)} states, {len(fsm.edges)} edges, {len(fsm.move_names)} moves")
    print(f"(a) locate (route writhes S T Sᵀ + nearest node): median {l_med * 1e3:.1f} µs, p99 {l_p99 * 1e3:.1f} µs")
    print(f"(b) free-phase tick (relation, locate, attacks, counters): median {f_med * 1e3:.1f} µs, "
          f"p99 {f_p99 * 1e3:.1f} µs")
    print(f"(c) attack tick ((b) + next_tangles + progress): median {a_med * 1e3:.1f} µs, p99 {a_p99 * 1e3:.1f} µs "
          f"(target ≤ 200 µs)")
    return [Row("fsm locate", l_med, l_p99), Row("fsm free-phase lookup (relation, locate, attacks, counters)",
                                                 f_med, f_p99),
            Row("fsm per-tick lookup (locate, attacks, counters, next_tangles, progress)", a_med, a_p99,
                "target ≤ 0.2 ms")]
