// The synced plot: minimum pairwise distance (collision plane) and longest link over time, with
// D and E drawn and a cursor at the shown time. The curves are drawn once into an offscreen
// canvas; a frame only copies it and draws the cursor. Clicking or dragging seeks.
export class Panel {
  constructor(canvas, time, minDistance, longestLink, D, E, connectivity, onSeek) {
    this.canvas = canvas;
    this.time = time;
    this.series = [
      { name: 'min distance', values: minDistance, colour: '#1f6fd0' },
      { name: 'longest link', values: longestLink, colour: '#e07b00' },
    ].filter((s) => s.values.some((v) => Number.isFinite(v)));
    this.lines = [{ name: 'D', value: D, colour: '#d02020' }];
    if (connectivity && this.series.some((s) => s.name === 'longest link')) this.lines.push({ name: 'E', value: E, colour: '#e07b00' });
    this.pad = { l: 34, r: 14, t: 16, b: 18 };
    this.base = document.createElement('canvas');
    let top = 0;
    for (const s of this.series) for (const v of s.values) if (Number.isFinite(v)) top = Math.max(top, v);
    for (const l of this.lines) top = Math.max(top, l.value);
    this.top = top * 1.08 || 1;
    this.t0 = time[0];
    this.t1 = time[time.length - 1] > time[0] ? time[time.length - 1] : time[0] + 1;
    const seek = (e) => {
      const r = canvas.getBoundingClientRect();
      const f = (e.clientX - r.left - this.pad.l) / (r.width - this.pad.l - this.pad.r);
      onSeek(this.t0 + Math.min(1, Math.max(0, f)) * (this.t1 - this.t0));
    };
    let dragging = false;
    canvas.addEventListener('pointerdown', (e) => { dragging = true; canvas.setPointerCapture(e.pointerId); seek(e); });
    canvas.addEventListener('pointermove', (e) => { if (dragging) seek(e); });
    canvas.addEventListener('pointerup', () => { dragging = false; });
    this.resize();
  }

  x(t, w) { return this.pad.l + ((t - this.t0) / (this.t1 - this.t0)) * (w - this.pad.l - this.pad.r); }
  y(v, h) { return h - this.pad.b - (v / this.top) * (h - this.pad.t - this.pad.b); }

  resize() {
    const r = this.canvas.getBoundingClientRect();
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    this.w = Math.max(50, Math.round(r.width));
    this.h = Math.max(40, Math.round(r.height));
    for (const c of [this.canvas, this.base]) {
      c.width = this.w * dpr;
      c.height = this.h * dpr;
    }
    this.dpr = dpr;
    const g = this.base.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, this.w, this.h);
    g.fillStyle = 'rgba(255,255,255,0.92)';
    g.fillRect(0, 0, this.w, this.h);
    g.font = '10px sans-serif';
    g.fillStyle = '#555';
    g.strokeStyle = '#ccc';
    g.lineWidth = 1;
    // Axes and ticks [m], [s].
    g.beginPath();
    g.moveTo(this.pad.l, this.pad.t);
    g.lineTo(this.pad.l, this.h - this.pad.b);
    g.lineTo(this.w - this.pad.r, this.h - this.pad.b);
    g.stroke();
    const step = niceStep(this.top / 3);
    for (let v = 0; v <= this.top + 1e-9; v += step) g.fillText(v.toFixed(step < 1 ? 1 : 0), 4, this.y(v, this.h) + 3);
    const tstep = niceStep((this.t1 - this.t0) / 5);
    for (let t = Math.ceil(this.t0 / tstep) * tstep; t <= this.t1 + 1e-9; t += tstep) g.fillText(`${+t.toFixed(1)}`, this.x(t, this.w) - 6, this.h - 5);
    for (const l of this.lines) {
      g.strokeStyle = l.colour;
      g.setLineDash([4, 3]);
      g.beginPath();
      g.moveTo(this.pad.l, this.y(l.value, this.h));
      g.lineTo(this.w - this.pad.r, this.y(l.value, this.h));
      g.stroke();
      g.fillStyle = l.colour;
      g.fillText(l.name, this.w - this.pad.r - 10, this.y(l.value, this.h) - 2);
    }
    g.setLineDash([]);
    let legend = this.pad.l + 4;
    for (const s of this.series) {
      g.strokeStyle = s.colour;
      g.lineWidth = 1.5;
      g.beginPath();
      let pen = false;
      // At most ~2 points per pixel column: min and max of the records it covers.
      const cols = Math.max(1, Math.round(this.w - this.pad.l - this.pad.r));
      const per = Math.max(1, Math.floor(s.values.length / cols));
      for (let k = 0; k < s.values.length; k += per) {
        let lo = Infinity, hi = -Infinity;
        for (let j = k; j < Math.min(k + per, s.values.length); ++j)
          if (Number.isFinite(s.values[j])) { lo = Math.min(lo, s.values[j]); hi = Math.max(hi, s.values[j]); }
        if (lo === Infinity) { pen = false; continue; }
        const x = this.x(this.time[k], this.w);
        if (!pen) g.moveTo(x, this.y(lo, this.h)); else g.lineTo(x, this.y(lo, this.h));
        if (hi !== lo) g.lineTo(x, this.y(hi, this.h));
        pen = true;
      }
      g.stroke();
      g.fillStyle = s.colour;
      g.fillText(s.name, legend, 11);
      legend += g.measureText(s.name).width + 12;
    }
    this.draw(this.t0);
  }

  //! The base plot and the cursor at time t [s].
  draw(t) {
    const g = this.canvas.getContext('2d');
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.clearRect(0, 0, this.canvas.width, this.canvas.height);
    g.drawImage(this.base, 0, 0);
    g.setTransform(this.dpr, 0, 0, this.dpr, 0, 0);
    g.strokeStyle = '#222';
    g.lineWidth = 1;
    g.beginPath();
    const x = this.x(t, this.w);
    g.moveTo(x, this.pad.t);
    g.lineTo(x, this.h - this.pad.b);
    g.stroke();
  }
}

function niceStep(raw) {
  const p = Math.pow(10, Math.floor(Math.log10(raw || 1)));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}
