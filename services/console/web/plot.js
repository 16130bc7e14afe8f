// A small strip-chart on a canvas: a few named series over the last `window_s`
// seconds, autoscaled, with a legend. No library, nothing fetched.
"use strict";
class StripPlot {
  constructor(canvas, title, series, window_s = 60) {
    this.canvas = canvas; this.title = title; this.series = series; this.window_s = window_s;
    this.points = series.map(() => []); this.dirty = true;
  }
  push(t_s, values) {
    values.forEach((v, i) => {
      if (!Number.isFinite(v)) return;
      const p = this.points[i]; p.push([t_s, v]);
      while (p.length && p[0][0] < t_s - this.window_s) p.shift();
    });
    this.dirty = true;
  }
  draw() {
    if (!this.dirty) return; this.dirty = false;
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = Math.max(50, c.clientWidth), h = Math.max(50, c.clientHeight);
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) { c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); }
    const g = c.getContext("2d"); g.setTransform(dpr, 0, 0, dpr, 0, 0); g.clearRect(0, 0, w, h);
    const L = 48, R = 6, T = 18, B = 16;
    let tmax = -Infinity, lo = Infinity, hi = -Infinity;
    for (const p of this.points) for (const [t, v] of p) { tmax = Math.max(tmax, t); lo = Math.min(lo, v); hi = Math.max(hi, v); }
    g.font = "11px DejaVu Sans, sans-serif"; g.fillStyle = "#8a96a3"; g.fillText(this.title, L, 12);
    let x = L + g.measureText(this.title).width + 12;
    this.series.forEach((s) => { g.fillStyle = s.color; g.fillRect(x, 5, 10, 3); g.fillText(s.name, x + 13, 12); x += g.measureText(s.name).width + 26; });
    if (!Number.isFinite(tmax)) { g.fillStyle = "#55606b"; g.fillText("no data", w / 2 - 20, h / 2); return; }
    if (hi - lo < 1e-12) { hi += 0.5; lo -= 0.5; }
    const pad = (hi - lo) * 0.08; hi += pad; lo -= pad;
    const tmin = tmax - this.window_s;
    const X = (t) => L + (t - tmin) / this.window_s * (w - L - R), Y = (v) => T + (hi - v) / (hi - lo) * (h - T - B);
    g.strokeStyle = "#26303b"; g.lineWidth = 1; g.fillStyle = "#8a96a3";
    for (let k = 0; k <= 4; ++k) {
      const v = lo + (hi - lo) * k / 4, y = Y(v);
      g.beginPath(); g.moveTo(L, y); g.lineTo(w - R, y); g.stroke();
      g.fillText(Math.abs(v) >= 1000 || (Math.abs(v) < 0.01 && v !== 0) ? v.toExponential(1) : v.toFixed(2), 2, y + 4);
    }
    if (lo < 0 && hi > 0) { g.strokeStyle = "#3a4653"; g.beginPath(); g.moveTo(L, Y(0)); g.lineTo(w - R, Y(0)); g.stroke(); }
    g.fillText("-" + this.window_s + " s", L, h - 3); g.fillText("now", w - R - 22, h - 3);
    this.points.forEach((p, i) => {
      if (!p.length) return;
      g.strokeStyle = this.series[i].color; g.lineWidth = 1.5; g.beginPath();
      p.forEach(([t, v], k) => (k ? g.lineTo(X(t), Y(v)) : g.moveTo(X(t), Y(v)))); g.stroke();
    });
  }
}
window.StripPlot = StripPlot;
