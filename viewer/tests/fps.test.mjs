// The frame rate of the 1000-quadcopter replay in headless Chromium with software WebGL
// (SwiftShader), measured by the page's own frame counter while it plays, every layer on
// (quadcopters, safety zones, trails, predicted plans). CTest runs it alone (RUN_SERIAL).
// FMPC_RUNS/swarm/replay.html comes from the fixture; FMPC_MIN_FPS (default 30) is the target.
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
    // Two seconds of frames to warm up, then the counter's two-second window is read.
    const f0 = await page.evaluate(() => fmpcReplay.frames());
    await page.waitForFunction(() => fmpcReplay.time >= 2.0, null, { timeout: 60000, polling: 100 });
    await page.waitForFunction(() => fmpcReplay.time >= 4.2 || !fmpcReplay.playing, null, { timeout: 60000, polling: 100 });
    const r = await page.evaluate(() => ({ fps: fmpcReplay.fps(), frames: fmpcReplay.frames(), time: fmpcReplay.time, playing: fmpcReplay.playing }));
    await page.screenshot({ path: artefact('swarm_playing.png') });
    const report = { agents, fps: r.fps, frames: r.frames - f0, shown_time_s: r.time, html_mb: fs.statSync(file).size / 1e6,
                     load_average: os.loadavg(), viewport: '1280x720', renderer: 'SwiftShader (--disable-gpu)' };
    fs.writeFileSync(artefact('swarm_fps.json'), JSON.stringify(report, null, 2) + '\n');
    console.log('# ' + JSON.stringify(report));
    assert.ok(r.playing, 'the run ended before the measurement (the fixture flies too few steps)');
    assert.ok(r.fps >= MIN_FPS, `${r.fps.toFixed(1)} frames per second, target ${MIN_FPS} (load average ${os.loadavg()[0].toFixed(1)})`);
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});
