// A screenshot of a replay page at one step, in Debian's headless Chromium (for docs/img/).
// Usage: node viewer/screenshot.mjs REPLAY.html OUT.png [RECORD] [WIDTHxHEIGHT] [toggle ids...]
//   e.g. node viewer/screenshot.mjs out/column/replay.html docs/img/replay_column.png 25 1280x720 plans
import { launch, openReplay } from './tests/lib.mjs';

const [file, out, record = '0', size = '1280x720', ...toggles] = process.argv.slice(2);
if (!file || !out) {
  console.error('usage: node viewer/screenshot.mjs REPLAY.html OUT.png [RECORD] [WIDTHxHEIGHT] [toggle ids...]');
  process.exit(2);
}
const [width, height] = size.split('x').map(Number);
const browser = await launch();
try {
  const { page, problems } = await openReplay(browser, file, { width, height });
  for (const id of toggles) await page.click('#' + id);
  await page.evaluate((k) => fmpcReplay.setStep(k), Number(record));
  await page.screenshot({ path: out });
  if (problems.length) {
    console.error(problems.join('\n'));
    process.exitCode = 1;
  }
} finally {
  await browser.close();
}
