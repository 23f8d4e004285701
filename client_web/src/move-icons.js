// The possible moves as icons (the paper's Fig. 6: "the possible transitions are shown to the user
// and the user selects one of them by the mouse"). Each icon is drawn from the move's own data: the
// defender's body from the front (purple) with the chains the attacker tangles marked in yellow, a
// small top-down badge showing where the attacker stands, the move's name, and its number key.

const SVG_NS = 'http://www.w3.org/2000/svg';

/** Stick-figure polylines of a body seen from the front (its left on the viewer's right), 64 × 64. */
const CHAIN_LINES = {
  neck_head: [[32, 19], [32, 15]],
  torso: [[32, 39], [32, 19]],
  left_arm: [[32, 20], [40, 21], [43, 31], [45, 40], [46, 44]],
  right_arm: [[32, 20], [24, 21], [21, 31], [19, 40], [18, 44]],
  left_leg: [[36, 39], [37, 51], [37, 61], [40, 62]],
  right_leg: [[28, 39], [27, 51], [27, 61], [24, 62]],
};
const HEAD = { cx: 32, cy: 10, r: 5 };
const PELVIS = [[28, 39], [36, 39]];

/** Where the attacker's dot sits on the top-down badge, relative to the defender facing up. */
const RELATION_OFFSET = { behind: [0, 1], front: [0, -1], left: [-1, 0], right: [1, 0] };
const RELATION_TEXT = { behind: 'from behind', front: 'from the front', left: 'from the left', right: 'from the right' };

const CHAIN_TEXT = {
  left_arm: 'left arm', right_arm: 'right arm', neck_head: 'neck', torso: 'torso', left_leg: 'left leg',
  right_leg: 'right leg',
};

/** A chain's name for people ("right_arm" → "right arm", "neck_head" → "neck"). */
export const chainText = (name) => CHAIN_TEXT[name] ?? String(name).replaceAll('_', ' ');

const polyline = (points) => points.map(([x, y]) => `${x},${y}`).join(' ');

/**
 * The icon's SVG markup for a move of the welcome's catalogue, `{name, display_name?, relation?,
 * tangles?: [[attacker_chain, defender_chain], …]}`; fields it lacks are simply not drawn (a move
 * always gets at least a body).
 * `colors` is skeleton.json's `{attacker, defender}`.
 */
export function moveIconSvg(move, { attacker: ATTACKER_COLOR, defender: DEFENDER_COLOR }) {
  const tangled = new Set((move.tangles ?? []).map(([, defender]) => defender));
  const parts = [];
  for (const [chain, points] of Object.entries(CHAIN_LINES)) {
    const hot = tangled.has(chain);
    parts.push(`<polyline points="${polyline(points)}" fill="none" stroke="${hot ? ATTACKER_COLOR : DEFENDER_COLOR}" ` +
      `stroke-width="${hot ? 4.5 : 3}" stroke-linecap="round" stroke-linejoin="round"${hot ? ' class="hot"' : ''}/>`);
  }
  parts.push(`<polyline points="${polyline(PELVIS)}" stroke="${DEFENDER_COLOR}" stroke-width="3" stroke-linecap="round"/>`);
  const headHot = tangled.has('neck_head');
  parts.push(`<circle cx="${HEAD.cx}" cy="${HEAD.cy}" r="${HEAD.r}" fill="${headHot ? ATTACKER_COLOR : DEFENDER_COLOR}"/>`);
  const offset = RELATION_OFFSET[move.relation];
  if (offset) {
    // Top-down badge: the defender as a circle with a nose tick (facing up), the attacker as a dot.
    const [bx, by] = [9, 9];
    parts.push(`<circle cx="${bx}" cy="${by}" r="4" fill="none" stroke="${DEFENDER_COLOR}" stroke-width="1.5"/>`,
      `<line x1="${bx}" y1="${by - 4}" x2="${bx}" y2="${by - 7}" stroke="${DEFENDER_COLOR}" stroke-width="1.5"/>`,
      `<circle cx="${bx + offset[0] * 6.5}" cy="${by + offset[1] * 6.5}" r="2.3" fill="${ATTACKER_COLOR}"/>`);
  }
  return `<svg xmlns="${SVG_NS}" viewBox="0 0 64 64" width="64" height="64" aria-hidden="true">${parts.join('')}</svg>`;
}

/** One line saying what a move does, for the icon's tooltip: "from behind: right arm → neck, …". */
export function moveSummary(move) {
  const pairs = (move.tangles ?? []).map(([attacker, defender]) => `${chainText(attacker)} → ${chainText(defender)}`);
  const where = RELATION_TEXT[move.relation];
  return [where, pairs.join(', ')].filter(Boolean).join(': ');
}

/** Display name of a move, falling back to its id made readable ("rear_choke" → "Rear choke"). */
export function moveTitle(move) {
  if (move.display_name) return move.display_name;
  const text = String(move.name ?? '').replaceAll('_', ' ');
  return text.charAt(0).toUpperCase() + text.slice(1);
}

/**
 * The bar of offered moves. `show(names, kind)` lays out icons in the given order, so number key k
 * always picks the k-th icon on screen; `onPick(name)` fires for a click or a key.
 */
export class MoveBar {
  constructor(container, { catalogue, colors, onPick }) {
    this.container = container;
    this.catalogue = catalogue; // name → move description
    this.colors = colors;
    this.onPick = onPick;
    this.names = [];
    this.key = '';
  }

  /** The move descriptions and colours (from the welcome); icons are redrawn with them. */
  setCatalogue(catalogue, colors) {
    Object.assign(this, { catalogue, colors });
    this.key = '';
  }

  /** Shows `names` as icons; `label` says what they are ("Attack", "Counter", "Switch to"). */
  show(names, label = '') {
    const key = `${label}|${names.join(',')}`;
    if (key === this.key) return; // unchanged: keep the DOM (and any hover state) as it is
    this.key = key;
    this.names = [...names];
    this.container.replaceChildren();
    this.container.hidden = names.length === 0;
    if (!names.length) return;
    if (label) {
      const heading = document.createElement('div');
      heading.className = 'moves-label';
      heading.textContent = label;
      this.container.append(heading);
    }
    names.forEach((name, i) => {
      const move = this.catalogue.get(name) ?? { name };
      const button = document.createElement('button');
      button.type = 'button';
      button.className = 'move-icon';
      button.dataset.move = name;
      button.title = moveSummary(move) || moveTitle(move);
      button.innerHTML = `${moveIconSvg(move, this.colors)}<span class="move-name"></span>` + (i < 9 ? `<kbd>${i + 1}</kbd>` : '');
      button.querySelector('.move-name').textContent = moveTitle(move);
      button.addEventListener('click', () => this.onPick(name));
      this.container.append(button);
    });
  }

  /** Number key `digit` (1–9) picks the icon in that place; true if there was one. */
  pickByNumber(digit) {
    const name = this.names[digit - 1];
    if (name === undefined) return false;
    this.onPick(name);
    return true;
  }
}
