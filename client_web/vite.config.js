// Vite builds the client into dist/, which the Python server serves at "/" (net/app.py).
// `npm run dev` serves the sources with hot reload and forwards the API and the websocket to a
// server started separately with `make run` (TOPOWRESTLE_SERVER overrides its address).
import { defineConfig } from 'vite';

const server = process.env.TOPOWRESTLE_SERVER ?? 'http://127.0.0.1:8000';

export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    chunkSizeWarningLimit: 1000, // three.js alone is ~700 kB unminified; one chunk is fine for a game
  },
  server: {
    proxy: {
      '/api': server,
      '/healthz': server,
      '/ws': { target: server.replace(/^http/, 'ws'), ws: true },
    },
  },
  test: {
    include: ['test/**/*.test.js'],
    environment: 'node',
  },
});
