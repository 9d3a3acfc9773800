#include "dloplan/render/animation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "dloplan/common/error.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "limits_outline.hpp"
#include "palette.hpp"

namespace dloplan {

namespace {

namespace palette = render_detail::palette;

// Positions are written as whole multiples of this (0.1 mm): far below what a screen shows,
// and small integers keep the file small.
constexpr double kUnit = 1e-4;
// Beyond this a finite position is treated as diverged (it would not fit the integer coding).
constexpr double kMaxCoordinate = 1e5;

bool representable(const Eigen::Matrix2Xd& x) {
  return x.allFinite() && x.cwiseAbs().maxCoeff() <= kMaxCoordinate;
}

std::vector<long> quantized(const Eigen::Matrix2Xd& x) {
  std::vector<long> out;
  out.reserve(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    out.push_back(std::lround(x(0, i) / kUnit));
    out.push_back(std::lround(x(1, i) / kUnit));
  }
  return out;
}

// Frame 0 absolute, every later frame as the difference to the one before, all in kUnit:
// a rope moves a few millimetres between frames, so most numbers have one or two digits.
nlohmann::json deltaCoded(const std::vector<Eigen::Matrix2Xd>& frames) {
  nlohmann::json out = nlohmann::json::array();
  std::vector<long> previous;
  for (const Eigen::Matrix2Xd& x : frames) {
    const std::vector<long> q = quantized(x);
    for (std::size_t i = 0; i < q.size(); ++i) out.push_back(previous.empty() ? q[i] : q[i] - previous[i]);
    previous = q;
  }
  return out;
}

nlohmann::json layersJson(unsigned layers) {
  return {{"initial", (layers & kLayerInitial) != 0},   {"target", (layers & kLayerTarget) != 0},
          {"ensemble", (layers & kLayerEnsemble) != 0}, {"grippers", (layers & kLayerGrippers) != 0},
          {"scale", (layers & kLayerScale) != 0},       {"legend", (layers & kLayerLegend) != 0}};
}

// JSON inside <script type="application/json">: only "</script" or "<!--" could end it early,
// so every '<' (which JSON has only inside strings) becomes its \u escape.
std::string scriptSafe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (const char c : json) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

// The page around the data. Plain canvas 2D and DOM, no library: the file must work offline
// and stay readable. window.dloplan exposes the state for tests and scripts (docs/render.md).
constexpr std::string_view kPageHead = R"DLOPLAN(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="dloplan render">
<title>dloplan animation</title>
<style>
html, body { margin: 0; height: 100%; }
body { display: flex; flex-direction: column; font: 14px/1.35 "DejaVu Sans", "Segoe UI", system-ui, sans-serif;
       color: #1e1e1e; background: #fff; }
#bar { display: flex; flex-wrap: wrap; align-items: center; gap: 6px 14px; padding: 6px 10px;
       background: #f4f4f4; border-bottom: 1px solid #c8c8c8; }
#bar label { white-space: nowrap; user-select: none; }
#play { min-width: 6.5em; font: inherit; padding: 2px 8px; }
#slider { flex: 1 1 260px; min-width: 160px; }
#time, #step { white-space: nowrap; font-variant-numeric: tabular-nums; }
#time { min-width: 11em; }
#step { font-weight: bold; min-width: 20em; }
#desc { padding: 2px 10px 4px; color: #555; font-size: 12px; border-bottom: 1px solid #e0e0e0; }
#desc:empty { display: none; }
#stage { flex: 1; position: relative; min-height: 180px; }
#view { position: absolute; left: 0; top: 0; width: 100%; height: 100%; display: block; }
</style>
</head>
<body>
<div id="bar">
  <button id="play" type="button" title="Play or pause (space)">&#9654; Play</button>
  <input id="slider" type="range" min="0" max="0" step="1" value="0" title="Time (arrow keys step a frame)">
  <span id="time"></span>
  <span id="step"></span>
  <label>speed <select id="speed">
    <option value="0.1">0.1&times;</option><option value="0.25">0.25&times;</option>
    <option value="0.5">0.5&times;</option><option value="1" selected>1&times;</option>
    <option value="2">2&times;</option><option value="4">4&times;</option></select></label>
  <label><input id="show-ensemble" type="checkbox"> perturbed copies</label>
  <label><input id="show-target" type="checkbox"> target</label>
  <label><input id="show-initial" type="checkbox"> initial</label>
  <label><input id="show-grippers" type="checkbox"> gripper paths</label>
  <label id="camera-toggle" hidden><input id="show-camera" type="checkbox" checked> camera</label>
  <label id="limits-toggle" hidden><input id="show-limits" type="checkbox"> limits</label>
</div>
<div id="desc"></div>
<div id="stage"><canvas id="view"></canvas></div>
<script type="application/json" id="dloplan-data">)DLOPLAN";

constexpr std::string_view kPageTail = R"DLOPLAN(</script>
<script>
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
</script>
</body>
</html>
)DLOPLAN";

// The page's tail with the palette's colours in place of its @COLOURS@ and @STEP_COLOURS@.
const std::string& pageTail() {
  static const std::string tail = [] {
    using palette::css;
    std::string steps;
    for (const unsigned c : palette::kSteps)
      steps += fmt::format("{}\"{}\"", steps.empty() ? "" : ", ", css(c));
    std::string arms;
    for (const unsigned c : palette::kArms) arms += fmt::format("{}\"{}\"", arms.empty() ? "" : ", ", css(c));
    const std::string colours = fmt::format(
        "{{ initial: \"{}\", target: \"{}\", rope: \"{}\", ensemble: \"{}\", camera: \"{}\", workspace: "
        "\"{}\" }}",
        css(palette::kInitial), css(palette::kTarget), css(palette::kInk), css(palette::kEnsemble),
        css(palette::kCamera), css(palette::kWorkspace));
    std::string text(kPageTail);
    const auto put = [&text](std::string_view marker, const std::string& value) {
      const std::size_t at = text.find(marker);
      DLOPLAN_ASSERT(at != std::string::npos, "the page has the palette's marker");
      text.replace(at, marker.size(), value);
    };
    put("@COLOURS@", colours);
    put("@STEP_COLOURS@", "[" + steps + "]");
    put("@ARM_COLOURS@", "[" + arms + "]");
    return text;
  }();
  return tail;
}

}  // namespace

void checkAnimationOptions(const AnimationOptions& options) {
  if (!std::isfinite(options.fps) || options.fps < 1.0 || options.fps > 1000.0) {
    throw InputError("--fps",
                     fmt::format("must be between 1 and 1000 frames per second, got {}", options.fps));
  }
}

Animation buildAnimation(const Task& task, const Plan& plan, const AnimationOptions& options) {
  checkAnimationOptions(options);
  const ControlSchedule schedule = plan.schedule(task);
  const Dynamics integrator = task.dynamics();  // the task's model, full or abstracted
  const std::vector<RodSystem> ensemble =
      makeEnsemble(task.material, task.rope(), task.ensemble, EnsemblePurpose::kOptimization);

  Animation a;
  a.description = task.description;
  a.dt = task.dt;
  a.frame_steps = std::max(1, static_cast<int>(std::lround(1.0 / (options.fps * task.dt))));
  const int last = schedule.numTimeSteps();
  for (int t = 0; t < last; t += a.frame_steps) a.steps.push_back(t);
  a.steps.push_back(last);
  a.initial = ensemble.front().initial.x;
  a.target = task.target;
  a.sequence = schedule.sequence();
  a.durations = schedule.durations();
  for (int k = 0; k <= schedule.numSteps(); ++k) a.step_starts.push_back(schedule.stepStart(k));
  a.settle = schedule.settle();
  a.perturbation_std = task.ensemble.perturbation_std;
  a.layers = options.layers;
  if (task.limits.any()) {
    a.workspace = task.limits.workspace;
    for (const Arm& arm : task.limits.arms)
      a.arms.push_back({arm.name, arm.base, render_detail::reachOutline(arm)});
    const ArmAssignment arms = plan.armAssignment(task);
    for (std::size_t k = 0; k < arms.arms.size(); ++k) {
      std::vector<std::string> names;
      for (std::size_t g = 0; g < a.sequence[k].points.size(); ++g) {
        names.push_back(task.limits.arms[static_cast<std::size_t>(arms.arms[k][g])].name);
      }
      a.step_arms.push_back(std::move(names));
    }
  }

  for (const RodSystem& system : ensemble) {
    std::vector<Eigen::Matrix2Xd> frames;
    bool lost = false;
    const auto observe = [&](int t, const RodState& state, std::span<const GripperCommand> /*commands*/) {
      if (lost || (t % a.frame_steps != 0 && t != last)) return;
      if (!representable(state.x)) {
        lost = true;
        return;
      }
      frames.push_back(state.x);
    };
    const RolloutResult r =
        simulateRollout(integrator, system.rod, system.initial, schedule, plan.theta, observe);
    a.systems.push_back(std::move(frames));
    a.diverged.push_back(r.diverged || lost);
  }
  return a;
}

std::string animationHtml(const Animation& a) {
  DLOPLAN_ASSERT(!a.steps.empty() && !a.systems.empty() && !a.systems.front().empty(),
                 "an animation has at least the nominal rope's first frame");
  nlohmann::json systems = nlohmann::json::array();
  for (std::size_t s = 0; s < a.systems.size(); ++s) {
    systems.push_back({{"frames", a.systems[s].size()}, {"x", deltaCoded(a.systems[s])}});
  }
  nlohmann::json sequence = nlohmann::json::array();
  for (const GraspStep& step : a.sequence) sequence.push_back(step.points);
  DLOPLAN_ASSERT(a.step_starts.size() == a.sequence.size() + 1, "an animation knows where every step starts");
  nlohmann::json data = {{"format", "dloplan-animation-1"},
                         {"description", a.description},
                         {"unit", kUnit},
                         {"masses", a.initial.cols()},
                         {"dt", a.dt},
                         {"frame_steps", a.steps},
                         {"step_starts", a.step_starts},
                         {"sequence", sequence},
                         {"durations", a.durations},
                         {"settle", a.settle},
                         {"perturbation_std", a.perturbation_std},
                         {"initial", deltaCoded({a.initial})},
                         {"target", deltaCoded({a.target})},
                         {"diverged", a.diverged},
                         {"systems", systems},
                         {"show", layersJson(a.layers)}};
  if (!a.observations.empty()) {
    nlohmann::json observations = nlohmann::json::array();
    for (const AnimationObservation& o : a.observations) {
      DLOPLAN_ASSERT(representable(o.points), "an observation is a finite set of points");
      observations.push_back({{"step", o.step}, {"points", o.points.cols()}, {"x", deltaCoded({o.points})}});
    }
    data["observations"] = std::move(observations);
  }
  if (!a.rope_label.empty() || !a.others_label.empty()) {
    data["labels"] = {{"rope", a.rope_label}, {"others", a.others_label}};
  }
  if (!a.workspace.empty() || !a.arms.empty()) {
    const auto points = [](const std::vector<Eigen::Vector2d>& loop) {
      Eigen::Matrix2Xd x(2, static_cast<Eigen::Index>(loop.size()));
      for (std::size_t i = 0; i < loop.size(); ++i) x.col(static_cast<Eigen::Index>(i)) = loop[i];
      return quantized(x.cwiseMax(-kMaxCoordinate).cwiseMin(kMaxCoordinate));  // far edges stay far
    };
    nlohmann::json arms = nlohmann::json::array();
    for (const Animation::ArmReach& arm : a.arms) {
      nlohmann::json loops = nlohmann::json::array();
      for (const auto& loop : arm.loops) loops.push_back(points(loop));
      arms.push_back({{"name", arm.name}, {"base", points({arm.base})}, {"loops", loops}});
    }
    data["limits"] = {{"workspace", points(a.workspace)}, {"arms", arms}, {"step_arms", a.step_arms}};
    data["show"]["limits"] = (a.layers & kLayerLimits) != 0;
  }
  std::string out;
  const std::string json = scriptSafe(data.dump());
  const std::string& tail = pageTail();
  out.reserve(kPageHead.size() + json.size() + tail.size());
  out += kPageHead;
  out += json;
  out += tail;
  return out;
}

bool isAnimationPath(const std::filesystem::path& path) {
  const std::string ext = lowercaseExtension(path);
  return ext == ".html" || ext == ".htm";
}

void renderAnimationToFile(const Task& task, const Plan& plan, const AnimationOptions& options,
                           const std::filesystem::path& path) {
  writeFileAtomically(path, animationHtml(buildAnimation(task, plan, options)));
}

}  // namespace dloplan
