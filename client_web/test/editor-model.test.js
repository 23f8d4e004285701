import { describe, expect, it } from 'vitest';
import {
  addTangle, defaultDraft, displayProblem, draftFromMove, draftMessage, gripOf, heatColor, nameFromDisplay, nameProblem,
  pairCoords, pairTable, placeMessage, placementOf, rebuildText, removeTangle, saveErrorText, saveRequest, setGrip, setPlacement,
  setTangleChains, setTangleValue, sliderSpecs, statusText, targetsFromPairs, togglePair, writheLimit,
} from '../src/editor-model.js';
import { parseLink } from '../src/links.js';

/** The server's editor_welcome / GET /api/editor fields the model reads (shared/protocol.md §10). */
const CHAINS = { left_arm: 4, right_arm: 4, neck_head: 2, torso: 2, left_leg: 3, right_leg: 3 };
const RELATIONS = ['behind', 'front', 'left', 'right'];
const INFO = {
  chains: CHAINS,
  relations: RELATIONS,
  ranges: { distance: [0.2, 0.9], writhe: [-3, 3], center: [-0.5, 0.5], density: [-Math.PI / 4, Math.PI / 4], sigma: 0.2, tangles: [1, 6] },
  tangled_writhe: 0.05,
  place_extent: 1.5,
  format: {
    format: 1, name_pattern: '^[a-z][a-z0-9_]{0,47}$', max_name_chars: 48, max_display_chars: 40, max_description_chars: 400,
    relations: RELATIONS, chains: CHAINS,
    ranges: { distance: [0.2, 1.5], writhe: [-3, 3], center: [-0.5, 0.5], density: [-Math.PI / 4, Math.PI / 4], tangles: [1, 6] },
  },
};

describe('the draft', () => {
  it('starts behind the defender with the right arm at the neck, untangled', () => {
    const draft = defaultDraft(INFO);
    expect(draft.start).toEqual({ relation: 'behind', distance: 0.3 });
    expect(draft.tangles).toEqual([{ attacker: 'right_arm', defender: 'neck_head', writhe: 0, center: [0, 0], density: 0 }]);
  });

  it('bounds the writhe slider by σ per segment pair, and the others by the move format', () => {
    expect(writheLimit(INFO, 'right_arm', 'neck_head')).toBeCloseTo(1.6);
    expect(writheLimit(INFO, 'left_arm', 'right_arm')).toBeCloseTo(3.0); // 0.2·16 = 3.2, capped at 3
    const [w, c1, c2, d] = sliderSpecs(INFO, defaultDraft(INFO).tangles[0]);
    expect([w.min, w.max]).toEqual([-writheLimit(INFO, 'right_arm', 'neck_head'), writheLimit(INFO, 'right_arm', 'neck_head')]);
    expect([c1.min, c1.max, c2.min, c2.max]).toEqual([-0.5, 0.5, -0.5, 0.5]);
    expect(d.max).toBeCloseTo(Math.PI / 4);
  });

  it('clamps and rounds slider values without touching the original draft', () => {
    const draft = defaultDraft(INFO);
    const next = setTangleValue(INFO, draft, 0, 'writhe', 0.38000001);
    expect(next.tangles[0].writhe).toBe(0.38);
    expect(draft.tangles[0].writhe).toBe(0);
    expect(setTangleValue(INFO, draft, 0, 'c2', 9).tangles[0].center).toEqual([0, 0.5]);
    expect(setTangleValue(INFO, draft, 0, 'density', -5).tangles[0].density).toBeCloseTo(-0.79, 2);
    expect(setPlacement(INFO, draft, 'front', 3).start).toEqual({ relation: 'front', distance: 0.9 });
  });

  it('adds tangles on free chain pairs up to six, keeps one, and refuses a repeated pair', () => {
    let draft = defaultDraft(INFO);
    for (let k = 0; k < 8; k += 1) draft = addTangle(INFO, draft);
    expect(draft.tangles).toHaveLength(6);
    const pairs = draft.tangles.map((t) => `${t.attacker}>${t.defender}`);
    expect(new Set(pairs).size).toBe(6);
    expect(setTangleChains(INFO, draft, 1, 'right_arm', 'neck_head')).toBe(draft); // tangle 0 has that pair
    let one = defaultDraft(INFO);
    one = removeTangle(one, 0);
    expect(one.tangles).toHaveLength(1);
  });

  it('clamps the writhe to the reach of newly picked chains', () => {
    const draft = setTangleValue(INFO, setTangleChains(INFO, defaultDraft(INFO), 0, 'right_arm', 'left_arm'), 0, 'writhe', 2.5);
    expect(setTangleChains(INFO, draft, 0, 'right_arm', 'torso').tangles[0].writhe).toBeCloseTo(1.6);
  });
});

describe('messages and saving', () => {
  it('sends the draft as the protocol says and saves it as a move file', () => {
    const draft = defaultDraft(INFO);
    expect(draftMessage(3, draft, 0)).toEqual({ type: 'draft', mode: 'tune', seq: 3, selected: 0, move: draft });
    const body = saveRequest(INFO, draft, { name: 'one_arm_choke', displayName: ' One-arm choke ', replace: false });
    expect(body).toEqual({ move: { format: 1, name: 'one_arm_choke', display_name: 'One-arm choke', start: draft.start, tangles: draft.tangles }, replace: false });
  });

  it('explains invalid names the way the server refuses them', () => {
    expect(nameProblem(INFO, '', [])).toMatch(/name/);
    expect(nameProblem(INFO, '../etc', [])).toMatch(/path separators/);
    expect(nameProblem(INFO, 'a/b', [])).toMatch(/path separators/);
    expect(nameProblem(INFO, 'Choke', [])).toMatch(/lower-case/);
    expect(nameProblem(INFO, 'a'.repeat(49), [])).toMatch(/48/);
    expect(nameProblem(INFO, 'rear_choke', ['rear_choke'])).toMatch(/built-in/);
    expect(nameProblem(INFO, 'one_arm_choke', ['rear_choke'])).toBeNull();
    expect(displayProblem(INFO, '  ')).toMatch(/display name/);
    expect(displayProblem(INFO, 'x'.repeat(41))).toMatch(/40/);
    expect(nameFromDisplay(INFO, 'One-arm Choke!')).toBe('one_arm_choke');
    expect(nameFromDisplay(INFO, '3 way lock')).toBe('way_lock');
  });

  it('takes the name rules and the format version from the server, not from copies of them', () => {
    const other = { ...INFO, format: { ...INFO.format, format: 2, name_pattern: '^[a-z]+$', max_name_chars: 8, max_display_chars: 12 } };
    expect(nameProblem(other, 'abc_d', [])).toMatch(/lower-case/);
    expect(nameProblem(other, 'abcdefghi', [])).toMatch(/at most 8/);
    expect(nameProblem(INFO, 'abcdefghi', [])).toBeNull();
    expect(displayProblem(other, 'x'.repeat(13))).toMatch(/at most 12/);
    expect(displayProblem(INFO, 'x'.repeat(13))).toBeNull();
    expect(nameFromDisplay(other, 'A very long display name')).toBe('a_very_l');
    expect(saveRequest(other, defaultDraft(INFO), { name: 'x', displayName: 'X' }).move.format).toBe(2);
  });

  it('colours the heat map by sign, saturating at σ', () => {
    expect(heatColor(0.2, 0.2)).toEqual([242, 194, 48]);
    expect(heatColor(-1, 0.2)).toEqual([160, 110, 240]);
    expect(heatColor(0, 0.2)).toEqual([34, 31, 46]);
  });

  it('words the server\'s save refusals for the author', () => {
    expect(saveErrorText({ code: 'move_exists' }, 'mine')).toMatch(/overwrite/);
    expect(saveErrorText({ code: 'invalid_move', message: 'tangles[0].writhe must lie in [-1.6, 1.6]' }, 'x'))
      .toBe('The move was not saved: tangles[0].writhe must lie in [-1.6, 1.6]');
  });

  it('describes rebuild jobs', () => {
    expect(rebuildText({ state: 'running', done: 3, total: 13 })).toMatch(/3 of 13/);
    expect(rebuildText({ state: 'failed', error: 'boom' })).toMatch(/boom.*previous FSM/);
    expect(rebuildText({ state: 'failed', error: 'boom' })).not.toMatch(/saved moves/);
    expect(rebuildText({ state: 'failed', error: 'boom', user_moves: ['mine'] })).toMatch(/delete the move.*saved moves/);
    expect(rebuildText({ state: 'succeeded', seconds: 15.2 })).toMatch(/15\.2 s/);
  });

  it('opens the editor at /?editor=1', () => {
    expect(parseLink('?editor=1')).toEqual({ kind: 'editor' });
    expect(parseLink('?editor=0')).toEqual({ kind: 'lobby' });
  });
});

describe('draftFromMove', () => {
  it('copies a saved move\'s placement and tangles, so editing the draft leaves the move alone', () => {
    const move = { name: 'mine', display_name: 'Mine', start: { relation: 'left', distance: 0.4 },
      tangles: [{ attacker: 'left_arm', defender: 'torso', writhe: -0.3, center: [0.1, -0.2], density: 0.5 }] };
    const draft = draftFromMove(move);
    expect(draft).toEqual({ start: move.start, tangles: move.tangles });
    draft.tangles[0].center[0] = 0.4;
    draft.start.distance = 0.8;
    expect(move.tangles[0].center[0]).toBe(0.1);
    expect(move.start.distance).toBe(0.4);
    expect(Object.keys(draft)).toEqual(['start', 'tangles']);
  });
});

/** A frame's `pairs` table: every chain pair untangled but right arm × neck head and left arm × torso. */
function pairsWith(entries) {
  const chains = Object.keys(CHAINS);
  const coords = chains.map(() => chains.map(() => [0.01, 0, 0, 0]));
  for (const [a, d, value] of entries) coords[chains.indexOf(a)][chains.indexOf(d)] = value;
  return { chains, coords };
}
const PAIRS = pairsWith([['right_arm', 'neck_head', [0.4567, 0.031, 0.048, -0.6354]], ['left_arm', 'torso', [-0.2, 0.9, 0, 0]]]);

describe('posing both wrestlers', () => {
  it('tables every chain pair, marking the tangled ones and the picked ones', () => {
    const rows = pairTable(INFO, defaultDraft(INFO), PAIRS);
    expect(rows.map((r) => r.attacker)).toEqual(Object.keys(CHAINS));
    const arm = rows.find((r) => r.attacker === 'right_arm').cells;
    expect(arm.find((c) => c.defender === 'neck_head')).toMatchObject({ w: 0.4567, tangled: true, picked: true });
    expect(arm.find((c) => c.defender === 'torso')).toMatchObject({ tangled: false, picked: false });
    expect(rows.flatMap((r) => r.cells).filter((c) => c.tangled)).toHaveLength(2);
    expect(pairCoords(PAIRS, 'left_arm', 'torso')).toEqual([-0.2, 0.9, 0, 0]);
    expect(pairCoords(PAIRS, 'tail', 'torso')).toBeNull();
  });

  it('picks a pair at its measured coordinates (clamped to the ranges) and unpicks it, keeping at least one', () => {
    const draft = defaultDraft(INFO);
    const two = togglePair(INFO, draft, 'left_arm', 'torso', PAIRS);
    expect(two.tangles[1]).toEqual({ attacker: 'left_arm', defender: 'torso', writhe: -0.2, center: [0.5, 0], density: 0 });
    expect(togglePair(INFO, two, 'left_arm', 'torso', PAIRS)).toEqual(draft);
    expect(togglePair(INFO, draft, 'right_arm', 'neck_head', PAIRS)).toBe(draft); // the last tangle stays
    let full = draft;
    for (const d of ['left_arm', 'right_arm', 'torso', 'left_leg', 'right_leg']) full = togglePair(INFO, full, 'right_arm', d, PAIRS);
    expect(full.tangles).toHaveLength(6);
    expect(togglePair(INFO, full, 'left_arm', 'left_leg', PAIRS)).toBe(full);
  });

  it('starts the sliders where the posed bodies are', () => {
    const tuned = targetsFromPairs(INFO, defaultDraft(INFO), PAIRS);
    expect(tuned.tangles).toEqual([{ attacker: 'right_arm', defender: 'neck_head', writhe: 0.46, center: [0.03, 0.05], density: -0.64 }]);
  });

  it("places the attacker in the defender's root frame from a frame's q", () => {
    const dof = 42;
    const q = new Float32Array(2 * dof);
    // Defender at (1, 2) facing +y; attacker 0.5 m behind it (at (1, 1.5)), facing the same way.
    q.set([1, 2, 0.93, Math.PI / 2], dof);
    q.set([1, 1.5, 0.93, Math.PI / 2], 0);
    const placed = placementOf(q, dof);
    expect(placed.x).toBeCloseTo(-0.5, 5);
    expect(placed.y).toBeCloseTo(0, 5);
    expect(placed.yaw).toBeCloseTo(0, 5);
    expect(placeMessage(INFO, { x: '-2', y: 0.1, yaw: 4 })).toEqual({ type: 'place', x: -1.5, y: 0.1, yaw: Math.PI });
  });

  it('sets grips: a defender landmark or the other hand, the hands locked written once', () => {
    const draft = defaultDraft(INFO);
    const held = setGrip(draft, 'right_hand', { defender: 'neck' });
    expect(held.grips).toEqual([{ hand: 'right_hand', to: { defender: 'neck', fraction: 0.5 } }]);
    const locked = setGrip(setGrip(held, 'left_hand', { attacker: 'right_hand' }), 'right_hand', { attacker: 'left_hand' });
    expect(locked.grips).toEqual([{ hand: 'right_hand', to: { attacker: 'left_hand' } }]);
    expect(gripOf(locked, 'right_hand')).toEqual({ attacker: 'left_hand' });
    expect(gripOf(locked, 'left_hand')).toBeNull();
    expect('grips' in setGrip(locked, 'right_hand', null)).toBe(false);
    expect(draft.grips).toBeUndefined();
  });

  it('saves a posed move with its posture, its tangles naming only chains, and its grips', () => {
    const posture = { attacker: { root: { x: -0.34 }, joints: { elbow_r_flex: 1.47 } }, defender: { root: {}, joints: {} } };
    const draft = setGrip(defaultDraft(INFO), 'right_hand', { defender: 'neck' });
    const { move } = saveRequest(INFO, draft, { name: 'posed', displayName: 'Posed' }, posture);
    expect(move.tangles).toEqual([{ attacker: 'right_arm', defender: 'neck_head' }]);
    expect(move.designed_posture).toBe(posture);
    expect(move.grips).toEqual(draft.grips);
    expect(saveRequest(INFO, draft, { name: 'typed', displayName: 'Typed' }).move.tangles[0].writhe).toBe(0);
    // Edited again: the posed move's chains come back with neutral targets, its grips and shape with it.
    const again = draftFromMove({ ...move, shape: [{ check: 'near', says: 'x' }] });
    expect(again.tangles).toEqual([{ attacker: 'right_arm', defender: 'neck_head', writhe: 0, center: [0, 0], density: 0 }]);
    expect(again.grips).toEqual(draft.grips);
    expect(again.shape).toEqual([{ check: 'near', says: 'x' }]);
    expect(draftMessage(3, again, 0, 'pose')).toMatchObject({ type: 'draft', seq: 3, mode: 'pose' });
  });

  it('says settled only within tolerance, and which coordinate is not', () => {
    const frame = { mode: 'tune', progress: 0.97, solve_ms: 7, pairs: PAIRS, misses: [] };
    expect(statusText({ ...frame, settled: true, stopped: true }, INFO)).toBe('settled · progress 97 %');
    expect(statusText({ ...frame, settled: false, stopped: true, misses: ['right arm × neck head: density 0.52 vs −0.68'] }, INFO))
      .toBe('stopped short of the targets: right arm × neck head: density 0.52 vs −0.68');
    expect(statusText({ ...frame, settled: false, stopped: false }, INFO)).toMatch(/^solving… 97 %/);
    expect(statusText({ ...frame, mode: 'pose', posed: true }, INFO)).toBe('posed · 2 chain pairs tangled');
    expect(statusText({ ...frame, mode: 'pose', posed: true, posture_problem: 'overlap' }, INFO)).toMatch(/cannot be saved: overlap$/);
  });
});
