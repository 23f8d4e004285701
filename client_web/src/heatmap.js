// The selected tangle's writhe matrix as a heat map (the paper's Fig. 3, lower row): rows are the
// attacker chain's segments (root → end), columns the defender chain's. Drawn twice side by side: the
// matrix the bodies have now and the desired one T_d (eq. 3) the attacker QP pulls them toward.

import { heatColor } from './editor-model.js';

const GAP = 18; // px between the two matrices
const LABEL = 16; // px for the captions under them

/**
 * @param {HTMLCanvasElement} canvas
 * @param {{rows: number, cols: number, values: Float32Array, target: Float32Array}} matrix  row-major
 * @param {number} sigma  the element bound, where colours saturate
 */
export function drawHeatmap(canvas, matrix, sigma) {
  const ctx = canvas.getContext('2d');
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 280;
  const height = canvas.clientHeight || 130;
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
  }
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, width, height);
  const { rows, cols } = matrix;
  const cell = Math.max(4, Math.min((width - GAP) / (2 * cols), (height - LABEL) / rows));
  const panel = (values, x0, caption) => {
    for (let i = 0; i < rows; i += 1) {
      for (let j = 0; j < cols; j += 1) {
        const [r, g, b] = heatColor(values[i * cols + j], sigma);
        ctx.fillStyle = `rgb(${r}, ${g}, ${b})`;
        ctx.fillRect(x0 + j * cell + 1, i * cell + 1, cell - 2, cell - 2);
      }
    }
    ctx.fillStyle = '#a59fb8';
    ctx.font = '11px system-ui, sans-serif';
    ctx.textAlign = 'center';
    ctx.fillText(caption, x0 + (cols * cell) / 2, rows * cell + 12);
  };
  panel(matrix.values, 0, 'now');
  panel(matrix.target, cols * cell + GAP, 'target T_d');
}
