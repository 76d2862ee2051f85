// The page's side of the replay format (view/src/encode.hpp and view/src/replay.cpp write it):
// one base64 blob holding every series at the offsets the metadata gives.

const B64 = 'ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/';

//! RFC 4648 base64 (with padding) to bytes.
export function fromBase64(text) {
  const s = text.replace(/[^A-Za-z0-9+/=]/g, '');
  if (typeof Uint8Array.fromBase64 === 'function') return Uint8Array.fromBase64(s);
  const table = new Uint8Array(128);
  for (let i = 0; i < 64; ++i) table[B64.charCodeAt(i)] = i;
  let pad = 0;
  if (s.endsWith('==')) pad = 2;
  else if (s.endsWith('=')) pad = 1;
  const out = new Uint8Array((s.length / 4) * 3 - pad);
  let o = 0;
  for (let i = 0; i < s.length; i += 4) {
    const v = (table[s.charCodeAt(i)] << 18) | (table[s.charCodeAt(i + 1)] << 12) |
              (table[s.charCodeAt(i + 2)] << 6) | table[s.charCodeAt(i + 3)];
    if (o < out.length) out[o++] = v >> 16;
    if (o < out.length) out[o++] = (v >> 8) & 255;
    if (o < out.length) out[o++] = v & 255;
  }
  return out;
}

//! A reader of unsigned LEB128 varints and their zigzag-signed values over bytes[begin, end).
class Varints {
  constructor(bytes, begin, end) {
    this.b = bytes;
    this.pos = begin;
    this.end = end;
  }
  unsigned() {
    // Arithmetic, not bit operations: exact up to 2^53.
    let u = 0, mul = 1, byte;
    do {
      if (this.pos >= this.end) throw new Error('replay data: varint past the end of its series');
      byte = this.b[this.pos++];
      u += (byte & 127) * mul;
      mul *= 128;
    } while (byte & 128);
    return u;
  }
  signed() {
    const u = this.unsigned();
    return u % 2 ? -(u + 1) / 2 : u / 2;
  }
}

function slice(bytes, blob) {
  return [blob.offset, blob.offset + blob.length];
}

//! Positions [m], record-major: out[(r * n + i) * 3 + a]. Exactly the micrometres of trajectory.csv.
function decodePositions(bytes, blob, n, records) {
  const [b, e] = slice(bytes, blob);
  const v = new Varints(bytes, b, e);
  const out = new Float64Array(records * n * 3);
  for (let i = 0; i < n; ++i)
    for (let a = 0; a < 3; ++a) {
      let x1 = 0, x2 = 0;  // x_{k-1}, x_{k-2} [um]
      for (let r = 0; r < records; ++r) {
        const predicted = r === 0 ? 0 : r === 1 ? x1 : 2 * x1 - x2;
        const x = predicted + v.signed();
        out[(r * n + i) * 3 + a] = x / 1e6;
        x2 = x1;
        x1 = x;
      }
    }
  if (v.pos !== e) throw new Error('replay data: positions have ' + (e - v.pos) + ' bytes left over');
  return out;
}

function decodeStatus(bytes, blob, count) {
  const [b, e] = slice(bytes, blob);
  const v = new Varints(bytes, b, e);
  const out = new Uint8Array(count);
  let o = 0;
  while (v.pos < e) {
    const value = bytes[v.pos++];
    const run = v.unsigned();
    out.fill(value, o, o + run);
    o += run;
  }
  if (o !== count) throw new Error('replay data: ' + o + ' statuses, expected ' + count);
  return out;
}

//! Predicted plans [m]: xyz[((p * n + i) * H + s) * 3 + a] for plan p; record -> plan index in index.
function decodePlans(bytes, blob, n, records, positions) {
  const [b, e] = slice(bytes, blob);
  const v = new Varints(bytes, b, e);
  const H = blob.horizon;
  const index = new Int32Array(records).fill(-1);
  const xyz = new Float32Array(blob.records.length * n * H * 3);
  blob.records.forEach((r, p) => {
    index[r] = p;
    for (let i = 0; i < n; ++i)
      for (let a = 0; a < 3; ++a) {
        // x(k) in whole millimetres, rounded half away from zero (as view/src/replay.cpp does).
        const um = Math.round(positions[(r * n + i) * 3 + a] * 1e6);
        let q = Math.sign(um) * Math.floor((Math.abs(um) + 500) / 1000);
        for (let s = 0; s < H; ++s) {
          q += v.signed();
          xyz[((p * n + i) * H + s) * 3 + a] = q / 1e3;
        }
      }
  });
  return { horizon: H, index, xyz };
}

//! Everything the page shows, from the metadata and the base64 text.
export function decodeReplay(meta, base64) {
  const bytes = fromBase64(base64);
  const n = meta.agents, R = meta.records, blobs = meta.blobs;
  const positions = decodePositions(bytes, blobs.positions, n, R);
  const f32 = (blob) => new Float32Array(bytes.buffer, bytes.byteOffset + blob.offset, blob.length / 4);
  const data = {
    positions,
    status: decodeStatus(bytes, blobs.status, R * n),
    minDistance: f32(blobs.min_distance),
    longestLink: f32(blobs.longest_link),
    attitude: null,
    plans: null,
  };
  if (blobs.attitude) {
    const q = new Int16Array(bytes.buffer, bytes.byteOffset + blobs.attitude.offset, blobs.attitude.length / 2);
    data.attitude = new Float32Array(q.length);
    for (let k = 0; k < q.length; ++k) data.attitude[k] = q[k] / 32767;
  }
  if (blobs.plans) data.plans = decodePlans(bytes, blobs.plans, n, R, positions);
  return data;
}
