// Match history: the lobby's list of recorded matches (thumbnail of the highlight, players, moves,
// result, duration, Watch) and the "Watch the replay" button at the end of a live match.

import { button, listItem } from './dom.js';
import { listReplays } from './replay-api.js';
import { replayPath, timeText } from './replay-model.js';

const PAGE = 8;

/** One line about a replay: "A vs B · 1:23.4 · A won 2–0 (points) · rear choke, full nelson". */
export function replaySummary(replay, moveTitle = (name) => name) {
  const names = (replay.players ?? []).map((p, s) => p?.name || `Player ${s + 1}`);
  const result = replay.result;
  let outcome = { running: 'being played', interrupted: 'cut off (server stopped)', unfinished: 'not finished' }[replay.status] ?? '';
  if (result) {
    const score = Array.isArray(result.score) ? ` ${result.score[0]}–${result.score[1]}` : '';
    outcome = result.winner === null || result.winner === undefined
      ? `draw${score}` : `${names[result.winner] ?? `Player ${result.winner + 1}`} won${score} (${result.reason})`;
  }
  const moves = (replay.moves ?? []).map(moveTitle).join(', ');
  return [names.join(' vs ') || 'unknown players', timeText(replay.duration_s ?? 0), outcome, moves].filter(Boolean).join(' · ');
}

export class ReplayHistory {
  /** Adds the "Recent matches" card to the lobby. @param {{enter: (path: string) => void}} options */
  constructor({ enter }) {
    this.enter = enter;
    this.card = document.createElement('section');
    this.card.className = 'card';
    this.card.id = 'replay-history';
    const head = document.createElement('div');
    head.className = 'card-head';
    const h2 = document.createElement('h2');
    h2.textContent = 'Recent matches';
    head.append(h2, button('Refresh', () => this.refresh(), 'ghost small-button'));
    this.list = document.createElement('ul');
    this.list.id = 'replay-list';
    this.list.className = 'replay-list';
    this.more = button('Older matches', () => this.refresh(this.next), 'ghost small-button');
    this.more.hidden = true;
    this.card.append(head, this.list, this.more);
    const lobby = document.getElementById('lobby');
    lobby.insertBefore(this.card, lobby.querySelector('footer'));
    this.next = null;
  }

  async refresh(before = null) {
    let page;
    try {
      page = await listReplays({ limit: PAGE, before });
    } catch (error) {
      this.list.replaceChildren(listItem(error.code === 'replays_disabled' ? 'This server does not record matches.' : error.message, 'muted'));
      this.more.hidden = true;
      return;
    }
    const items = page.replays.map((r) => this.item(r));
    if (before === null) this.list.replaceChildren(...items); else this.list.append(...items);
    if (!this.list.children.length) this.list.replaceChildren(listItem('No recorded matches yet: every match played here is kept.', 'muted'));
    this.next = page.next_before;
    this.more.hidden = this.next === null;
  }

  item(replay) {
    const li = document.createElement('li');
    li.dataset.replay = String(replay.id);
    const img = document.createElement('img');
    img.loading = 'lazy';
    img.alt = 'the highlight of this match';
    img.src = replay.links.thumbnail;
    img.onerror = () => img.remove(); // no frames yet
    const label = document.createElement('span');
    label.className = 'grow small';
    label.textContent = replaySummary(replay);
    li.append(img, label, button('Watch', () => this.enter(replay.links.watch), 'primary small-button'));
    return li;
  }
}

/**
 * At the end of a live match: a "Watch the replay" button beside Rematch, for the replay of `matchId`
 * just recorded. Resolves with the button (or null when there is none); `remove()` it on a rematch.
 */
export async function offerReplay(matchId, navigate) {
  let page;
  try {
    page = await listReplays({ limit: 1, match: matchId });
  } catch {
    return null; // not recording: nothing to offer
  }
  const replay = page.replays[0];
  const actions = document.querySelector('#match .hud-actions');
  if (!replay || !actions) return null;
  document.getElementById('hud-watch-replay')?.remove();
  const watch = button('Watch the replay', () => navigate(replayPath(replay.id)), 'small-button');
  watch.id = 'hud-watch-replay';
  actions.append(watch);
  return watch;
}
