import { describe, expect, it } from 'vitest';
import {
  KEEP_M, NEAR_M, PlacementChooser, placementGroups, placementLabel, placementSpot, rootOf,
} from '../src/placement.js';

const move = (name, relation, distance, extra = {}) => ({ name, display_name: name.toUpperCase(), relation, distance, ...extra });
const catalogue = new Map([
  ['rear_choke', move('rear_choke', 'behind', 0.3)],
  ['full_nelson', move('full_nelson', 'behind', 0.28)],
  ['headlock', move('headlock', 'front', 0.4)],
  ['side', move('side', 'left', 0.5)],
  ['arm_drag', move('arm_drag', 'front', 0.4, { counter: true })],
]);

describe('placement spots', () => {
  it('puts each relation where the server does (control/placement.py), around the defender', () => {
    const facingX = { x: 1, y: 2, yaw: 0 };
    expect(placementSpot('behind', 0.3, facingX)).toMatchObject({ x: 0.7, y: 2, yaw: 0 });
    const front = placementSpot('front', 0.4, facingX);
    expect(front.x).toBeCloseTo(1.4);
    expect(front.y).toBeCloseTo(2);
    expect(Math.abs(front.yaw)).toBeCloseTo(Math.PI); // facing it
    const left = placementSpot('left', 0.5, facingX);
    expect(left.x).toBeCloseTo(1);
    expect(left.y).toBeCloseTo(2.5); // y is the defender's left
    expect(left.yaw).toBeCloseTo(-Math.PI / 2); // facing it (toward −y)
    const right = placementSpot('right', 0.5, facingX);
    expect(right.y).toBeCloseTo(1.5);
    expect(right.yaw).toBeCloseTo(Math.PI / 2);
    // A defender facing −x (yaw π, the bot's start): its front is toward −x, its left toward −y.
    const bot = { x: 0.8, y: 0, yaw: Math.PI };
    expect(placementSpot('front', 0.4, bot).x).toBeCloseTo(0.4);
    expect(placementSpot('left', 0.5, bot).y).toBeCloseTo(-0.5);
    expect(placementSpot('nowhere', 0.5, bot)).toBeNull();
  });

  it('groups holds that start from the same spot, leaves counters out, and names them', () => {
    const groups = placementGroups(catalogue);
    expect(groups.map((g) => [g.relation, g.moves.map((m) => m.name)])).toEqual([
      ['behind', ['rear_choke', 'full_nelson']], ['front', ['headlock']], ['left', ['side']],
    ]);
    expect(placementLabel(groups[0].moves)).toBe('REAR_CHOKE +1');
    expect(placementLabel(groups[1].moves)).toBe('HEADLOCK');
  });

  it('reads a root from a configuration (x, y, z, yaw first)', () => {
    expect(rootOf([1, 2, 0.9, 0.5, 0, 0])).toEqual({ x: 1, y: 2, yaw: 0.5 });
  });
});

describe('which spot the marker shows', () => {
  const opponent = { x: 0, y: 0, yaw: 0 }; // facing +x: front at (0.4, 0), behind (−0.3, 0), left (0, 0.5)

  it('shows the nearest hold within reach, none when far', () => {
    const chooser = new PlacementChooser(catalogue);
    expect(chooser.choose({ mine: { x: 3, y: 0, yaw: 0 }, opponent, phase: 'free' })).toBeNull();
    const shown = chooser.choose({ mine: { x: 1.2, y: 0, yaw: Math.PI }, opponent, phase: 'free' });
    expect(shown).toMatchObject({ relation: 'front', label: 'HEADLOCK' });
    expect(shown.x).toBeCloseTo(0.4);
    expect(shown.away).toBeCloseTo(0.8);
    expect(NEAR_M).toBeLessThan(KEEP_M);
  });

  it('keeps its spot while another is barely nearer, and near the edge of reach (no flicker)', () => {
    const chooser = new PlacementChooser(catalogue);
    // Beside and in front: front (0.4, 0) and left (0, 0.5) both near; front is nearer.
    expect(chooser.choose({ mine: { x: 0.7, y: 0.5, yaw: 0 }, opponent, phase: 'free' }).relation).toBe('front');
    // A step toward the left spot: the left one is now a little nearer, the front one stays.
    expect(chooser.choose({ mine: { x: 0.5, y: 0.7, yaw: 0 }, opponent, phase: 'free' }).relation).toBe('front');
    // Clearly nearer the left spot: it takes over.
    expect(chooser.choose({ mine: { x: 0, y: 1, yaw: 0 }, opponent, phase: 'free' }).relation).toBe('left');
    // Backing off: still shown past NEAR_M, gone past KEEP_M, and back only within NEAR_M.
    expect(chooser.choose({ mine: { x: 0, y: 0.5 + (NEAR_M + KEEP_M) / 2, yaw: 0 }, opponent, phase: 'free' })?.relation).toBe('left');
    expect(chooser.choose({ mine: { x: 0, y: 0.5 + KEEP_M + 0.1, yaw: 0 }, opponent, phase: 'free' })).toBeNull();
    expect(chooser.choose({ mine: { x: 0, y: 0.5 + (NEAR_M + KEEP_M) / 2, yaw: 0 }, opponent, phase: 'free' })).toBeNull();
    expect(chooser.choose({ mine: { x: 0, y: 0.5 + NEAR_M - 0.1, yaw: 0 }, opponent, phase: 'free' })?.relation).toBe('left');
  });

  it('hides while you are offered a move and during an attack', () => {
    const chooser = new PlacementChooser(catalogue);
    const mine = { x: 1.2, y: 0, yaw: Math.PI };
    expect(chooser.choose({ mine, opponent, phase: 'engaged' })).not.toBeNull();
    expect(chooser.choose({ mine, opponent, phase: 'engaged', offered: ['headlock'] })).toBeNull();
    expect(chooser.choose({ mine, opponent, phase: 'attack' })).toBeNull();
    expect(chooser.choose({ mine, opponent, phase: 'countdown' })).toBeNull();
    expect(chooser.choose({ mine, opponent, phase: 'free' })).not.toBeNull();
  });
});
