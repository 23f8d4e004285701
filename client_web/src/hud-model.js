// What the HUD says, as pure functions of the server's snapshot and events (shared/protocol.md):
// no DOM here, so every wording and every rule of who-is-what is unit-tested. hud.js only paints.

import { chainText, moveTitle } from './move-icons.js';

/** Your role this instant: 'attacker' | 'defender' | 'free' | 'spectator'. */
export function roleOf(snapshot, seat) {
  if (seat === null || seat === undefined) return 'spectator';
  if (snapshot.attacker === null || snapshot.attacker === undefined) return 'free';
  return snapshot.attacker === seat ? 'attacker' : 'defender';
}

const ROLE_TEXT = { attacker: 'Attacker', defender: 'Defender', free: 'Free', spectator: 'Spectating' };

/** "1:05" for 65 s; seconds are rounded up so a timer never shows 0:00 while time is left. */
export function clockText(seconds) {
  if (seconds === null || seconds === undefined) return '–:––';
  const s = Math.max(0, Math.ceil(seconds));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, '0')}`;
}

/** A player's display name, "you" aware. */
export function playerName(snapshot, seat, you) {
  if (seat === you) return 'You';
  return snapshot.players?.[seat]?.name || `Player ${seat + 1}`;
}

const title = (catalogue, name) => moveTitle(catalogue.get(name) ?? { name });

/**
 * Everything the HUD shows for one snapshot. `context`: {seat (null: spectator), catalogue (Map
 * name → move), rules (welcome.rules)}.
 */
export function hudView(snapshot, { seat, catalogue, rules }) {
  const role = roleOf(snapshot, seat);
  const player = seat !== null && seat !== undefined;
  const other = player ? 1 - seat : null;
  const attack = snapshot.move ? {
    name: title(catalogue, snapshot.move),
    progress: clamp01(snapshot.progress ?? 0),
    lockAt: rules?.lock_progress ?? 0.9,
    lock: rules?.lock_hold_s ? clamp01((snapshot.lock ?? 0) / rules.lock_hold_s) : 0,
    tangles: (snapshot.tangles ?? []).map(tangleRow),
  } : null;
  const moves = snapshot.moves ?? [];
  let movesLabel = '';
  if (moves.length) {
    if (role === 'attacker') movesLabel = 'Switch to';
    else if (role === 'defender') movesLabel = 'Counter!';
    else movesLabel = 'Attack!';
  }
  return {
    role: { text: ROLE_TEXT[role], kind: role },
    phase: phaseText(snapshot, { seat, other, role, attack, moves }),
    names: [0, 1].map((s) => playerName(snapshot, s, seat)),
    score: `${snapshot.score?.[0] ?? 0} – ${snapshot.score?.[1] ?? 0}`,
    round: snapshot.round ? `Round ${snapshot.round}${rules?.max_rounds ? ` / ${rules.max_rounds}` : ''}` : 'Warm-up',
    timer: clockText(snapshot.phase === 'countdown' ? snapshot.countdown : snapshot.round_left),
    timerLow: snapshot.round_left !== null && snapshot.round_left !== undefined && snapshot.round_left <= 10,
    attack,
    moves: { names: moves, label: movesLabel },
    ready: player && snapshot.phase === 'waiting' && !snapshot.players?.[seat]?.ready,
    rematch: player && snapshot.phase === 'over' && !snapshot.players?.[seat]?.rematch,
    ik: { show: role === 'attacker' && !snapshot.paused, on: Boolean(snapshot.ik) },
  };
}

/**
 * The controls line under the HUD, for the device in hand: keys on a keyboard, the stick and taps on
 * a touch screen (no W A S D or 1–9 where there are no keys). `spectator`: watching, not playing.
 */
export function controlsHint({ spectator, touch }) {
  if (spectator) {
    return touch ? 'Spectating · drag to orbit · pinch to zoom · ⟲ reset the camera · ? help'
      : 'Spectating · drag to orbit · wheel to zoom · C reset the camera · H help';
  }
  return touch ? 'Drag your wrestler\'s limbs · stick: walk and turn · tap a move to pick it · ⟲ camera · ? help'
    : 'Drag your wrestler\'s limbs · W A S D walk · Q E turn · 1–9 pick a move · C camera · H help';
}

/** One active tangle as the HUD lists it: which chains, and the writhe now against its target. */
export function tangleRow(tangle) {
  const label = `${chainText(tangle.attacker_chain)} → ${chainText(tangle.defender_chain)}`;
  return { label, writhe: tangle.current?.[0] ?? 0, target: tangle.target?.[0] ?? 0 };
}

function phaseText(snapshot, { seat, other, role, attack, moves }) {
  const name = (s) => playerName(snapshot, s, seat);
  if (snapshot.paused) {
    const away = [0, 1].find((s) => snapshot.players?.[s]?.forfeit_in !== null && snapshot.players?.[s]?.forfeit_in !== undefined);
    if (away !== undefined) {
      const held = `seat held ${Math.ceil(snapshot.players[away].forfeit_in)} s`;
      if (away === seat) return `Paused: you are reconnecting (${held})`;
      if (seat === null || seat === undefined) return `Paused: ${name(away)} is reconnecting (${held})`;
      return `Paused: opponent reconnecting — ${name(away)}'s ${held}, the clock is stopped`;
    }
    return 'Paused';
  }
  switch (snapshot.phase) {
    case 'waiting': {
      if (seat === null || seat === undefined) return 'Waiting for the players';
      if (!snapshot.players?.[other]?.taken) return 'Waiting for your opponent to join: send them the link';
      if (snapshot.players?.[seat]?.ready) return `Waiting for ${name(other)} to press Ready`;
      return snapshot.players?.[other]?.ready ? `${name(other)} is ready: press Ready to start` : 'Press Ready when you are';
    }
    case 'countdown':
      return `Round ${snapshot.round} starts in ${Math.max(1, Math.ceil(snapshot.countdown ?? 0))}…`;
    case 'free':
      return role === 'spectator' ? 'Free: the wrestlers close in' : 'Free: walk up to your opponent and pull your limbs into position';
    case 'engaged':
      if (moves.length) return 'A hold is in reach: pick it before your opponent does!';
      return role === 'spectator' ? 'Engaged: a hold is in reach' : 'Your opponent has a hold in reach: move away or get an angle';
    case 'attack':
      if (role === 'attacker') return `You attack: ${attack?.name}. Keep it tangled to lock!`;
      if (role === 'defender') return `${attack?.name} on you: drag your limbs to escape!`;
      return `${name(snapshot.attacker)} attacks: ${attack?.name}`;
    case 'round_over':
      return `${roundText(snapshot.roundResult, seat, name) ?? 'Round over'} · next round soon`;
    case 'over':
      return resultText(snapshot.result ?? null, seat, name) ?? 'Match over';
    default:
      return snapshot.phase ?? '';
  }
}

/** Why the last round ended (its `round_over` event): who scored with a lock, or the clock ran out. */
export function roundText(round, seat, name) {
  if (!round) return null;
  if (round.reason === 'timeout' || round.winner === null || round.winner === undefined) {
    return `Round ${round.round}: time ran out, no point`;
  }
  const who = round.winner === seat ? 'you scored' : `${name(round.winner)} scored`;
  return `Round ${round.round}: ${who} with a lock`;
}

function resultText(result, seat, name) {
  if (!result) return null;
  const score = Array.isArray(result.score) ? ` ${result.score[0]}–${result.score[1]}` : '';
  if (result.winner === null || result.winner === undefined) return `Draw${score}`;
  if (seat === null || seat === undefined) return `${name(result.winner)} wins${score}`;
  return result.winner === seat ? `You win${score}!` : `You lose${score}`;
}

const clamp01 = (x) => Math.min(1, Math.max(0, x));

/**
 * What an event shows: `{banner: {text, sub, tone}}` for the big moments (lock, escape, rounds, the
 * result), `{toast: text}` for the small ones, or null. `context` as for hudView plus `snapshot`
 * (the latest, for names).
 */
export function eventMessage(event, { seat, catalogue, snapshot = {} }) {
  const you = (s) => s === seat;
  const name = (s) => playerName(snapshot, s, seat);
  const move = event.move ? title(catalogue, event.move) : '';
  switch (event.kind) {
    case 'countdown':
      return { banner: { text: `Round ${event.round}`, sub: 'get ready', tone: 'neutral' } };
    case 'round_started':
      return { banner: { text: 'Wrestle!', sub: '', tone: 'neutral' } };
    case 'move_started': {
      const verb = event.counter ? 'Counter' : 'Attack';
      // Whose pick won (the first the server received): said in so many words, the race is the game.
      if (you(event.seat)) return { banner: { text: `${verb}!`, sub: `your pick won: the ${move}`, tone: 'good' } };
      if (seat === null || seat === undefined) return { banner: { text: `${verb}!`, sub: `${name(event.seat)}: ${move}`, tone: 'bad' } };
      return { banner: { text: `${verb}!`, sub: `${name(event.seat)} picked first: ${move} — drag to escape`, tone: 'bad' } };
    }
    case 'move_switched':
      return { toast: `${you(event.seat) ? 'You switch' : `${name(event.seat)} switches`} to ${move}` };
    case 'lock':
      return { banner: { text: 'Lock!', sub: `${you(event.seat) ? 'you score' : `${name(event.seat)} scores`} with the ${move}`, tone: you(event.seat) ? 'good' : 'bad' } };
    case 'escape':
      return { banner: { text: 'Escaped!', sub: `${you(event.seat) ? 'you got' : `${name(event.seat)} got`} out of the ${move}${event.reason === 'stalled' ? ' (held it off)' : ''}`, tone: you(event.seat) ? 'good' : 'bad' } };
    case 'round_over':
      if (event.reason === 'lock') return null; // the lock banner just said it
      return { banner: { text: 'Time!', sub: `round ${event.round}: time ran out, no point`, tone: 'neutral' } };
    case 'match_over': {
      const text = resultText(event, seat, name) ?? 'Match over';
      const why = {
        forfeit: event.winner === seat ? 'your opponent left the match (forfeit)' : 'a player left the match (forfeit)',
        abandoned: 'both players left',
        points: 'decided by locks · press Rematch for another',
        rounds: 'after the last round, on points · press Rematch for another',
      }[event.reason] ?? 'press Rematch for another';
      return { banner: { text, sub: why, tone: event.winner === seat ? 'good' : 'neutral' } };
    }
    case 'player_joined':
      return you(event.seat) ? null : { toast: `${event.name || name(event.seat)} joined` };
    case 'player_away':
      return you(event.seat) ? null : { toast: `${name(event.seat)} lost the connection; their seat is held ${Math.round(event.hold_s ?? 30)} s` };
    case 'player_back':
      return you(event.seat) ? null : { toast: `${name(event.seat)} is back` };
    case 'player_left':
      return you(event.seat) ? null : { toast: `${name(event.seat)} left the match` };
    case 'seat_forfeited':
      return you(event.seat) ? null : { toast: `${name(event.seat)} did not come back: seat forfeited` };
    case 'ready':
      return you(event.seat) ? null : { toast: `${name(event.seat)} is ready` };
    case 'rematch_requested':
      return you(event.seat) ? null : { toast: `${name(event.seat)} wants a rematch` };
    case 'ik_mode':
      return you(event.seat) ? { toast: event.on ? 'IK mode on: drag your limbs freely' : 'IK mode off: following the hold again' } : null;
    default:
      return null;
  }
}

/** How long after the other player's pick won a refused pick of yours is explained by it (ms). */
export const LOST_PICK_MS = 2000;

/**
 * The toast for a refused pick: "too late" when the other player's pick won just before (`lastStart`:
 * {seat, at} of the latest move_started, `at` and `now` in ms), else null (the generic refusal text).
 */
export function lostPickText(error, { seat, snapshot = {}, lastStart = null, now }) {
  if (error?.code !== 'not_available' || !lastStart || seat === null || seat === undefined) return null;
  if (lastStart.seat === seat || now - lastStart.at > LOST_PICK_MS) return null;
  return `Too late: ${playerName(snapshot, lastStart.seat, seat)} picked first.`;
}
