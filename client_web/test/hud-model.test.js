import { describe, expect, it } from 'vitest';
import { clockText, controlsHint, eventMessage, hudView, LOST_PICK_MS, lostPickText, roleOf, tangleRow } from '../src/hud-model.js';

const catalogue = new Map([['rear_choke', { name: 'rear_choke', display_name: 'Rear-choke hold' }]]);
const rules = { lock_progress: 0.9, lock_hold_s: 3, max_rounds: 3 };
const players = [{ taken: true, name: 'Ana', ready: false }, { taken: true, name: 'Bo', ready: false }];
const base = { phase: 'free', attacker: null, move: null, score: [1, 0], round: 2, round_left: 65.2, players, moves: [] };

describe('roleOf', () => {
  it('is free before an attack, attacker or defender during one, spectating without a seat', () => {
    expect(roleOf(base, 0)).toBe('free');
    expect(roleOf({ ...base, attacker: 1 }, 1)).toBe('attacker');
    expect(roleOf({ ...base, attacker: 1 }, 0)).toBe('defender');
    expect(roleOf({ ...base, attacker: 1 }, null)).toBe('spectator');
  });
});

describe('clockText', () => {
  it('shows minutes and seconds, rounding up', () => {
    expect(clockText(65.2)).toBe('1:06');
    expect(clockText(0.1)).toBe('0:01');
    expect(clockText(0)).toBe('0:00');
    expect(clockText(null)).toBe('–:––');
  });
});

describe('hudView', () => {
  it('shows an attack to both sides: name, progress, lock time, roles', () => {
    const snapshot = { ...base, phase: 'attack', attacker: 0, move: 'rear_choke', progress: 0.5, lock: 1.5, moves: ['rear_choke'] };
    const attacker = hudView(snapshot, { seat: 0, catalogue, rules });
    const defender = hudView({ ...snapshot, moves: [] }, { seat: 1, catalogue, rules });
    expect(attacker.role).toEqual({ text: 'Attacker', kind: 'attacker' });
    expect(defender.role).toEqual({ text: 'Defender', kind: 'defender' });
    expect(attacker.attack).toEqual({ name: 'Rear-choke hold', progress: 0.5, lockAt: 0.9, lock: 0.5, tangles: [] });
    expect(attacker.phase).toContain('You attack: Rear-choke hold');
    expect(defender.phase).toContain('Rear-choke hold on you');
    expect(attacker.moves).toEqual({ names: ['rear_choke'], label: 'Switch to' });
    expect(attacker.ik.show).toBe(true);
    expect(defender.ik.show).toBe(false);
  });

  it('names the players with "You" for yourself and shows score, round and timer', () => {
    const view = hudView(base, { seat: 1, catalogue, rules });
    expect(view.names).toEqual(['Ana', 'You']);
    expect(view.score).toBe('1 – 0');
    expect(view.round).toBe('Round 2 / 3');
    expect(view.timer).toBe('1:06');
    expect(view.attack).toBeNull();
  });

  it('offers Ready while waiting and Rematch once over, only to players who have not pressed them', () => {
    const waiting = { ...base, phase: 'waiting', round: 0, round_left: null };
    expect(hudView(waiting, { seat: 0, catalogue, rules }).ready).toBe(true);
    expect(hudView(waiting, { seat: null, catalogue, rules }).ready).toBe(false);
    const over = { ...base, phase: 'over', players: [{ ...players[0], rematch: true }, players[1]], result: { winner: 0, score: [2, 0] } };
    expect(hudView(over, { seat: 0, catalogue, rules }).rematch).toBe(false);
    expect(hudView(over, { seat: 1, catalogue, rules }).rematch).toBe(true);
    expect(hudView(over, { seat: 1, catalogue, rules }).phase).toBe('You lose 2–0');
  });

  it('explains a pause with who is reconnecting and how long the seat is held', () => {
    const paused = { ...base, paused: true, players: [players[0], { ...players[1], forfeit_in: 27.3 }] };
    expect(hudView(paused, { seat: 0, catalogue, rules }).phase)
      .toBe("Paused: opponent reconnecting — Bo's seat held 28 s, the clock is stopped");
    expect(hudView(paused, { seat: null, catalogue, rules }).phase).toBe('Paused: Bo is reconnecting (seat held 28 s)');
  });

  it('tells a waiting player the opponent has not joined yet', () => {
    const alone = { ...base, phase: 'waiting', players: [players[0], { taken: false }] };
    expect(hudView(alone, { seat: 0, catalogue, rules }).phase).toContain('send them the link');
  });
});

describe('tangleRow', () => {
  it('lists a tracked tangle by its chains with its writhe now and its target', () => {
    const tangle = { attacker_chain: 'right_arm', defender_chain: 'neck_head', current: [0.31, 0, 0, -0.2], target: [0.4, 0.05, 0.05, -0.4] };
    expect(tangleRow(tangle)).toEqual({ label: 'right arm → neck', writhe: 0.31, target: 0.4 });
  });
});

describe('eventMessage', () => {
  const context = { seat: 0, catalogue, snapshot: base };

  it('makes a banner of locks and escapes from your point of view', () => {
    expect(eventMessage({ kind: 'lock', seat: 0, move: 'rear_choke' }, context).banner)
      .toEqual({ text: 'Lock!', sub: 'you score with the Rear-choke hold', tone: 'good' });
    expect(eventMessage({ kind: 'escape', seat: 1, move: 'rear_choke' }, context).banner)
      .toEqual({ text: 'Escaped!', sub: 'Bo got out of the Rear-choke hold', tone: 'bad' });
  });

  it('announces an attack on you with what to do', () => {
    expect(eventMessage({ kind: 'move_started', seat: 1, move: 'rear_choke', counter: false }, context).banner.sub)
      .toBe('Bo picked first: Rear-choke hold — drag to escape');
    expect(eventMessage({ kind: 'move_started', seat: 0, move: 'rear_choke', counter: false }, context).banner.sub)
      .toBe('your pick won: the Rear-choke hold');
  });

  it('explains a refused pick by the other player having picked first, just before', () => {
    const refused = { code: 'not_available' };
    const lastStart = { seat: 1, at: 1000 };
    expect(lostPickText(refused, { seat: 0, snapshot: base, lastStart, now: 1400 })).toBe('Too late: Bo picked first.');
    expect(lostPickText(refused, { seat: 0, snapshot: base, lastStart, now: 1000 + LOST_PICK_MS + 1 })).toBeNull();
    expect(lostPickText(refused, { seat: 0, snapshot: base, lastStart: { seat: 0, at: 1000 }, now: 1100 })).toBeNull();
    expect(lostPickText({ code: 'wrong_phase' }, { seat: 0, snapshot: base, lastStart, now: 1100 })).toBeNull();
    expect(lostPickText(refused, { seat: 0, snapshot: base, lastStart: null, now: 1100 })).toBeNull();
  });

  it('says the result of the match', () => {
    expect(eventMessage({ kind: 'match_over', winner: 0, reason: 'points', score: [2, 1] }, context).banner.text).toBe('You win 2–1!');
    expect(eventMessage({ kind: 'match_over', winner: 0, reason: 'forfeit', score: [0, 0] }, context).banner.sub)
      .toBe('your opponent left the match (forfeit)');
    expect(eventMessage({ kind: 'round_over', round: 2, winner: null, reason: 'timeout' }, context).banner.sub)
      .toBe('round 2: time ran out, no point');
  });

  it('says why the last round ended while the next one is coming', () => {
    const over = { ...base, phase: 'round_over' };
    expect(hudView({ ...over, roundResult: { round: 1, winner: null, reason: 'timeout' } }, { seat: 0, catalogue, rules }).phase)
      .toBe('Round 1: time ran out, no point · next round soon');
    expect(hudView({ ...over, roundResult: { round: 1, winner: 1, reason: 'lock' } }, { seat: 0, catalogue, rules }).phase)
      .toBe('Round 1: Bo scored with a lock · next round soon');
    expect(hudView({ ...over, roundResult: { round: 1, winner: 0, reason: 'lock' } }, { seat: 0, catalogue, rules }).phase)
      .toBe('Round 1: you scored with a lock · next round soon');
  });

  it('toasts the other player coming and going, but not yourself', () => {
    expect(eventMessage({ kind: 'player_away', seat: 1, hold_s: 30 }, context))
      .toEqual({ toast: 'Bo lost the connection; their seat is held 30 s' });
    expect(eventMessage({ kind: 'player_away', seat: 0, hold_s: 30 }, context)).toBeNull();
  });

  it('leaves a lock\'s round_over to the lock banner and ignores unknown kinds', () => {
    expect(eventMessage({ kind: 'round_over', reason: 'lock', round: 1 }, context)).toBeNull();
    expect(eventMessage({ kind: 'round_over', reason: 'timeout', round: 1 }, context).banner.text).toBe('Time!');
    expect(eventMessage({ kind: 'something_new' }, context)).toBeNull();
  });
});

describe('controlsHint', () => {
  it('names keys on a keyboard and the stick and taps on a touch screen', () => {
    const keys = controlsHint({ spectator: false, touch: false });
    expect(keys).toContain('W A S D');
    expect(keys).toContain('1–9');
    const touch = controlsHint({ spectator: false, touch: true });
    expect(touch).toContain('stick');
    expect(touch).toContain('tap');
    for (const key of ['W A S D', 'Q E', '1–9', ' H ', ' C ']) expect(touch).not.toContain(key);
    expect(controlsHint({ spectator: true, touch: true })).not.toMatch(/wheel|\bC\b|\bH\b/);
    expect(controlsHint({ spectator: true, touch: false })).toContain('wheel');
  });
});
