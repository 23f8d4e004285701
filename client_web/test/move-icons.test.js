import { describe, expect, it } from 'vitest';
import { moveIconSvg, moveSummary, moveTitle } from '../src/move-icons.js';

const colors = { attacker: '#f2c230', defender: '#8a4fd6' };
const rearChoke = { name: 'rear_choke', display_name: 'Rear-choke hold', relation: 'behind', tangles: [['right_arm', 'neck_head'], ['left_arm', 'neck_head']] };

describe('moveIconSvg', () => {
  it('marks the defender chains the move tangles in the attacker colour', () => {
    const svg = moveIconSvg(rearChoke, colors);
    expect(svg.startsWith('<svg')).toBe(true);
    expect((svg.match(/class="hot"/g) ?? []).length).toBe(1); // neck_head once, however many tangles
    expect(svg).toContain(`fill="${colors.attacker}"`); // the head, part of neck_head
  });

  it('places the attacker on the top-down badge by relation', () => {
    const behind = moveIconSvg(rearChoke, colors);
    const front = moveIconSvg({ ...rearChoke, relation: 'front' }, colors);
    expect(behind).toContain('cy="15.5"'); // below the defender's circle: behind it
    expect(front).toContain('cy="2.5"');
  });

  it('draws a plain body for a move it knows nothing about', () => {
    const svg = moveIconSvg({ name: 'mystery' }, colors);
    expect(svg).not.toContain('class="hot"');
  });
});

describe('moveSummary and moveTitle', () => {
  it('say where the attacker stands and what grabs what', () => {
    expect(moveSummary(rearChoke)).toBe('from behind: right arm → neck, left arm → neck');
    expect(moveTitle(rearChoke)).toBe('Rear-choke hold');
    expect(moveTitle({ name: 'full_nelson' })).toBe('Full nelson');
  });
});
