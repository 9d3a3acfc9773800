"use strict";
(function () {
  const D = JSON.parse(document.getElementById("dloplan-data").textContent);
  const N = D.masses, U = D.unit;
  const times = D.frame_steps.map(function (s) { return s * D.dt; });
  const T = times[times.length - 1];

  // Undo the delta coding; positions stay in whole units (exact) until drawn.
  function decode(flat, count) {
    const frames = [];
    let prev = null;
    for (let f = 0; f < count; f++) {
      const a = new Float64Array(2 * N);
      for (let i = 0; i < 2 * N; i++) a[i] = (prev ? prev[i] : 0) + flat[f * 2 * N + i];
      frames.push(a);
      prev = a;
    }
    return frames;
  }
  const systems = D.systems.map(function (s) { return decode(s.x, s.frames); });
  const initial = Float64Array.from(D.initial), target = Float64Array.from(D.target);
  const nominal = systems[0];
  const perturbed = systems.length - 1;

  const COLOURS = @COLOURS@;
  const L = D.labels || {};
  // The camera's observations (closed-loop runs only), each shown until the next is taken.
  const observations = (D.observations || []).map(function (o) {
    return { time: o.step * D.dt, count: o.points, x: Float64Array.from(o.x) };
  });
  const STEP_COLOURS = @STEP_COLOURS@;
  function stepColour(k) { return STEP_COLOURS[k % STEP_COLOURS.length]; }
  const ARM_COLOURS = @ARM_COLOURS@;
  function armColour(j) { return ARM_COLOURS[j % ARM_COLOURS.length]; }
  // The task's workspace and arms' reach, when it has limits (flat arrays in units, like the rope).
  const LIM = D.limits || null;
  function armsOf(k) {
    return LIM && LIM.step_arms.length ? " (arm" + (D.sequence[k].length > 1 ? "s " : " ") + LIM.step_arms[k].join(", ") + ")" : "";
  }

  const $ = function (id) { return document.getElementById(id); };
  const canvas = $("view"), ctx = canvas.getContext("2d");
  const slider = $("slider"), playButton = $("play"), speedSelect = $("speed");
  const toggles = { ensemble: $("show-ensemble"), target: $("show-target"), initial: $("show-initial"),
                    grippers: $("show-grippers") };
  Object.keys(toggles).forEach(function (k) { toggles[k].checked = !!D.show[k]; });
  toggles.ensemble.parentNode.lastChild.textContent = " perturbed copies (" + perturbed + ")";
  if (perturbed === 0) toggles.ensemble.disabled = true;
  if (L.others) toggles.ensemble.parentNode.lastChild.textContent = " " + L.others;
  const cameraToggle = $("show-camera");
  $("camera-toggle").hidden = observations.length === 0;
  const limitsToggle = $("show-limits");
  $("limits-toggle").hidden = !LIM;
  limitsToggle.checked = !!(LIM && D.show.limits);
  $("desc").textContent = D.description;
  slider.max = String(times.length - 1);

  // Grasp step k holds its points during time steps [S[k], S[k + 1]) (each step its own length).
  const S = D.step_starts, K = D.sequence.length;
  function graspStepAt(t) {
    const s = t / D.dt + 1e-6;
    if (t >= T || s >= S[K]) return -1;
    let k = 0;
    while (k + 1 < K && s >= S[k + 1]) k++;
    return k;
  }
  // Per step and gripper, the frames of the nominal rope while the step runs (for the paths).
  const paths = [];
  for (let k = 0; k < K; k++) {
    D.sequence[k].forEach(function (p) {
      const frames = [];
      for (let f = 0; f < nominal.length; f++) {
        if (D.frame_steps[f] >= S[k] && D.frame_steps[f] <= S[k + 1]) frames.push(f);
      }
      paths.push({ step: k, point: p, frames: frames });
    });
  }

  // World bounds of everything that is ever drawn: the view stays still while playing.
  let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  function include(a, count) {
    for (let i = 0; i < (count === undefined ? N : count); i++) {
      lo[0] = Math.min(lo[0], a[2 * i]); hi[0] = Math.max(hi[0], a[2 * i]);
      lo[1] = Math.min(lo[1], a[2 * i + 1]); hi[1] = Math.max(hi[1], a[2 * i + 1]);
    }
  }
  include(initial); include(target);
  systems.forEach(function (frames) { frames.forEach(function (a) { include(a); }); });
  observations.forEach(function (o) { include(o.x, o.count); });
  if (LIM) {
    // The workspace's corners and the arms' bases where they lie near the rope; far ones are cut
    // at the canvas's edge instead of shrinking the rope.
    const r = Math.max(hi[0] - lo[0], hi[1] - lo[1]);
    const nlo = [lo[0] - r, lo[1] - r], nhi = [hi[0] + r, hi[1] + r];
    const includeNear = function (a) {
      for (let i = 0; 2 * i < a.length; i++) {
        const x = a[2 * i], y = a[2 * i + 1];
        if (x < nlo[0] || x > nhi[0] || y < nlo[1] || y > nhi[1]) continue;
        lo[0] = Math.min(lo[0], x); hi[0] = Math.max(hi[0], x);
        lo[1] = Math.min(lo[1], y); hi[1] = Math.max(hi[1], y);
      }
    };
    includeNear(LIM.workspace);
    LIM.arms.forEach(function (arm) { includeNear(arm.base); });
  }

  let view = { scale: 1, ox: 0, oy: 0 }, css = { w: 1, h: 1 };
  let t = 0, playing = false, lastNow = null;

  function frameAt(time) {  // the last frame at or before `time`
    let a = 0, b = times.length - 1;
    while (a < b) { const m = (a + b + 1) >> 1; if (times[m] <= time + 1e-9) a = m; else b = m - 1; }
    return a;
  }
  // A system's positions at `time` (units), linear between frames; null after it diverged.
  function positionsAt(frames, time) {
    const f = frameAt(time);
    if (f >= frames.length) return null;
    if (f + 1 >= frames.length || times[f] >= time) return frames[f];
    const w = (time - times[f]) / (times[f + 1] - times[f]), a = frames[f], b = frames[f + 1];
    const out = new Float64Array(2 * N);
    for (let i = 0; i < 2 * N; i++) out[i] = a[i] + w * (b[i] - a[i]);
    return out;
  }
  function observationAt(time) {  // the last observation taken at or before `time`, or -1
    let k = -1;
    observations.forEach(function (o, j) { if (o.time <= time + 1e-9) k = j; });
    return k;
  }
  function px(a, i) { return [view.ox + view.scale * a[2 * i] * U, view.oy - view.scale * a[2 * i + 1] * U]; }

  function legendEntries() {
    const e = [];
    if (toggles.initial.checked) e.push({ kind: "line", colour: COLOURS.initial, text: "initial" });
    if (toggles.target.checked) e.push({ kind: "dots", colour: COLOURS.target, text: "target" });
    const rope = L.rope ? L.rope + (D.diverged[0] ? ", diverged" : "")
                        : D.diverged[0] ? "rope (nominal, diverged)" : "rope (nominal)";
    e.push({ kind: "rope", colour: COLOURS.rope, text: rope });
    if (toggles.ensemble.checked && perturbed > 0) {
      const lost = D.diverged.slice(1).filter(function (d) { return d; }).length;
      e.push({ kind: "faint", colour: COLOURS.ensemble,
               text: (L.others || perturbed + " perturbed (\u03c3 " + D.perturbation_std + " rad)") + (lost ? ", " + lost + " diverged" : "") });
    }
    if (observations.length && cameraToggle.checked) {
      const k = observationAt(t);
      e.push({ kind: "cross", colour: COLOURS.camera,
               text: k < 0 ? "camera (first view at t = " + observations[0].time.toFixed(2) + " s)"
                           : "camera at t = " + observations[k].time.toFixed(2) + " s (" + (k + 1) + " of " + observations.length + ")" });
    }
    for (let k = 0; k < K; k++) {
      const pts = D.sequence[k];
      e.push({ kind: "step", colour: stepColour(k),
               text: "step " + (k + 1) + ": point" + (pts.length > 1 ? "s " : " ") + pts.join(", ") + armsOf(k) });
    }
    if (LIM && limitsToggle.checked) {
      if (LIM.workspace.length) e.push({ kind: "area", colour: COLOURS.workspace, dashed: true, text: "workspace" });
      LIM.arms.forEach(function (arm, j) { e.push({ kind: "area", colour: armColour(j), text: "reach of arm " + arm.name }); });
    }
    return e;
  }

  function layout() {
    const dpr = window.devicePixelRatio || 1;
    css.w = Math.max(1, canvas.clientWidth); css.h = Math.max(1, canvas.clientHeight);
    canvas.width = Math.round(css.w * dpr); canvas.height = Math.round(css.h * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }
  const FONT = 13, ROW = 20, PAD = 8, SWATCH = 34;
  function fitView(legendW) {
    const margin = 16;
    let x0 = margin, y0 = margin, x1 = css.w - margin, y1 = css.h - margin;
    if (D.show.legend && legendW > 0 && css.w - legendW > 240) x1 -= legendW + margin;
    if (D.show.scale) y1 -= 28;
    const sx = Math.max(hi[0] - lo[0], 1) * U, sy = Math.max(hi[1] - lo[1], 1) * U;
    const ext = Math.max(sx, sy), w = Math.max(sx, 0.05 * ext), h = Math.max(sy, 0.05 * ext);
    const inset = 18;
    view.scale = Math.max(1e-9, Math.min((x1 - x0 - 2 * inset) / w, (y1 - y0 - 2 * inset) / h));
    view.ox = 0.5 * (x0 + x1) - view.scale * 0.5 * (lo[0] + hi[0]) * U;
    view.oy = 0.5 * (y0 + y1) + view.scale * 0.5 * (lo[1] + hi[1]) * U;
    return { x0: x0, y0: y0, x1: x1, y1: y1, inset: inset };
  }

  function polyline(a) {
    ctx.beginPath();
    for (let i = 0; i < N; i++) { const p = px(a, i); if (i === 0) ctx.moveTo(p[0], p[1]); else ctx.lineTo(p[0], p[1]); }
  }
  function loopPath(a) {  // a closed polygon, added to the current path
    for (let i = 0; 2 * i < a.length; i++) { const p = px(a, i); if (i === 0) ctx.moveTo(p[0], p[1]); else ctx.lineTo(p[0], p[1]); }
    ctx.closePath();
  }
  function cross(x, y, r) { ctx.moveTo(x - r, y - r); ctx.lineTo(x + r, y + r); ctx.moveTo(x - r, y + r); ctx.lineTo(x + r, y - r); }
  function midpoint(a, p) {
    const q = px(a, p), r = px(a, p + 1);
    return [0.5 * (q[0] + r[0]), 0.5 * (q[1] + r[1])];
  }
  function pathTo(path, upTo) {  // the path's polyline over its frames up to time upTo
    ctx.beginPath();
    let n = 0;
    for (let j = 0; j < path.frames.length; j++) {
      const f = path.frames[j];
      if (times[f] > upTo + 1e-9) break;
      const m = midpoint(nominal[f], path.point);
      if (n++ === 0) ctx.moveTo(m[0], m[1]); else ctx.lineTo(m[0], m[1]);
    }
    return n;
  }
  function niceLength(m) {  // 1, 2 or 5 x 10^k cm at most m metres
    const cm = m * 100, dec = Math.pow(10, Math.floor(Math.log10(cm)));
    let best = dec;
    [1, 2, 5, 10].forEach(function (k) { if (k * dec <= cm) best = k * dec; });
    return best / 100;
  }
  function lengthLabel(m) {
    const cm = m * 100;
    if (cm >= 100) return +m.toPrecision(3) + " m";
    if (cm < 0.1) return +(cm * 10).toPrecision(3) + " mm";
    return +cm.toPrecision(3) + " cm";
  }

  function draw() {
    ctx.save();
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, css.w, css.h);
    ctx.font = FONT + 'px "DejaVu Sans", "Segoe UI", system-ui, sans-serif';
    ctx.lineCap = "round"; ctx.lineJoin = "round";
    const entries = D.show.legend ? legendEntries() : [];
    let legendW = 0;
    entries.forEach(function (e) { legendW = Math.max(legendW, ctx.measureText(e.text).width); });
    if (entries.length) legendW += SWATCH + 10 + 2 * PAD;
    const plot = fitView(legendW);

    if (LIM && limitsToggle.checked) {
      LIM.arms.forEach(function (arm, j) {
        ctx.beginPath(); arm.loops.forEach(loopPath);
        ctx.fillStyle = armColour(j); ctx.globalAlpha = 0.10; ctx.fill("evenodd");
        ctx.strokeStyle = armColour(j); ctx.globalAlpha = 0.7; ctx.lineWidth = 1.5; ctx.stroke();
        ctx.globalAlpha = 1;
        const b = px(arm.base, 0);
        ctx.fillStyle = armColour(j); ctx.fillRect(b[0] - 5, b[1] - 5, 10, 10);
        ctx.fillStyle = COLOURS.rope; ctx.textBaseline = "middle"; ctx.fillText(arm.name, b[0] + 9, b[1]);
        ctx.textBaseline = "alphabetic";
      });
      if (LIM.workspace.length) {
        ctx.beginPath(); ctx.rect(0, 0, css.w, css.h); loopPath(LIM.workspace);
        ctx.fillStyle = COLOURS.workspace; ctx.globalAlpha = 0.12; ctx.fill("evenodd"); ctx.globalAlpha = 1;
        ctx.beginPath(); loopPath(LIM.workspace);
        ctx.strokeStyle = COLOURS.workspace; ctx.lineWidth = 1.5; ctx.setLineDash([5, 3.5]); ctx.stroke(); ctx.setLineDash([]);
      }
    }
    if (toggles.ensemble.checked) {
      for (let s = 1; s < systems.length; s++) {
        const a = positionsAt(systems[s], t);
        if (!a) continue;
        polyline(a);
        ctx.strokeStyle = "rgba(58,58,58,0.3)"; ctx.lineWidth = 2.4; ctx.stroke();
      }
    }
    if (toggles.initial.checked) {
      polyline(initial); ctx.strokeStyle = COLOURS.initial; ctx.lineWidth = 4; ctx.stroke();
    }
    if (toggles.target.checked) {
      polyline(target); ctx.strokeStyle = COLOURS.target; ctx.lineWidth = 4;
      ctx.setLineDash([0, 9]); ctx.stroke(); ctx.setLineDash([]);
    }
    const current = graspStepAt(t);
    if (toggles.grippers.checked) {
      paths.forEach(function (path) {
        ctx.strokeStyle = stepColour(path.step);
        ctx.lineWidth = 2.4;
        if (current >= 0 && path.step > current) {
          // Still to come: the whole path, faint and dashed.
          ctx.globalAlpha = 0.35; ctx.setLineDash([6, 5]);
          if (pathTo(path, Infinity) > 1) ctx.stroke();
          ctx.setLineDash([]);
        } else {
          ctx.globalAlpha = path.step === current ? 0.95 : 0.6;
          if (pathTo(path, t) > 1) ctx.stroke();
          if (path.step === current) {
            ctx.globalAlpha = 0.25; ctx.setLineDash([6, 5]);
            if (pathTo(path, Infinity) > 1) ctx.stroke();
            ctx.setLineDash([]);
          }
        }
        ctx.globalAlpha = 1;
      });
      // The step's number where its path starts, nudged up when discs would overlap.
      const placed = [];
      ctx.font = "bold " + (FONT - 1) + 'px "DejaVu Sans", "Segoe UI", system-ui, sans-serif';
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      paths.forEach(function (path) {
        if (!path.frames.length) return;
        const c = midpoint(nominal[path.frames[0]], path.point), r = 9;
        for (let n = 0; n < 12 && placed.some(function (q) { return Math.hypot(q[0] - c[0], q[1] - c[1]) < 2.1 * r; }); n++) c[1] -= 2.2 * r;
        placed.push(c);
        ctx.beginPath(); ctx.arc(c[0], c[1], r, 0, 2 * Math.PI);
        ctx.fillStyle = stepColour(path.step); ctx.fill();
        ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.5; ctx.stroke();
        ctx.fillStyle = "#fff"; ctx.fillText(String(path.step + 1), c[0], c[1] + 0.5);
      });
      ctx.textAlign = "left"; ctx.textBaseline = "alphabetic";
      ctx.font = FONT + 'px "DejaVu Sans", "Segoe UI", system-ui, sans-serif';
    }
    const rope = positionsAt(nominal, t);
    if (rope) {
      polyline(rope); ctx.strokeStyle = COLOURS.rope; ctx.lineWidth = 3; ctx.stroke();
      ctx.fillStyle = COLOURS.rope;
      ctx.beginPath();
      for (let i = 0; i < N; i++) { const p = px(rope, i); ctx.moveTo(p[0] + 3.2, p[1]); ctx.arc(p[0], p[1], 3.2, 0, 2 * Math.PI); }
      ctx.fill();
      // The grippers of the running step: a jaw across the grasped pair, a disc at its middle.
      if (current >= 0) {
        D.sequence[current].forEach(function (p) {
          const a = px(rope, p), b = px(rope, p + 1), m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
          let dx = b[0] - a[0], dy = b[1] - a[1];
          const len = Math.hypot(dx, dy) || 1; dx /= len; dy /= len;
          ctx.strokeStyle = stepColour(current); ctx.lineWidth = 7; ctx.lineCap = "butt";
          ctx.beginPath(); ctx.moveTo(m[0] - 11 * dx, m[1] - 11 * dy); ctx.lineTo(m[0] + 11 * dx, m[1] + 11 * dy); ctx.stroke();
          ctx.lineCap = "round";
          ctx.beginPath(); ctx.arc(m[0], m[1], 6, 0, 2 * Math.PI);
          ctx.fillStyle = stepColour(current); ctx.fill();
          ctx.strokeStyle = "#fff"; ctx.lineWidth = 2; ctx.stroke();
        });
      }
    }

    const seen = cameraToggle.checked ? observationAt(t) : -1;
    if (seen >= 0) {
      const o = observations[seen];
      ctx.strokeStyle = COLOURS.camera; ctx.lineWidth = 1.8; ctx.lineCap = "butt";
      ctx.beginPath();
      for (let i = 0; i < o.count; i++) { const p = px(o.x, i); cross(p[0], p[1], 4.5); }
      ctx.stroke();
      ctx.lineCap = "round";
    }

    if (D.show.scale) {
      const length = niceLength(0.25 * (plot.x1 - plot.x0) / view.scale), w = length * view.scale;
      const x0 = plot.x0 + plot.inset, y = plot.y1 + 14;
      ctx.strokeStyle = COLOURS.rope; ctx.lineWidth = 2; ctx.lineCap = "butt";
      ctx.beginPath();
      ctx.moveTo(x0, y - 5); ctx.lineTo(x0, y + 5); ctx.moveTo(x0, y); ctx.lineTo(x0 + w, y);
      ctx.moveTo(x0 + w, y - 5); ctx.lineTo(x0 + w, y + 5); ctx.stroke();
      ctx.lineCap = "round";
      ctx.fillStyle = COLOURS.rope; ctx.textBaseline = "middle";
      ctx.fillText(lengthLabel(length), x0 + w + 8, y);
      ctx.textBaseline = "alphabetic";
    }
    if (entries.length) {
      const x0 = css.w - 16 - legendW, y0 = 16, h = entries.length * ROW + 2 * PAD - (ROW - FONT);
      ctx.fillStyle = "rgba(255,255,255,0.92)"; ctx.fillRect(x0, y0, legendW, h);
      ctx.strokeStyle = "#c8c8c8"; ctx.lineWidth = 1; ctx.strokeRect(x0 + 0.5, y0 + 0.5, legendW - 1, h - 1);
      let y = y0 + PAD + FONT / 2;
      entries.forEach(function (e) {
        const a = x0 + PAD, b = a + SWATCH;
        ctx.strokeStyle = e.colour;
        if (e.kind === "area") {
          ctx.fillStyle = e.colour; ctx.globalAlpha = 0.14; ctx.fillRect(a, y - 6, SWATCH, 12); ctx.globalAlpha = 1;
          ctx.lineWidth = 1.5; if (e.dashed) ctx.setLineDash([5, 3.5]);
          ctx.strokeRect(a, y - 6, SWATCH, 12); ctx.setLineDash([]);
          ctx.fillStyle = COLOURS.rope; ctx.textBaseline = "middle";
          ctx.fillText(e.text, b + 10, y);
          ctx.textBaseline = "alphabetic";
          y += ROW;
          return;
        }
        if (e.kind === "cross") {
          ctx.lineWidth = 1.8; ctx.beginPath();
          for (let j = 0; j < 3; j++) cross(a + 5 + 12 * j, y, 4.5);
          ctx.stroke();
          ctx.fillStyle = COLOURS.rope; ctx.textBaseline = "middle";
          ctx.fillText(e.text, b + 10, y);
          ctx.textBaseline = "alphabetic";
          y += ROW;
          return;
        }
        ctx.beginPath(); ctx.moveTo(a, y); ctx.lineTo(b, y);
        ctx.globalAlpha = e.kind === "faint" ? 0.45 : 1;
        ctx.lineWidth = e.kind === "faint" ? 2.4 : e.kind === "dots" ? 4 : 3.5;
        if (e.kind === "dots") ctx.setLineDash([0, 9]);
        ctx.stroke(); ctx.setLineDash([]); ctx.globalAlpha = 1;
        if (e.kind === "step") {
          ctx.beginPath(); ctx.arc(0.5 * (a + b), y, 6, 0, 2 * Math.PI); ctx.fillStyle = e.colour; ctx.fill();
        }
        ctx.fillStyle = COLOURS.rope; ctx.textBaseline = "middle";
        ctx.fillText(e.text, b + 10, y);
        ctx.textBaseline = "alphabetic";
        y += ROW;
      });
    }
    ctx.restore();
    showStatus(current);
  }

  function showStatus(current) {
    const f = frameAt(t);
    $("time").textContent = "t = " + t.toFixed(3) + " s / " + T.toFixed(3) + " s";
    let text;
    if (current >= 0) {
      const pts = D.sequence[current];
      text = "step " + (current + 1) + " of " + K + ": gripper" + (pts.length > 1 ? "s on points " : " on point ") + pts.join(", ") + armsOf(current);
    } else if (t >= T - 1e-9) {
      text = "end";
    } else {
      text = "settling (no grasp)";
    }
    if (f >= nominal.length) text += " \u2014 nominal rope diverged after t = " + times[nominal.length - 1].toFixed(3) + " s";
    $("step").textContent = text;
    $("step").style.color = current >= 0 ? stepColour(current) : "";
    slider.value = String(f);
    playButton.innerHTML = playing ? "&#10074;&#10074; Pause" : "&#9654; Play";
  }

  function tick(now) {
    if (!playing) return;
    if (lastNow !== null) t += (now - lastNow) / 1000 * Number(speedSelect.value);
    lastNow = now;
    if (t >= T) { t = T; playing = false; }
    draw();
    if (playing) requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    if (on && t >= T) t = 0;
    playing = on; lastNow = null;
    draw();
    if (on) requestAnimationFrame(tick);
  }
  playButton.addEventListener("click", function () { setPlaying(!playing); });
  slider.addEventListener("input", function () { playing = false; t = times[Number(slider.value)]; draw(); });
  Object.keys(toggles).forEach(function (k) { toggles[k].addEventListener("change", draw); });
  cameraToggle.addEventListener("change", draw);
  limitsToggle.addEventListener("change", draw);
  document.addEventListener("keydown", function (e) {
    const tag = e.target && e.target.tagName;
    if (tag === "INPUT" || tag === "SELECT" || tag === "BUTTON") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault();
      const f = Math.min(times.length - 1, Math.max(0, frameAt(t) + (e.key === "ArrowRight" ? 1 : -1)));
      playing = false; t = times[f]; draw();
    }
  });
  function resize() { layout(); draw(); }
  new ResizeObserver(resize).observe($("stage"));
  resize();

  // For tests and scripts: read-only views of the state, and the world-to-canvas map (CSS px).
  window.dloplan = {
    data: D,
    times: times,
    state: function () {
      return { t: t, frame: frameAt(t), step: graspStepAt(t), playing: playing,
               observation: cameraToggle.checked ? observationAt(t) : -1 };
    },
    toCanvas: function (x, y) { return [view.ox + view.scale * x, view.oy - view.scale * y]; },
    nominalAt: function (time) {
      const a = positionsAt(nominal, time);
      if (!a) return null;
      const out = [];
      for (let i = 0; i < N; i++) out.push([a[2 * i] * U, a[2 * i + 1] * U]);
      return out;
    },
  };
})();
