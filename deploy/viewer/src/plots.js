// The three plots under the timeline: a series over the run, its safety threshold, the capture
// moment, and a cursor at the replay's time. A click or drag on a plot seeks the replay there.

const FONT = '11px system-ui, sans-serif';
const PAD = { left: 36, right: 6, top: 14, bottom: 16 };

export class Plot {
  // series: { t: Float64Array, v: Float64Array }; threshold: { value, label }.
  constructor(canvas, { title, series, threshold, tStart, tEnd, captureTime, colour, onSeek }) {
    this.canvas = canvas;
    this.title = title;
    this.series = series;
    this.threshold = threshold;
    this.tStart = tStart;
    this.tEnd = Math.max(tEnd, tStart + 1e-3);
    this.captureTime = captureTime;
    this.colour = colour;
    this.background = null;
    let dragging = false;
    const seek = (e) => {
      const r = canvas.getBoundingClientRect();
      const x = (e.clientX - r.left) * (canvas.width / r.width);
      onSeek(this.timeAt(x));
    };
    canvas.addEventListener('pointerdown', (e) => { dragging = true; seek(e); });
    canvas.addEventListener('pointermove', (e) => { if (dragging) seek(e); });
    window.addEventListener('pointerup', () => { dragging = false; });
  }

  x(t) {
    const w = this.canvas.width - PAD.left - PAD.right;
    return PAD.left + (w * (t - this.tStart)) / (this.tEnd - this.tStart);
  }
  timeAt(x) {
    const w = this.canvas.width - PAD.left - PAD.right;
    const t = this.tStart + ((x - PAD.left) / w) * (this.tEnd - this.tStart);
    return Math.min(this.tEnd, Math.max(this.tStart, t));
  }

  // Draws the static part (series, threshold, capture line) once per size into a bitmap.
  layout() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(50, Math.round(c.clientWidth * dpr));
    const h = Math.max(40, Math.round(c.clientHeight * dpr));
    if (c.width === w && c.height === h && this.background) return;
    c.width = w;
    c.height = h;
    const off = document.createElement('canvas');
    off.width = w;
    off.height = h;
    const g = off.getContext('2d');
    g.fillStyle = '#10141a';
    g.fillRect(0, 0, w, h);
    const { t, v } = this.series;
    let vMax = this.threshold ? this.threshold.value * 1.5 : 1;
    for (let i = 0; i < v.length; ++i) if (Number.isFinite(v[i])) vMax = Math.max(vMax, v[i]);
    this.vMax = vMax * 1.05;
    const y = (value) => PAD.top + (h - PAD.top - PAD.bottom) * (1 - value / this.vMax);
    g.strokeStyle = '#39424e';
    g.lineWidth = 1;
    g.strokeRect(PAD.left, PAD.top, w - PAD.left - PAD.right, h - PAD.top - PAD.bottom);
    g.fillStyle = '#aab4c0';
    g.font = FONT;
    g.fillText(this.title, PAD.left + 4, 11);
    g.fillText(this.vMax.toFixed(1), 2, PAD.top + 8);
    g.fillText('0', 2, h - PAD.bottom);
    g.fillText(`${this.tStart.toFixed(0)} s`, PAD.left, h - 3);
    g.fillText(`${this.tEnd.toFixed(0)} s`, w - PAD.right - 32, h - 3);
    if (this.threshold) {
      g.strokeStyle = '#ff8a80';
      g.setLineDash([4, 3]);
      g.beginPath();
      g.moveTo(PAD.left, y(this.threshold.value));
      g.lineTo(w - PAD.right, y(this.threshold.value));
      g.stroke();
      g.setLineDash([]);
      g.fillStyle = '#ff8a80';
      g.fillText(this.threshold.label, w - PAD.right - 44, y(this.threshold.value) - 3);
    }
    if (this.captureTime !== null) {
      g.strokeStyle = '#ffd54f';
      g.beginPath();
      g.moveTo(this.x(this.captureTime), PAD.top);
      g.lineTo(this.x(this.captureTime), h - PAD.bottom);
      g.stroke();
    }
    g.strokeStyle = this.colour;
    g.lineWidth = 1.5;
    g.beginPath();
    let pen = false;
    for (let i = 0; i < t.length; ++i) {
      if (!Number.isFinite(v[i])) { pen = false; continue; }
      const px = this.x(t[i]);
      const py = y(v[i]);
      if (pen) g.lineTo(px, py);
      else g.moveTo(px, py);
      pen = true;
    }
    g.stroke();
    this.background = off;
  }

  draw(time) {
    this.layout();
    const g = this.canvas.getContext('2d');
    g.drawImage(this.background, 0, 0);
    g.strokeStyle = '#ffffff';
    g.lineWidth = 1;
    const x = this.x(time);
    g.beginPath();
    g.moveTo(x, PAD.top);
    g.lineTo(x, this.canvas.height - PAD.bottom);
    g.stroke();
  }
}
