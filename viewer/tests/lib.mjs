// Shared by the browser tests: Debian's Chromium through playwright-core (never a downloaded
// browser), the page's console and network watched, PNG decoding, trajectory.csv parsing.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';

export const CHROMIUM = process.env.FMPC_CHROMIUM || '/usr/bin/chromium';
// Without the network flags Chromium's background connections hang on this closed network;
// --disable-gpu leaves WebGL to SwiftShader (software), the setting the frame rate is measured in.
export const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

export function env(name) {
  const v = process.env[name];
  if (!v) throw new Error(`${name} is not set (the CTest definitions set it: ctest -L viewer)`);
  return v;
}

//! Chromium from Debian (fails when it is missing: scripts/setup.sh installs it). launch() gives
//! each run a fresh, empty profile directory.
export async function launch() {
  if (!fs.existsSync(CHROMIUM)) throw new Error(`${CHROMIUM} not found: bash scripts/setup.sh installs Debian's chromium`);
  return chromium.launch({ executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS });
}

//! Opens `file` (a replay.html) from file:// and waits for window.fmpcReplay.ready. Returns the
//! page and the list of problems seen: console errors, page errors, any request that is not the
//! file itself (aborted).
export async function openReplay(browser, file, viewport = { width: 1280, height: 720 }) {
  const context = await browser.newContext({ viewport, deviceScaleFactor: 1 });
  const problems = [];
  const url = 'file://' + path.resolve(file);
  context.on('request', (req) => {
    if (req.url() !== url) problems.push(`request: ${req.url()}`);
  });
  await context.route((u) => !u.href.startsWith('file:'), (route) => route.abort());
  const page = await context.newPage();
  // Errors fail a test; warnings are printed (software WebGL warns "GPU stall due to ReadPixels"
  // when the compositor reads the canvas back, which is Chromium's, not the page's).
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
    else if (m.type() === 'warning') console.log(`# console warning: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(() => window.fmpcReplay && (window.fmpcReplay.ready || window.fmpcReplay.error), null, { timeout: 60000 });
  const error = await page.evaluate(() => window.fmpcReplay.error);
  if (error) problems.push(`replay error: ${error}`);
  return { context, page, problems };
}

//! trajectory.csv: {steps: [k...], times: [...], n, positions: [record][agent] = [x, y, z]}.
export function readTrajectory(file) {
  const lines = fs.readFileSync(file, 'utf8').trim().split('\n');
  const header = lines[0].split(',');
  const col = (name) => header.indexOf(name);
  const [cs, ct, ca, cx, cy, cz] = ['step', 't', 'agent', 'x', 'y', 'z'].map(col);
  const out = { steps: [], times: [], positions: [], n: 0 };
  for (let l = 1; l < lines.length; ++l) {
    const f = lines[l].split(',');
    const agent = +f[ca];
    if (agent === 0) {
      out.steps.push(+f[cs]);
      out.times.push(+f[ct]);
      out.positions.push([]);
    }
    out.positions[out.positions.length - 1].push([parseFloat(f[cx]), parseFloat(f[cy]), parseFloat(f[cz])]);
    out.n = Math.max(out.n, agent + 1);
  }
  return out;
}

//! A PNG (8-bit RGB or RGBA, not interlaced, as Chromium writes) to {width, height, rgba}.
export function decodePng(buffer) {
  if (buffer.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
  let pos = 8, width = 0, height = 0, type = 0;
  const idat = [];
  while (pos < buffer.length) {
    const len = buffer.readUInt32BE(pos), kind = buffer.toString('ascii', pos + 4, pos + 8);
    const body = buffer.subarray(pos + 8, pos + 8 + len);
    if (kind === 'IHDR') {
      width = body.readUInt32BE(0);
      height = body.readUInt32BE(4);
      if (body[8] !== 8 || body[12] !== 0) throw new Error('PNG: only 8-bit, non-interlaced');
      type = body[9];
    } else if (kind === 'IDAT') idat.push(body);
    else if (kind === 'IEND') break;
    pos += 12 + len;
  }
  const channels = type === 6 ? 4 : type === 2 ? 3 : 0;
  if (!channels) throw new Error(`PNG: colour type ${type} not handled`);
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const pixels = Buffer.alloc(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = pixels.subarray(y * stride, (y + 1) * stride);
    const up = y > 0 ? pixels.subarray((y - 1) * stride, y * stride) : Buffer.alloc(stride);
    for (let x = 0; x < stride; ++x) {
      const a = x >= channels ? row[x - channels] : 0, b = up[x], c = x >= channels ? up[x - channels] : 0;
      let p = src[x];
      if (filter === 1) p += a;
      else if (filter === 2) p += b;
      else if (filter === 3) p += (a + b) >> 1;
      else if (filter === 4) {
        const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
        p += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      row[x] = p & 255;
    }
  }
  const rgba = Buffer.alloc(width * height * 4);
  for (let k = 0; k < width * height; ++k) {
    rgba[4 * k] = pixels[channels * k];
    rgba[4 * k + 1] = pixels[channels * k + 1];
    rgba[4 * k + 2] = pixels[channels * k + 2];
    rgba[4 * k + 3] = channels === 4 ? pixels[channels * k + 3] : 255;
  }
  return { width, height, rgba };
}

export function artefact(name) {
  const dir = env('FMPC_ARTEFACTS');
  fs.mkdirSync(dir, { recursive: true });
  return path.join(dir, name);
}
