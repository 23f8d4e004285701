"""The FSM's states and edges as typed values, shared by the builder (``fsm.build``), the file
(``fsm.store``) and the runtime (``fsm.runtime``), with their JSON form in ``shared/fsm.json``.

A node's ``tangle_list`` is its route-pair writhes (n_routes²,), row-major over (attacker route,
defender route); ``q_att`` / ``q_def`` (dof,) are the stored posture (attacker, defender) it was solved
in. Written floats are rounded to ``DIGITS`` decimals (1 µm, 1 µrad), so a rebuild from the same
sources gives the same bytes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal, cast

import numpy as np

NodeKind = Literal["untangled", "intermediate", "designed", "transit"]
EdgeKind = Literal["attack", "counter"]
NODE_KINDS: tuple[NodeKind, ...] = ("untangled", "intermediate", "designed", "transit")
EDGE_KINDS: tuple[EdgeKind, ...] = ("attack", "counter")
DIGITS = 6


def rounded(values: Iterable[float]) -> list[float]:
    """``values`` as a list rounded to ``DIGITS`` decimals, −0.0 written as 0.0."""
    return [round(float(v), DIGITS) + 0.0 for v in values]


@dataclass
class Node:
    """A state of the machine: the relation of attacker to defender, its tangle labels
    (``attacker_chain>defender_chain±``), ``members`` move → the subset of its tangles held here
    (transit states: the subset already secured), ``designed_for`` the moves whose designed state this
    is. Transit states (between two states of one move) also name their ``move``, the ``base`` node
    they leave (fewer tangles) and the node they lead ``toward``. Mutable while the builder merges."""

    id: str
    relation: str
    kind: NodeKind
    tangles: tuple[str, ...]
    q_att: np.ndarray
    q_def: np.ndarray
    tangle_list: np.ndarray
    members: dict[str, tuple[int, ...]] = field(default_factory=dict)
    designed_for: list[str] = field(default_factory=list)
    move: str | None = None
    base: str | None = None
    toward: str | None = None

    def to_dict(self) -> dict:
        """The node as one entry of the file's ``nodes``."""
        item: dict = {"id": self.id, "relation": self.relation, "kind": self.kind, "tangles": list(self.tangles),
                      "members": {m: list(s) for m, s in self.members.items()}, "designed_for": self.designed_for}
        if self.kind == "transit":
            item.update(move=self.move, base=self.base, toward=self.toward)
        item.update(q_att=rounded(self.q_att), q_def=rounded(self.q_def), tangle_list=rounded(self.tangle_list))
        return item

    @classmethod
    def from_dict(cls, item: dict) -> Node:
        """A node read from the file; ``ValueError`` / ``KeyError`` / ``TypeError`` when malformed."""
        if item["kind"] not in NODE_KINDS:
            raise ValueError(f"node {item['id']!r}: unknown kind {item['kind']!r}")
        return cls(str(item["id"]), str(item["relation"]), cast(NodeKind, item["kind"]),
                   tuple(str(t) for t in item["tangles"]), np.array(item["q_att"], float),
                   np.array(item["q_def"], float), np.array(item["tangle_list"], float),
                   {str(m): tuple(int(k) for k in s) for m, s in item["members"].items()},
                   [str(m) for m in item["designed_for"]], item.get("move"), item.get("base"), item.get("toward"))


@dataclass(frozen=True)
class Edge:
    """A directed edge ``source`` → ``target`` toward ``move``'s designed state (the reverse is the
    escape); ``targets`` index ``move``'s tangles (what the attacker tracks along it); ``distance`` the
    L∞ distance between the two nodes' tangle lists."""

    source: str
    target: str
    move: str
    kind: EdgeKind
    targets: tuple[int, ...]
    distance: float

    def to_dict(self) -> dict:
        return {"from": self.source, "to": self.target, "move": self.move, "kind": self.kind,
                "targets": list(self.targets), "distance": round(self.distance, DIGITS)}

    @classmethod
    def from_dict(cls, item: dict) -> Edge:
        if item["kind"] not in EDGE_KINDS:
            raise ValueError(f"edge {item['from']!r} → {item['to']!r}: unknown kind {item['kind']!r}")
        return cls(str(item["from"]), str(item["to"]), str(item["move"]), cast(EdgeKind, item["kind"]),
                   tuple(int(k) for k in item["targets"]), float(item["distance"]))
