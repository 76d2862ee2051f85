// The frame rate of the 1000-quadcopter replay in headless Chromium with software WebGL
// (SwiftShader), measured by the page's own frame counter while it plays, every layer on
// (quadcopters, safety zones, trails, predicted plans). CTest runs it alone (RUN_SERIAL).
// FMPC_RUNS/swarm/replay.html comes from the fixture; FMPC_MIN_FPS (default 30) is the target,
// met by the median of eight readings of the page's two-second frame counter.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { launch, openReplay, artefact, env } from './lib.mjs';

const RUNS = env('FMPC_RUNS');
const MIN_FPS = Number(process.env.FMPC_MIN_FPS || 30);
let browser;
before(async () => { browser = await launch(); });
after(async () => { await browser?.close(); });

test(`1000 quadcopters play at >= ${MIN_FPS} frames per second`, async () => {
  const file = path.join(RUNS, 'swarm', 'replay.html');
  const { context, page, problems } = await openReplay(browser, file);
  try {
    const agents = await page.evaluate(() => fmpcReplay.agents);
    assert.ok(agents >= 1000, `the swarm run has ${agents} quadcopters`);
    await page.click('#plans');
    await page.evaluate(() => { fmpcReplay.setStep(0); fmpcReplay.setSpeed(1); fmpcReplay.play(); });
    // After a second of warm-up, the counter's two-second window is read every half second of
    // replay until 6.5 s (the fixture's run is 8 s long): the median of those readings is the figure.
    const f0 = await page.evaluate(() => fmpcReplay.frames());
    const samples = [];
    for (let t = 3.0; t <= 6.5; t += 0.5) {
      await page.waitForFunction((t) => fmpcReplay.time >= t || !fmpcReplay.playing, t, { timeout: 60000, polling: 50 });
      samples.push(await page.evaluate(() => fmpcReplay.fps()));
    }
    const r = await page.evaluate(() => ({ frames: fmpcReplay.frames(), time: fmpcReplay.time, playing: fmpcReplay.playing, cost: fmpcReplay.frameCost() }));
    const sorted = [...samples].sort((a, b) => a - b);
    r.fps = sorted[Math.floor(sorted.length / 2)];
    await page.screenshot({ path: artefact('swarm_playing.png') });
    const report = { agents, fps_median: r.fps, fps_min: sorted[0], fps_max: sorted[sorted.length - 1], samples,
                     frames: r.frames - f0, shown_time_s: r.time, page_ms_per_frame: r.cost, html_mb: fs.statSync(file).size / 1e6,
                     load_average: os.loadavg(), viewport: '1280x720', renderer: 'SwiftShader (--disable-gpu)' };
    fs.writeFileSync(artefact('swarm_fps.json'), JSON.stringify(report, null, 2) + '\n');
    console.log('# ' + JSON.stringify(report));
    assert.ok(r.playing, 'the run ended before the measurement (the fixture flies too few steps)');
    assert.ok(r.fps >= MIN_FPS, `median ${r.fps.toFixed(1)} frames per second (${samples.map((f) => f.toFixed(1)).join(' ')}), target ${MIN_FPS} (load average ${os.loadavg()[0].toFixed(1)})`);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});
