// The lobby: play against a bot, create a match and share its link, join or watch an open match.
// It only talks HTTP; entering a match is a navigation to the match's link, handled by main.js.

import { createMatch, openMatches } from './api.js';
import { openHelp } from './help.js';
import { button, listItem } from './dom.js';
import { absoluteLink, EDITOR_LINK } from './links.js';
import { ReplayHistory } from './replay-history.js';

const $ = (id) => document.getElementById(id);
const REFRESH_MS = 4000;
/** The server-hosted opponent for "play against a bot": it attacks when it can and drags to escape. */
const BOT_KIND = 'sparring';
const NAME_KEY = 'topowrestle.name';
const LEVEL_KEY = 'topowrestle.botLevel';
const BOT_LEVELS = ['easy', 'normal', 'hard'];

const load = (key) => { try { return localStorage.getItem(key); } catch { return null; } };
const save = (key, value) => { try { localStorage.setItem(key, value); } catch { /* private mode */ } };

export class Lobby {
  /** @param {{enter: (path: string) => void}} options  navigate to a match link */
  constructor({ enter }) {
    this.enter = enter;
    this.root = $('lobby');
    this.timer = null;
    const level = $('bot-level');
    level.value = BOT_LEVELS.includes(load(LEVEL_KEY)) ? load(LEVEL_KEY) : 'normal';
    level.onchange = () => save(LEVEL_KEY, level.value);
    $('play-bot').onclick = () => this.create({ bot: BOT_KIND, botLevel: level.value },
      (match) => this.enter(match.links.seat0));
    $('create-match').onclick = () => this.create({}, (match) => this.share(match));
    $('open-help').onclick = openHelp;
    $('open-editor').onclick = () => this.enter(EDITOR_LINK);
    $('refresh-matches').onclick = () => this.refresh();
    $('copy-link').onclick = () => this.copy();
    const name = $('player-name');
    name.value = load(NAME_KEY) ?? '';
    name.onchange = () => save(NAME_KEY, name.value.trim());
    this.history = new ReplayHistory({ enter });
  }

  /** The display name the player typed (the server names seats "player 1/2" otherwise). */
  playerName() {
    return $('player-name').value.trim().slice(0, 24);
  }

  /** Shows the lobby, with an optional notice `{text, tone: 'error'|'info', action?: {label, path}}`. */
  show(notice = null) {
    this.root.hidden = false;
    this.notice(notice);
    $('share').hidden = true;
    this.refresh();
    this.history.refresh();
    clearInterval(this.timer);
    this.timer = setInterval(() => this.refresh(), REFRESH_MS);
  }

  hide() {
    this.root.hidden = true;
    clearInterval(this.timer);
  }

  notice(notice) {
    const el = $('lobby-notice');
    el.hidden = !notice;
    if (!notice) return;
    el.className = `notice ${notice.tone === 'info' ? 'info' : ''}`;
    el.replaceChildren(notice.text);
    if (notice.action) {
      const button = document.createElement('button');
      button.type = 'button';
      button.className = 'small-button';
      button.style.marginLeft = '0.75rem';
      button.textContent = notice.action.label;
      button.onclick = () => this.enter(notice.action.path);
      el.append(button);
    }
  }

  async create(options, then) {
    const buttons = [$('play-bot'), $('create-match')];
    buttons.forEach((b) => { b.disabled = true; });
    try {
      then(await createMatch(options));
    } catch (error) {
      this.notice({ text: `Could not create a match: ${error.message}` });
    } finally {
      buttons.forEach((b) => { b.disabled = false; });
    }
  }

  share(match) {
    this.notice(null);
    $('share').hidden = false;
    $('share-link').value = absoluteLink(match.links.seat1);
    $('watch-link').href = match.links.spectate;
    $('watch-link').onclick = (event) => { event.preventDefault(); this.enter(match.links.spectate); };
    $('enter-match').onclick = () => this.enter(match.links.seat0);
    $('share-link').select();
  }

  async copy() {
    const input = $('share-link');
    try {
      await navigator.clipboard.writeText(input.value);
    } catch {
      input.select(); // no clipboard permission (plain http): leave it selected for Ctrl+C
      document.execCommand?.('copy');
    }
    $('copy-link').textContent = 'Copied';
    setTimeout(() => { $('copy-link').textContent = 'Copy'; }, 1500);
  }

  async refresh() {
    const list = $('match-list');
    let matches;
    try {
      matches = await openMatches();
    } catch (error) {
      list.replaceChildren(listItem(error.message, 'muted'));
      return;
    }
    if (!matches.length) {
      list.replaceChildren(listItem('No open matches right now: create one, or play against a bot.', 'muted'));
      return;
    }
    list.replaceChildren(...matches.map((m) => this.matchItem(m)));
  }

  matchItem(match) {
    const li = document.createElement('li');
    const players = (match.players ?? []).filter((p) => p.taken).map((p) => p.name).filter(Boolean);
    const label = document.createElement('span');
    label.className = 'grow';
    label.textContent = players.length ? `${players.join(' vs ')} · waiting for an opponent` : 'empty match';
    const id = document.createElement('code');
    id.className = 'small muted';
    id.textContent = match.id;
    li.append(label, id,
      button('Join', () => this.enter(`/?match=${encodeURIComponent(match.id)}`), 'primary small-button'),
      button('Watch', () => this.enter(`/?match=${encodeURIComponent(match.id)}&spectate=1`), 'small-button'));
    return li;
  }
}
