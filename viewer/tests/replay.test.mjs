// The replay page in Chromium (headless, software WebGL), on run folders the CTest fixtures made
// (view/tests/CMakeLists.txt): FMPC_RUNS/{column,mujoco,launch}/replay.html from `fmpc run
// --view` (kinematic, rigid bodies) and `fmpc launch` + `fmpc view` (DDS), as FMPC_REPLAY_RUNS lists.
// Screenshots go to FMPC_ARTEFACTS. Run alone: ctest --preset ci -L browser
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { launch, openReplay, readTrajectory, decodePng, artefact, env } from './lib.mjs';

const RUNS = env('FMPC_RUNS');
let browser;
before(async () => { browser = await launch(); });
after(async () => { await browser?.close(); });

const replay = (run) => path.join(RUNS, run, 'replay.html');
const RUN_NAMES = (process.env.FMPC_REPLAY_RUNS || 'column mujoco').split(' ').filter(Boolean);


for (const run of RUN_NAMES) {
  test(`${run}: opens from file:// without console errors or network, positions equal trajectory.csv to 1e-6 at every step`, async () => {
    const { context, page, problems } = await openReplay(browser, replay(run));
    try {
      const tr = readTrajectory(path.join(RUNS, run, 'trajectory.csv'));
      const info = await page.evaluate(() => ({ steps: fmpcReplay.steps, agents: fmpcReplay.agents }));
      assert.equal(info.steps, tr.steps.length);
      assert.equal(info.agents, tr.n);
      // Every record, through the page's own handle (drawing one in ten: the rest skip the
      // synchronous draw, which is not what positions() reads, to keep the test short).
      const got = await page.evaluate(() => {
        const out = [];
        for (let k = 0; k < fmpcReplay.steps; ++k) {
          fmpcReplay.setStep(k, k % 10 === 0);
          out.push({ p: fmpcReplay.positions(), t: fmpcReplay.time, s: fmpcReplay.step });
        }
        return out;
      });
      let worst = 0;
      for (let k = 0; k < tr.steps.length; ++k) {
        assert.equal(got[k].s, k);
        assert.ok(Math.abs(got[k].t - tr.times[k]) < 1e-9, `time at record ${k}: ${got[k].t} vs ${tr.times[k]}`);
        assert.equal(got[k].p.length, tr.n);
        for (let i = 0; i < tr.n; ++i)
          for (let a = 0; a < 3; ++a) {
            const d = Math.abs(got[k].p[i][a] - tr.positions[k][i][a]);
            worst = Math.max(worst, d);
            assert.ok(d <= 1e-6, `record ${k} quadcopter ${i} axis ${a}: page ${got[k].p[i][a]}, trajectory.csv ${tr.positions[k][i][a]}`);
          }
      }
      console.log(`# ${run}: ${tr.steps.length} records x ${tr.n} quadcopters, largest difference ${worst} m`);
      assert.deepEqual(problems, []);
    } finally {
      await context.close();
    }
  });
}

//! Mean absolute RGB difference of two images over the (2r+1)^2 window at (x, y).
function windowDiff(a, b, x, y, r) {
  let sum = 0, count = 0;
  for (let yy = Math.max(0, Math.round(y) - r); yy <= Math.min(a.height - 1, Math.round(y) + r); ++yy)
    for (let xx = Math.max(0, Math.round(x) - r); xx <= Math.min(a.width - 1, Math.round(x) + r); ++xx) {
      const o = 4 * (yy * a.width + xx);
      sum += Math.abs(a.rgba[o] - b.rgba[o]) + Math.abs(a.rgba[o + 1] - b.rgba[o + 1]) + Math.abs(a.rgba[o + 2] - b.rgba[o + 2]);
      ++count;
    }
  return count ? sum / count : 0;
}

//! Fraction of the pixels where `free(x, y)` (the 3-D view, not the overlays) that are farther
//! than 24 (sum of RGB differences) from the background colour of the page.
function nonBackground(img, free) {
  const bg = [0xf4, 0xf5, 0xf7];
  let count = 0, all = 0;
  for (let y = 0; y < img.height; y += 2)
    for (let x = 0; x < img.width; x += 2) {
      if (!free([x, y])) continue;
      const o = 4 * (y * img.width + x);
      ++all;
      if (Math.abs(img.rgba[o] - bg[0]) + Math.abs(img.rgba[o + 1] - bg[1]) + Math.abs(img.rgba[o + 2] - bg[2]) > 24) ++count;
    }
  return count / Math.max(1, all);
}

// The launch run draws as the column run does (same scenario, kinematic): its screenshots add nothing.
for (const [run, a, b] of RUN_NAMES.filter((r) => r !== 'launch').map((r) => [r, 0, 20])) {
  test(`${run}: screenshots at records ${a} and ${b} are not blank and differ where the quadcopters moved`, async () => {
    const { context, page, problems } = await openReplay(browser, replay(run));
    try {
      // Only the canvas region free of the overlays (title, panel, bar) is compared.
      const covered = await page.evaluate(() => ['hud', 'panel', 'bar'].map((id) => {
        const r = document.getElementById(id).getBoundingClientRect();
        return [r.left - 8, r.top - 8, r.right + 8, r.bottom + 8];
      }));
      const free = ([x, y]) => x > 8 && y > 8 && x < 1272 && y < 712 && !covered.some(([l, t, r, bt]) => x >= l && x <= r && y >= t && y <= bt);
      const shot = async (k) => {
        const where = await page.evaluate((k) => { fmpcReplay.setStep(k); return fmpcReplay.screenPositions(); }, k);
        const png = await page.screenshot({ path: artefact(`${run}_record${k}.png`) });
        return { img: decodePng(png), where };
      };
      const A = await shot(a), B = await shot(b);
      for (const S of [A, B]) {
        const f = nonBackground(S.img, free);
        console.log(`# ${run}: ${(100 * f).toFixed(1)} % of the 3-D view's pixels are not background`);
        assert.ok(f > 0.01, `the 3-D view is (nearly) blank: ${(100 * f).toFixed(2)} % of its pixels off the background`);
      }
      let moved = 0, seen = 0;
      for (let i = 0; i < A.where.length; ++i) {
        const pa = A.where[i], pb = B.where[i];
        if (Math.hypot(pa[0] - pb[0], pa[1] - pb[1]) < 24 || !free(pa) || !free(pb)) continue;
        ++moved;
        // The quadcopter left pa and arrived at pb: both places look different in the other shot.
        const da = windowDiff(A.img, B.img, pa[0], pa[1], 3), db = windowDiff(A.img, B.img, pb[0], pb[1], 3);
        if (da > 30 && db > 30) ++seen;
        else console.log(`# quadcopter ${i}: difference ${da.toFixed(1)} at its record-${a} place, ${db.toFixed(1)} at its record-${b} place`);
      }
      console.log(`# ${run}: ${seen} of ${moved} quadcopters that moved >= 24 px show as moved`);
      assert.ok(moved >= 2, `only ${moved} quadcopters moved visibly between records ${a} and ${b}`);
      assert.ok(seen >= Math.ceil(0.75 * moved), `${seen} of ${moved} moved quadcopters show in the screenshots`);
      assert.deepEqual(problems, []);
    } finally {
      await context.close();
    }
  });
}

test('column: the controls change the shown step', async () => {
  const { context, page, problems } = await openReplay(browser, replay('column'));
  try {
    const step = () => page.evaluate(() => fmpcReplay.step);
    await page.evaluate(() => fmpcReplay.setStep(0));
    await page.click('#forward');
    assert.equal(await step(), 1);
    await page.keyboard.press('ArrowRight');
    assert.equal(await step(), 2);
    await page.keyboard.press('Shift+ArrowRight');
    assert.equal(await step(), 12);
    await page.click('#back');
    assert.equal(await step(), 11);
    await page.keyboard.press('ArrowLeft');
    assert.equal(await step(), 10);
    await page.fill('#slider', '40');
    assert.equal(await step(), 40);
    await page.keyboard.press('End');
    const steps = await page.evaluate(() => fmpcReplay.steps);
    assert.equal(await step(), steps - 1);
    await page.click('#first');
    assert.equal(await step(), 0);
    // The panel seeks: a click at its middle shows the middle of the run.
    const box = await page.locator('#panel').boundingBox();
    await page.mouse.click(box.x + 34 + (box.width - 42) / 2, box.y + box.height / 2);
    const mid = await step();
    assert.ok(Math.abs(mid - (steps - 1) / 2) <= 2, `panel click at the middle showed record ${mid} of ${steps}`);
    // The speed shows in the clock line; at 8x the middle of this run is 1.25 s of wall time from
    // its end, where playing stops, too close on a busy machine: space is tried at 1x.
    await page.selectOption('#speed', '8');
    assert.match(await page.textContent('#clock'), / 8x$/);
    await page.selectOption('#speed', '1');
    assert.match(await page.textContent('#clock'), / 1x$/);
    // Play (space) moves time forward; space again stops it.
    await page.keyboard.press('Space');
    assert.equal(await page.evaluate(() => fmpcReplay.playing), true);
    await page.waitForFunction((m) => fmpcReplay.step >= m + 3, mid, { timeout: 20000 });
    await page.keyboard.press('Space');
    assert.equal(await page.evaluate(() => fmpcReplay.playing), false);
    // The play button, at 1x from the middle.
    await page.evaluate((m) => fmpcReplay.setStep(m), mid);
    await page.click('#play');
    await page.waitForFunction((m) => fmpcReplay.step > m, mid, { timeout: 20000 });
    await page.click('#play');
    assert.equal(await page.evaluate(() => fmpcReplay.playing), false);
    // Hovering a quadcopter names it.
    const sp = await page.evaluate(() => fmpcReplay.screenPositions());
    await page.mouse.move(sp[2][0] + 2, sp[2][1] + 1);
    await page.waitForFunction(() => document.getElementById('tip').style.display === 'block', null, { timeout: 10000 });
    assert.match(await page.textContent('#tip'), /^quadcopter 2\b/);
    // Toggles and follow do not disturb the step.
    const here = await step();
    for (const id of ['#trails', '#plans', '#zones', '#links']) await page.click(id);
    await page.selectOption('#follow', '2');
    await page.click('#reset');
    assert.equal(await step(), here);
    await page.screenshot({ path: artefact('column_controls.png') });
    assert.deepEqual(problems, []);
  } finally {
    await context.close();
  }
});
