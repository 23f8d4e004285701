// The posture editor's state without the DOM: the draft move (placement + tangles), slider ranges and
// the move format's rules (name pattern, lengths, version) from the server's editor_welcome
// (`info.ranges`, `info.format`: shared/protocol.md §10), name checks by those rules, heat-map colours
// and texts. The server validates everything again; this only keeps the controls inside what it accepts.

/** Slider steps: writhe and center in hundredths, density in hundredths of a radian, distance in cm. */
export const STEPS = { writhe: 0.01, center: 0.01, density: 0.01, distance: 0.01 };

const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
const round = (v, step) => Math.round(v / step) * step;
/** Values go to the server rounded to their slider step (no 0.30000000000000004 in move files). */
const tidy = (v, step) => Number(round(v, step).toFixed(4));

/** The largest |writhe| a chain pair can reach: σ per segment pair (eq. 7), and the format's bound. */
export function writheLimit(info, attacker, defender) {
  const { sigma, writhe } = info.ranges;
  return Math.min(writhe[1], sigma * info.chains[attacker] * info.chains[defender]);
}

/** The draft a new editor starts from: behind the defender, the right arm at the neck, untangled. */
export function defaultDraft(info) {
  const chains = Object.keys(info.chains);
  const attacker = chains.includes('right_arm') ? 'right_arm' : chains[0];
  const defender = chains.includes('neck_head') ? 'neck_head' : chains[0];
  return {
    start: { relation: info.relations.includes('behind') ? 'behind' : info.relations[0], distance: 0.3 },
    tangles: [{ attacker, defender, writhe: 0, center: [0, 0], density: 0 }],
  };
}

/** The four sliders of one tangle (the paper's scroll bars): key, label, range, step. */
export function sliderSpecs(info, tangle) {
  const w = writheLimit(info, tangle.attacker, tangle.defender);
  const [clo, chi] = info.ranges.center;
  const [dlo, dhi] = info.ranges.density;
  return [
    { key: 'writhe', label: 'Writhe', min: -w, max: w, step: STEPS.writhe, hint: 'how much the chains twist around each other (signed)' },
    { key: 'c1', label: 'Center · attacker', min: clo, max: chi, step: STEPS.center, hint: 'where along the attacker chain: −½ root … ½ end' },
    { key: 'c2', label: 'Center · defender', min: clo, max: chi, step: STEPS.center, hint: 'where along the defender chain: −½ root … ½ end' },
    { key: 'density', label: 'Density', min: dlo, max: dhi, step: STEPS.density, hint: '+π/4 attacker wraps one spot, −π/4 the reverse, 0 both twist' },
  ];
}

/** A tangle's slider value by key. */
export function sliderValue(tangle, key) {
  if (key === 'c1') return tangle.center[0];
  if (key === 'c2') return tangle.center[1];
  return tangle[key];
}

/** A copy of the draft with tangle `index`'s `key` set to `value`, clamped to its slider's range. */
export function setTangleValue(info, draft, index, key, value) {
  const tangles = draft.tangles.map((t) => ({ ...t, center: [...t.center] }));
  const t = tangles[index];
  const spec = sliderSpecs(info, t).find((s) => s.key === key);
  const v = tidy(clamp(Number(value), spec.min, spec.max), spec.step);
  if (key === 'c1') t.center[0] = v;
  else if (key === 'c2') t.center[1] = v;
  else t[key] = v;
  return { ...draft, tangles };
}

/** A copy with tangle `index`'s chains changed; its writhe is clamped to the new pair's reach. */
export function setTangleChains(info, draft, index, attacker, defender) {
  if (pairUsed(draft, attacker, defender, index)) return draft;
  const tangles = draft.tangles.map((t, k) => (k === index ? { ...t, attacker, defender, center: [...t.center] } : t));
  const limit = writheLimit(info, attacker, defender);
  tangles[index].writhe = tidy(clamp(tangles[index].writhe, -limit, limit), STEPS.writhe);
  return { ...draft, tangles };
}

export function setPlacement(info, draft, relation, distance) {
  const [lo, hi] = info.ranges.distance;
  return { ...draft, start: { relation, distance: tidy(clamp(Number(distance), lo, hi), STEPS.distance) } };
}

/** True when another tangle (not `except`) already pairs these chains: each pair appears once. */
export function pairUsed(draft, attacker, defender, except = -1) {
  return draft.tangles.some((t, k) => k !== except && t.attacker === attacker && t.defender === defender);
}

/** A copy with one more (untangled) tangle on the first free chain pair, or the same draft when full. */
export function addTangle(info, draft) {
  if (draft.tangles.length >= info.ranges.tangles[1]) return draft;
  const chains = Object.keys(info.chains);
  for (const attacker of chains) {
    for (const defender of chains) {
      if (!pairUsed(draft, attacker, defender)) {
        return { ...draft, tangles: [...draft.tangles, { attacker, defender, writhe: 0, center: [0, 0], density: 0 }] };
      }
    }
  }
  return draft;
}

/** A copy without tangle `index` (a move keeps at least one). */
export function removeTangle(draft, index) {
  if (draft.tangles.length <= 1) return draft;
  return { ...draft, tangles: draft.tangles.filter((_, k) => k !== index) };
}

/**
 * A saved move (its file's fields) as a draft to edit again: placement, tangles, grips and shape checks,
 * copied. A posed move's tangles name only their chains (the goals come from its posture): they start at
 * 0 here and the posture itself is loaded into the bodies (`load_posture`).
 */
export function draftFromMove(move) {
  const draft = {
    start: { relation: move.start.relation, distance: move.start.distance },
    tangles: move.tangles.map((t) => ({ attacker: t.attacker, defender: t.defender, writhe: t.writhe ?? 0,
      center: t.center ? [t.center[0], t.center[1]] : [0, 0], density: t.density ?? 0 })),
  };
  if (move.grips?.length) draft.grips = move.grips.map((g) => ({ hand: g.hand, to: { ...g.to } }));
  if (move.shape?.length) draft.shape = move.shape.map((c) => structuredClone(c));
  return draft;
}

/** The `draft` message (shared/protocol.md §10); `mode` "tune" (the QP tracks the targets) or "pose". */
export function draftMessage(seq, draft, selected, mode = 'tune') {
  return { type: 'draft', seq, selected, mode, move: draft };
}

/**
 * The body of POST /api/editor/moves. With a `posture` (the frame's `designed_posture`, once the
 * bodies were posed) the move carries it and its tangles name only their chains: their goals are
 * measured on the posture. Grips and shape checks go with the move when it has them.
 */
export function saveRequest(info, draft, { name, displayName, description = '', replace = false }, posture = null) {
  const move = { format: info.format.format, name, display_name: displayName.trim(), start: draft.start, tangles: draft.tangles };
  if (posture) {
    move.tangles = draft.tangles.map((t) => ({ attacker: t.attacker, defender: t.defender }));
    move.designed_posture = posture;
  }
  if (draft.grips?.length) move.grips = draft.grips;
  if (draft.shape?.length) move.shape = draft.shape;
  if (description.trim()) move.description = description.trim();
  return { move, replace };
}

// ------------------------------------------------------------------ posing both wrestlers

/** The measured (w, c1, c2, d) of a chain pair in a frame's `pairs` table, or null. */
export function pairCoords(pairs, attacker, defender) {
  const i = pairs?.chains.indexOf(attacker) ?? -1;
  const j = pairs?.chains.indexOf(defender) ?? -1;
  return i < 0 || j < 0 ? null : pairs.coords[i][j];
}

/**
 * The chain-pair table the page draws from a frame's `pairs`: rows the attacker chains, cells the
 * defender chains, each with its coordinates, whether it is tangled (|w| ≥ `info.tangled_writhe`) and
 * whether the draft has picked it as a tangle.
 */
export function pairTable(info, draft, pairs) {
  const tangled = info.tangled_writhe ?? 0.05;
  return pairs.chains.map((attacker, i) => ({
    attacker,
    cells: pairs.chains.map((defender, j) => {
      const [w, c1, c2, d] = pairs.coords[i][j];
      return { defender, w, c1, c2, d, tangled: Math.abs(w) >= tangled, picked: pairUsed(draft, attacker, defender) };
    }),
  }));
}

/** A tangle of `attacker` × `defender` whose targets are `coords` (measured), kept inside the sliders' ranges. */
function tangleAt(info, attacker, defender, coords) {
  const [w, c1, c2, d] = coords ?? [0, 0, 0, 0];
  const limit = writheLimit(info, attacker, defender);
  const [clo, chi] = info.ranges.center;
  const [dlo, dhi] = info.ranges.density;
  return {
    attacker, defender, writhe: tidy(clamp(w, -limit, limit), STEPS.writhe),
    center: [tidy(clamp(c1, clo, chi), STEPS.center), tidy(clamp(c2, clo, chi), STEPS.center)],
    density: tidy(clamp(d, dlo, dhi), STEPS.density),
  };
}

/**
 * Pick or unpick a chain pair as one of the move's tangles (a click on the table). A new one starts at
 * its measured coordinates; the last one cannot be unpicked (a move has at least one tangle), nor more
 * than the format's maximum picked: then the same draft comes back.
 */
export function togglePair(info, draft, attacker, defender, pairs) {
  const index = draft.tangles.findIndex((t) => t.attacker === attacker && t.defender === defender);
  if (index >= 0) return removeTangle(draft, index);
  if (draft.tangles.length >= info.ranges.tangles[1]) return draft;
  return { ...draft, tangles: [...draft.tangles, tangleAt(info, attacker, defender, pairCoords(pairs, attacker, defender))] };
}

/** The draft with every tangle's targets set to where the posed bodies are (entering the sliders). */
export function targetsFromPairs(info, draft, pairs) {
  return { ...draft, tangles: draft.tangles.map((t) => tangleAt(info, t.attacker, t.defender, pairCoords(pairs, t.attacker, t.defender))) };
}

/**
 * The attacker's placement in the defender's root frame — pelvis x, y (m) and heading (rad) relative to
 * the defender's — from a frame's `q` (float32, both wrestlers' `dof` entries: root x, y, z, yaw first).
 */
export function placementOf(q, dof) {
  const [ax, ay, , ayaw] = [q[0], q[1], q[2], q[3]];
  const [dx, dy, , dyaw] = [q[dof], q[dof + 1], q[dof + 2], q[dof + 3]];
  const c = Math.cos(dyaw);
  const s = Math.sin(dyaw);
  const yaw = Math.atan2(Math.sin(ayaw - dyaw), Math.cos(ayaw - dyaw));
  return { x: c * (ax - dx) + s * (ay - dy), y: -s * (ax - dx) + c * (ay - dy), yaw };
}

/** The `place` message, each value inside the server's bounds (±`info.place_extent` m, ±π). */
export function placeMessage(info, { x, y, yaw }) {
  const e = info.place_extent ?? 1.5;
  return { type: 'place', x: clamp(Number(x), -e, e), y: clamp(Number(y), -e, e), yaw: clamp(Number(yaw), -Math.PI, Math.PI) };
}

/** What a hand of the attacker grips in the draft: `{attacker: hand}`, `{defender: segment, …}` or null. */
export function gripOf(draft, hand) {
  return draft.grips?.find((g) => g.hand === hand)?.to ?? null;
}

/**
 * The draft with `hand`'s grip set to `to` (null: no grip): the other hand (`{attacker: hand}`) or a
 * defender segment's middle (`{defender: segment, fraction: 0.5}`). A hand gripping the other hand makes
 * that hand's own grip the same lock, so it is written once.
 */
export function setGrip(draft, hand, to) {
  let grips = (draft.grips ?? []).filter((g) => g.hand !== hand);
  if (to?.attacker) grips = grips.filter((g) => !(g.hand === to.attacker && g.to.attacker === hand));
  if (to) grips = [...grips, { hand, to: to.attacker ? { attacker: to.attacker } : { defender: to.defender, fraction: to.fraction ?? 0.5 } }];
  const next = { ...draft, grips };
  if (!grips.length) delete next.grips;
  return next;
}

/**
 * The status line under the heat map: solving, settled, or stopped short saying which coordinate of
 * which tangle is not within tolerance ("density 0.52 vs −0.68"); in pose mode how many pairs are tangled.
 */
export function statusText(frame, info) {
  if (frame.mode === 'pose') {
    const tangled = frame.pairs.coords.flat().filter(([w]) => Math.abs(w) >= (info.tangled_writhe ?? 0.05)).length;
    const posed = frame.posed ? 'posed' : 'drag a limb of either wrestler';
    return `${posed} · ${tangled} chain pair${tangled === 1 ? '' : 's'} tangled${frame.posture_problem ? ` · cannot be saved: ${frame.posture_problem}` : ''}`;
  }
  if (frame.settled) return `settled · progress ${Math.round(100 * frame.progress)} %`;
  if (frame.stopped) return `stopped short of the targets: ${frame.misses.join('; ')}`;
  return `solving… ${Math.round(100 * frame.progress)} % · ${frame.solve_ms.toFixed(1)} ms/frame`;
}

/** Why `name` cannot be saved (null: it can), as the server would say; `builtin` names are refused. */
export function nameProblem(info, name, builtin = []) {
  const { max_name_chars: most, name_pattern: pattern } = info.format;
  if (!name) return 'Give the move a name (lower-case letters, digits and _).';
  if (/[/\\]|\.\./.test(name)) return 'A move name cannot contain path separators or "..".';
  if (name.length > most) return `A move name has at most ${most} characters.`;
  if (!new RegExp(pattern).test(name)) return 'A move name starts with a lower-case letter and has only lower-case letters, digits and _.';
  if (builtin.includes(name)) return `“${name}” is a built-in move: choose another name.`;
  return null;
}

/** Why `text` cannot be the display name (null: it can). */
export function displayProblem(info, text) {
  const t = text.trim();
  const most = info.format.max_display_chars;
  if (!t) return 'Give the move a display name (shown on its icon).';
  if (t.length > most) return `The display name has at most ${most} characters.`;
  return null;
}

/** A move name made from a display name: "Rear neck crank!" → "rear_neck_crank". */
export function nameFromDisplay(info, text) {
  const slug = text.toLowerCase().normalize('NFKD').replace(/[^a-z0-9]+/g, '_').replace(/^[^a-z]+|_+$/g, '');
  return slug.slice(0, info.format.max_name_chars).replace(/_+$/, '');
}

/**
 * Heat-map colour of one writhe-matrix element, as [r, g, b] 0…255: the paper's Fig. 3 shows the
 * amplitude as darkness; we keep the sign too — positive toward the attacker's yellow, negative toward
 * the defender's purple — with the amplitude saturating at σ (the bound every element keeps).
 */
export function heatColor(value, sigma) {
  const a = clamp(Math.abs(value) / sigma, 0, 1) ** 0.7;
  const base = [34, 31, 46];
  const tip = value >= 0 ? [242, 194, 48] : [160, 110, 240];
  return base.map((b, k) => Math.round(b + a * (tip[k] - b)));
}

/** "0.38" with a sign only when negative, for the value labels. */
export function formatValue(v, digits = 2) {
  return (Math.abs(v) < 0.5 * 10 ** -digits ? 0 : v).toFixed(digits);
}

/** What to tell the author when the server refuses a save (its `detail.code`, shared/protocol.md §10). */
export function saveErrorText(error, name) {
  switch (error.code) {
    case 'move_exists': return `You already saved a move called “${name}”: tick “overwrite” to replace it, or choose another name.`;
    case 'builtin_move': return `“${name}” is a built-in move: choose another name.`;
    case 'library_full': return 'The move library is full: no more moves can be saved on this server.';
    default: return `The move was not saved: ${error.message}`;
  }
}

/** One line for a rebuild job's state (GET /api/editor/rebuild). */
export function rebuildText(job) {
  if (!job) return '';
  if (job.state === 'running') {
    return job.total ? `Rebuilding the FSM: ${job.done} of ${job.total} moves solved…` : 'Rebuilding the FSM…';
  }
  if (job.state === 'failed') {
    const fix = job.user_moves?.length ? ' Edit or delete the move it names under “Your saved moves”.' : '';
    return `The FSM rebuild failed: ${job.error}. The previous FSM stays in use.${fix}`;
  }
  return `FSM rebuilt in ${job.seconds.toFixed(1)} s.`;
}
