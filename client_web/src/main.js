// Entry point: the URL decides what is on screen. "/" is the lobby; a match link ("/?match=ID…")
// is the match view; "/?editor=1" the posture editor; "/?replay=ID" a recorded match. Navigation between them uses the history API, so Back returns to the lobby
// and a reload of a match tab resumes its seat (the token is kept in sessionStorage).

import './styles.css';
import { toggleHelp } from './help.js';
import { createMatch } from './api.js';
import { EditorView } from './editor.js';
import { parseLink } from './links.js';
import { Lobby } from './lobby.js';
import { MatchView } from './match-view.js';
import { replayLink } from './replay-model.js';
import { ReplayView } from './replay-view.js';

let matchView = null;
let editorView = null;
let replayView = null;

const lobby = new Lobby({ enter: (path) => navigate(path) });

function navigate(path) {
  history.pushState(null, '', path);
  route();
}

function exitToLobby(notice) {
  matchView = null;
  history.pushState(null, '', '/');
  lobby.show(notice);
}

/** From the editor: a new match against a sparring bot that tries the saved `move` on the player. */
async function playAgainstBot(move) {
  try {
    navigate((await createMatch({ bot: 'sparring', botMove: move })).links.seat0);
  } catch (error) {
    exitToLobby({ text: `Could not create a match: ${error.message}`, tone: 'error' });
  }
}

function route(notice = null) {
  if (matchView) {
    // Leaving a match by navigation (Back button, another link): the seat stays held for a resume.
    matchView.dispose();
    matchView = null;
  }
  if (editorView) {
    editorView.dispose();
    editorView = null;
  }
  if (replayView) {
    replayView.dispose();
    replayView = null;
  }
  const replay = replayLink(location.search);
  if (replay) {
    if (replay.bad) {
      lobby.show({ text: replay.bad, tone: 'error' });
      return;
    }
    lobby.hide();
    replayView = new ReplayView(replay, { exit: (notice) => { replayView = null; history.pushState(null, '', '/'); lobby.show(notice); } });
    return;
  }
  const link = parseLink(location.search);
  if (link.kind === 'editor') {
    lobby.hide();
    editorView = new EditorView({ exit: () => navigate('/'), play: playAgainstBot });
    return;
  }
  if (link.kind !== 'match') {
    lobby.show(link.kind === 'bad' ? { text: link.reason, tone: 'error' } : notice);
    return;
  }
  lobby.hide();
  matchView = new MatchView(link, { exit: exitToLobby, navigate, name: lobby.playerName() });
}

window.addEventListener('popstate', () => route());
window.addEventListener('keydown', (event) => {
  // H opens the help from the lobby too (the match view has its own keyboard handling).
  if (!matchView && !editorView && !replayView && event.code === 'KeyH' && !(event.target instanceof HTMLInputElement)) toggleHelp();
});
// For the browser tests and curious players: the live match view, read-only by convention.
Object.defineProperty(window, 'topowrestle', { get: () => ({ match: matchView, editor: editorView, replay: replayView }) });
route();
