"""The machine as a picture, like the paper's Fig. 5: Graphviz DOT, rendered to SVG/PNG by ``dot``.

One cluster per relation (attacker behind / in front / at the side); a state is labelled by the
tangles it holds (attacker chain × defender chain and the writhe sign), a designed state also by its
moves' names; transit states are small dots; attack edges are labelled by their move, counter edges
are dashed and red.
"""

from __future__ import annotations

import shutil
import subprocess

from topowrestle.fsm.store import FsmError

_CHAIN = {"left_arm": "L arm", "right_arm": "R arm", "neck_head": "neck", "torso": "torso",
          "left_leg": "L leg", "right_leg": "R leg"}
_RELATION = {"behind": "attacker behind", "front": "facing", "left": "attacker at the left",
             "right": "attacker at the right"}
# Colour-blind-safe palette (Okabe–Ito), cycled over moves in name order.
_COLOURS = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#000000", "#999999")


def _tangle_text(label: str) -> str:
    """``right_arm>neck_head+`` → ``R arm × neck +``."""
    chains, sign = label[:-1], label[-1]
    a, d = chains.split(">")
    return f"{_CHAIN.get(a, a)} × {_CHAIN.get(d, d)} {'+' if sign == '+' else '−'}"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(doc: dict) -> str:
    """DOT source of the FSM document (``store`` format). Deterministic."""
    moves = doc["moves"]
    colour = {name: _COLOURS[k % len(_COLOURS)] for k, name in enumerate(sorted(moves))}
    out = ["digraph fsm {", '  graph [rankdir=LR, fontname="Helvetica", fontsize=11, nodesep=0.25, ranksep=0.5];',
           '  node [fontname="Helvetica", fontsize=9, shape=box, style="rounded"];',
           '  edge [fontname="Helvetica", fontsize=8, arrowsize=0.6];']
    for rel in ("behind", "front", "left", "right"):
        nodes = [n for n in doc["nodes"] if n["relation"] == rel]
        if not nodes:
            continue
        out.append(f"  subgraph cluster_{rel} {{")
        out.append(f'    label={_quote(_RELATION[rel])}; style="rounded,dashed"; color="#888888";')
        for n in nodes:
            if n["kind"] == "transit":
                out.append(f'    {_quote(n["id"])} [shape=point, width=0.08, label=""];')
                continue
            lines = [_tangle_text(t) for t in n["tangles"]] or ["untangled"]
            attrs = ""
            if n["designed_for"]:
                names = ", ".join(moves[m]["move"]["display_name"] for m in n["designed_for"])
                lines.append(f"[{names}]")
                attrs = ', style="rounded,bold,filled", fillcolor="#F0F0F0"'
            elif n["kind"] == "untangled":
                attrs = ', shape=ellipse, style="filled", fillcolor="#FFFFFF"'
            out.append(f'    {_quote(n["id"])} [label={_quote(chr(10).join(lines))}{attrs}];')
        out.append("  }")
    labelled: set[tuple[str, str]] = set()
    for e in doc["edges"]:
        c = "#D00000" if e["kind"] == "counter" else colour[e["move"]]
        # Label each move once per path segment into a lattice state (not on every transit hop).
        key = (e["move"], e["to"])
        to_transit = next(n for n in doc["nodes"] if n["id"] == e["to"])["kind"] == "transit"
        label = "" if to_transit or key in labelled else moves[e["move"]]["move"]["name"]
        labelled.add(key)
        style = ', style=dashed, constraint=false' if e["kind"] == "counter" else ""
        out.append(f'  {_quote(e["from"])} -> {_quote(e["to"])} [color="{c}", fontcolor="{c}", '
                   f'label={_quote(label)}{style}];')
    out.append("}")
    return "\n".join(out) + "\n"


def render(dot_source: str, fmt: str) -> bytes:
    """Render DOT to ``fmt`` ("svg" or "png") with Graphviz's ``dot``; FsmError if it is missing."""
    exe = shutil.which("dot")
    if exe is None:
        raise FsmError("Graphviz `dot` is not installed (Debian: `apt-get install graphviz`); "
                       "`--format dot` works without it")
    proc = subprocess.run([exe, f"-T{fmt}"], input=dot_source.encode(), capture_output=True, check=False)
    if proc.returncode != 0:
        raise FsmError(f"dot failed: {proc.stderr.decode(errors='replace').strip()}")
    return proc.stdout
