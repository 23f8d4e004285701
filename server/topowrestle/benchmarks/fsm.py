"""The FSM's per-tick cost in a match, as the match asks it (``match.offers.Offers``): in the free phase
both relations + ``locate_pair`` + attacks (``Offers.free``); during an attack the relation + one
``where`` (located node, progress, next tangles, switches, counters: ``Offers.attack``). Target ≤ 0.2 ms
per tick."""

from __future__ import annotations

from topowrestle.benchmarks import Row, time_calls
from topowrestle.body import load_skeleton
from topowrestle.match.offers import Offers
from topowrestle.topology import writhe_matrix


def run(quick: bool) -> list[Row]:
    skeleton = load_skeleton()
    offers = Offers.load(skeleton)
    fsm = offers.fsm
    # A mid-attack posture: the rear choke's intermediate state with the right arm around the neck.
    node = next(n for n in fsm.nodes.values() if n.kind == "intermediate" and "rear_choke" in n.members)
    q_a, q_b = node.q_att, node.q_def
    T = writhe_matrix(skeleton.segments(q_a), skeleton.segments(q_b))
    repeats = 500 if quick else 5000

    l_med, l_p99 = time_calls(lambda: fsm.locate(T, "behind"), repeats)
    f_med, f_p99 = time_calls(lambda: offers.free(T, q_a, q_b), repeats)
    a_med, a_p99 = time_calls(lambda: offers.attack("rear_choke", T, q_a, q_b), repeats)
    print(f"FSM of {len(fsm.nodes)} states, {len(fsm.edges)} edges, {len(fsm.move_names)} moves")
    print(f"(a) locate (route writhes S T Sᵀ + nearest node): median {l_med * 1e3:.1f} µs, p99 {l_p99 * 1e3:.1f} µs")
    print(f"(b) free-phase tick (both relations, locate_pair, attacks of both seats): median {f_med * 1e3:.1f} µs, "
          f"p99 {f_p99 * 1e3:.1f} µs")
    print(f"(c) attack tick (relation + where: node, progress, next tangles, switches, counters): median "
          f"{a_med * 1e3:.1f} µs, p99 {a_p99 * 1e3:.1f} µs (target ≤ 200 µs)")
    return [Row("fsm locate", l_med, l_p99),
            Row("fsm free-phase lookup (relations, locate_pair, attacks)", f_med, f_p99),
            Row("fsm per-tick lookup (relation, where)", a_med, a_p99, "target ≤ 0.2 ms")]
