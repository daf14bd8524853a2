// The fleet drawing that replay.html and watch.html share (src/replay.rs and src/watch/page.rs
// put this file into both pages): the map, open tasks, booked and claimed tasks, trails, robots by
// status, failed robots and collision rings, labels; and the view (fit, wheel zoom, drag pan).
// A page gives it a scene:
//   n                 robots
//   pos[r]            [x, y] in metres
//   st[r]             [_, status, task, claim] (status: ipc_schema::BodyStatus; -1 = none)
//   open              ids of open tasks
//   task(k)           [ox, oy, dx, dy] of task k, or null where the page does not know it
//   trail(r)          [[x, y], ...] older positions of robot r, oldest first, or null
//   rings             robot ids to ring in red (collisions of the last seconds)
//   trails, labels, claims   what to draw
"use strict";
const DcmrtaFleet = (function () {
  const STATUS = ["#ffffff", "#7a8ca8", "#e08a1e", "#2e9e55", "#222222", "#bbbbbb"];

  // The map once, one pixel a cell: blocked cells ("@" in the rows) dark.
  function mapCanvas(map) {
    const W = map.width, H = map.height, c = document.createElement("canvas");
    c.width = W; c.height = H;
    const mc = c.getContext("2d"), img = mc.createImageData(W, H);
    for (let r = 0; r < H; r++) { const row = map.rows[r] || "";
      for (let q = 0; q < W; q++) { const k = 4 * (r * W + q), b = row[q] === "@";
        img.data[k] = b ? 60 : 255; img.data[k + 1] = b ? 62 : 255; img.data[k + 2] = b ? 70 : 255; img.data[k + 3] = 255; } }
    mc.putImageData(img, 0, 0);
    return c;
  }

  // Metres -> CSS pixels of `cv`, with wheel zoom and drag pan calling `redraw`.
  function View(cv, map, redraw) {
    const v = { scale: 1, ox: 0, oy: 0, dpr: 1 };
    const mw = map.width * map.cell_size_m, mh = map.height * map.cell_size_m;
    v.fit = function () {
      const w = cv.clientWidth, h = cv.clientHeight;
      v.scale = Math.max(1e-3, Math.min(w / mw, h / mh) * 0.98);
      v.ox = (w - mw * v.scale) / 2; v.oy = (h - mh * v.scale) / 2;
    };
    v.resize = function () {
      v.dpr = window.devicePixelRatio || 1;
      cv.width = Math.max(1, Math.round(cv.clientWidth * v.dpr));
      cv.height = Math.max(1, Math.round(cv.clientHeight * v.dpr));
    };
    cv.addEventListener("wheel", (e) => {
      e.preventDefault();
      const k = Math.exp(-e.deltaY * 0.0015), rect = cv.getBoundingClientRect();
      const mx = e.clientX - rect.left, my = e.clientY - rect.top;
      v.ox = mx - (mx - v.ox) * k; v.oy = my - (my - v.oy) * k; v.scale *= k; redraw();
    }, { passive: false });
    let drag = null;
    cv.addEventListener("pointerdown", (e) => { drag = [e.clientX - v.ox, e.clientY - v.oy]; cv.setPointerCapture(e.pointerId); });
    cv.addEventListener("pointermove", (e) => { if (drag) { v.ox = e.clientX - drag[0]; v.oy = e.clientY - drag[1]; redraw(); } });
    cv.addEventListener("pointerup", () => { drag = null; });
    return v;
  }

  // Draws scene `s` on `ctx` (the canvas of `view`); `mapCv` from mapCanvas, `radius` the
  // robots' radius in metres. Returns the number of failed robots drawn.
  function draw(ctx, view, map, mapCv, radius, s) {
    const W = map.width, H = map.height, cell = map.cell_size_m, N = s.n;
    const { scale, ox, oy, dpr } = view;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, ctx.canvas.width, ctx.canvas.height);
    ctx.save();
    ctx.translate(ox, oy); ctx.scale(scale, scale);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(mapCv, 0, 0, W * cell, H * cell);
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1 / scale; ctx.strokeRect(0, 0, W * cell, H * cell);
    const px = 1 / scale, R = Math.max(radius, 3.5 * px);
    const pos = s.pos, st = s.st;

    // Open tasks: origin filled, destination hollow, joined by a faint line.
    const open = s.open.filter((k) => s.task(k));
    const ts = Math.max(cell * 0.6, 5 * px);
    ctx.lineWidth = px;
    ctx.strokeStyle = "rgba(120,60,160,0.35)"; ctx.beginPath();
    for (const k of open) { const q = s.task(k); ctx.moveTo(q[0], q[1]); ctx.lineTo(q[2], q[3]); }
    ctx.stroke();
    ctx.fillStyle = "#8a3fb8"; ctx.strokeStyle = "#8a3fb8";
    for (const k of open) { const q = s.task(k);
      ctx.fillRect(q[0] - ts / 2, q[1] - ts / 2, ts, ts);
      ctx.strokeRect(q[2] - ts / 2, q[3] - ts / 2, ts, ts); }

    // Booked tasks: robot -> its goal; claims: robot -> claimed open task's origin.
    ctx.lineWidth = px; ctx.setLineDash([4 * px, 3 * px]);
    ctx.strokeStyle = "rgba(224,138,30,0.28)"; ctx.beginPath();
    for (let r = 0; r < N; r++) { const q = st[r][2] < 0 ? null : s.task(st[r][2]); if (!q) continue;
      const g = st[r][1] === 3 ? [q[2], q[3]] : [q[0], q[1]];
      ctx.moveTo(pos[r][0], pos[r][1]); ctx.lineTo(g[0], g[1]); }
    ctx.stroke();
    if (s.claims) {
      ctx.strokeStyle = "rgba(138,63,184,0.8)"; ctx.beginPath();
      for (let r = 0; r < N; r++) { const c = st[r][3]; if (c < 0 || c === st[r][2]) continue;
        const q = s.task(c); if (!q) continue;
        ctx.moveTo(pos[r][0], pos[r][1]); ctx.lineTo(q[0], q[1]); }
      ctx.stroke();
    }
    ctx.setLineDash([]);

    if (s.trails) {
      ctx.strokeStyle = "rgba(40,70,120,0.28)"; ctx.lineWidth = Math.max(px, radius * 0.5);
      ctx.beginPath();
      for (let r = 0; r < N; r++) {
        const tr = s.trail(r); if (!tr || tr.length === 0) continue;
        ctx.moveTo(tr[0][0], tr[0][1]);
        for (let i = 1; i < tr.length; i++) ctx.lineTo(tr[i][0], tr[i][1]);
        ctx.lineTo(pos[r][0], pos[r][1]);
      }
      ctx.stroke();
    }

    // Robots, batched by status colour.
    for (let c = 0; c < STATUS.length; c++) {
      ctx.beginPath(); let any = false;
      for (let r = 0; r < N; r++) if (st[r][1] === c) { any = true; ctx.moveTo(pos[r][0] + R, pos[r][1]); ctx.arc(pos[r][0], pos[r][1], R, 0, 2 * Math.PI); }
      if (!any) continue;
      ctx.fillStyle = STATUS[c]; ctx.fill();
      if (c === 0 || c === 5) { ctx.strokeStyle = "#777"; ctx.lineWidth = px; ctx.stroke(); }
    }
    // Failed robots: a red cross.
    ctx.strokeStyle = "#d0112b"; ctx.lineWidth = 1.5 * px; ctx.beginPath();
    let failed = 0;
    for (let r = 0; r < N; r++) if (st[r][1] === 4) { failed++; const [x, y] = pos[r], d = R * 1.2;
      ctx.moveTo(x - d, y - d); ctx.lineTo(x + d, y + d); ctx.moveTo(x + d, y - d); ctx.lineTo(x - d, y + d); }
    ctx.stroke();
    // Collision rings.
    ctx.strokeStyle = "#d0112b"; ctx.lineWidth = 2 * px; ctx.beginPath();
    for (const r of s.rings) if (r >= 0 && r < N) { const [x, y] = pos[r];
      ctx.moveTo(x + 2.2 * R, y); ctx.arc(x, y, 2.2 * R, 0, 2 * Math.PI); }
    ctx.stroke();
    // Labels: id and task.
    if (s.labels) {
      const fs = Math.max(9, Math.min(14, 2.2 * radius * scale));
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.font = fs + "px system-ui, sans-serif"; ctx.textBaseline = "middle";
      ctx.fillStyle = "#111";
      for (let r = 0; r < N; r++) { const [x, y] = pos[r];
        ctx.fillText(r + (st[r][2] >= 0 ? ":" + st[r][2] : ""), ox + x * scale + R * scale + 2, oy + y * scale); }
      ctx.fillStyle = "#5b2a7a";
      for (const k of open) { const q = s.task(k); ctx.fillText("t" + k, ox + q[0] * scale + ts * scale / 2 + 2, oy + q[1] * scale - fs * 0.6); }
    }
    ctx.restore();
    return failed;
  }

  return { STATUS, mapCanvas, View, draw };
})();
