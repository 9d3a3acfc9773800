// The HTML animation in a real browser (issue 5): renders the S example's hand-written plan
// with the built dloplan, opens the page over file:// in headless Chromium and checks that
// it loads without console or page errors and fetches nothing, that the slider moves the
// rope (screenshots at two times differ where the rope moved), that the perturbed copies
// switch off and on, and that play/pause runs the clock. Then the same plan with a camera's
// observation after step 1 (render --observed): drawn from the end of step 1 on, at its points,
// and switched off and on.
//
// node animation.test.mjs --dloplan BIN --source REPO --work DIR
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";
import { PNG } from "pngjs";
import { openPage, showTime } from "./chromium.mjs";

const started = Date.now();
const argv = process.argv.slice(2);
const arg = (name) => {
  const i = argv.indexOf(name);
  if (i < 0 || i + 1 >= argv.length) throw new Error(`missing ${name}`);
  return argv[i + 1];
};
const dloplan = arg("--dloplan");
const source = arg("--source");
const work = arg("--work");
fs.mkdirSync(work, { recursive: true });

const html = path.join(work, "s_shape_hand.html");
fs.rmSync(html, { force: true });
execFileSync(dloplan, ["render", path.join(source, "examples/s_shape.json"), "--plan",
  path.join(source, "examples/plans/s_shape_hand.json"), "-o", html, "-q"], { stdio: "inherit" });
console.log(`page: ${html} (${fs.statSync(html).size} bytes)`);
const observedHtml = path.join(work, "s_shape_hand_observed.html");
fs.rmSync(observedHtml, { force: true });
execFileSync(dloplan, ["render", path.join(source, "examples/s_shape.json"), "--plan",
  path.join(source, "examples/plans/s_shape_hand.json"), "--observed",
  path.join(source, "examples/closed_loop/s_shape_after_step_1.json"), "--after", "1", "-o", observedHtml, "-q"],
  { stdio: "inherit" });

// The same plan with steps of their own durations (0.5, 1.5 and 1 s): the timeline's steps follow.
const retimedPlan = path.join(work, "s_shape_hand_retimed.json");
const hand = JSON.parse(fs.readFileSync(path.join(source, "examples/plans/s_shape_hand.json"), "utf8"));
delete hand.duration;
hand.durations = [0.5, 1.5, 1.0];
fs.writeFileSync(retimedPlan, JSON.stringify(hand));
const retimedHtml = path.join(work, "s_shape_hand_retimed.html");
fs.rmSync(retimedHtml, { force: true });
execFileSync(dloplan, ["render", path.join(source, "examples/s_shape.json"), "--plan", retimedPlan, "-o",
  retimedHtml, "-q"], { stdio: "inherit" });

// Pixels whose colour differs by more than `tolerance` in any channel.
function differing(a, b, tolerance = 24) {
  assert.equal(a.width, b.width);
  assert.equal(a.height, b.height);
  const mask = new Uint8Array(a.width * a.height);
  let count = 0;
  for (let i = 0; i < mask.length; i++) {
    for (let c = 0; c < 3; c++) {
      if (Math.abs(a.data[4 * i + c] - b.data[4 * i + c]) > tolerance) {
        mask[i] = 1;
        count++;
        break;
      }
    }
  }
  return { mask, count, width: a.width, height: a.height };
}
// Whether the mask has a differing pixel within `r` px of (x, y).
function near(diff, x, y, r = 3) {
  for (let dy = -r; dy <= r; dy++) {
    for (let dx = -r; dx <= r; dx++) {
      const u = Math.round(x) + dx, v = Math.round(y) + dy;
      if (u >= 0 && v >= 0 && u < diff.width && v < diff.height && diff.mask[v * diff.width + u]) return true;
    }
  }
  return false;
}

const { page, close } = await openPage({ width: 1280, height: 800 });
const problems = [];
page.on("console", (m) => {
  if (m.type() === "error") problems.push(`console error: ${m.text()}`);
  else if (m.type() === "warning") console.log(`console warning (not a failure): ${m.text()}`);
});
page.on("pageerror", (e) => problems.push(`page error: ${e}`));
page.on("request", (r) => {
  if (!r.url().startsWith("file:")) problems.push(`request to ${r.url()}`);
});

try {
  await page.goto(pathToFileURL(html).href);
  await page.waitForFunction(() => window.dloplan !== undefined, null, { timeout: 30_000 });
  const canvas = page.locator("#view");
  const shot = async () => PNG.sync.read(await canvas.screenshot());

  const times = await page.evaluate(() => window.dloplan.times);
  assert.equal(times.length, 151, "3 s at 50 frames per second, both ends");
  assert.equal(await page.locator("#slider").getAttribute("max"), "150");
  assert.match(await page.locator("#time").textContent(), /^t = 0\.000 s \/ 3\.000 s$/);
  assert.match(await page.locator("#step").textContent(), /^step 1 of 3: gripper on point 0$/);
  assert.equal(await page.locator("#show-ensemble").isChecked(), true);

  // Two times in different grasp steps.
  const frameA = await showTime(page, 0.5);
  const a = await shot();
  assert.match(await page.locator("#time").textContent(), /^t = 0\.500 s/);
  const frameB = await showTime(page, 2.5);
  const b = await shot();
  assert.match(await page.locator("#time").textContent(), /^t = 2\.500 s/);
  assert.match(await page.locator("#step").textContent(), /^step 3 of 3: gripper on point 6$/);
  const state = await page.evaluate(() => window.dloplan.state());
  assert.equal(state.frame, frameB);
  assert.equal(state.playing, false);

  const moved = differing(a, b);
  console.log(`slider t = ${times[frameA]} s -> ${times[frameB]} s: ${moved.count} pixels differ (${a.width} x ${a.height})`);
  assert.ok(moved.count > 2000, `expected the rope to move on screen, ${moved.count} pixels differ`);

  // Where a mass moved by more than 8 px, the picture changed at both its old and new place.
  const [ropeA, ropeB] = await page.evaluate(([ta, tb]) => [ta, tb].map((t) =>
    window.dloplan.nominalAt(t).map(([x, y]) => window.dloplan.toCanvas(x, y))), [times[frameA], times[frameB]]);
  let movedMasses = 0, seen = 0;
  for (let i = 0; i < ropeA.length; i++) {
    if (Math.hypot(ropeA[i][0] - ropeB[i][0], ropeA[i][1] - ropeB[i][1]) <= 8) continue;
    movedMasses++;
    if (near(moved, ...ropeA[i]) && near(moved, ...ropeB[i])) seen++;
  }
  console.log(`masses that moved more than 8 px: ${movedMasses}, with changed pixels at both places: ${seen}`);
  assert.ok(movedMasses >= 5, `only ${movedMasses} masses moved`);
  assert.ok(seen >= 0.9 * movedMasses, `${seen} of ${movedMasses} moved masses show in the difference`);

  // Perturbed copies off, then on again: the picture changes, then comes back exactly.
  await page.locator("#show-ensemble").uncheck();
  const off = await shot();
  const ensemble = differing(b, off, 8);
  console.log(`perturbed copies off: ${ensemble.count} pixels differ`);
  assert.ok(ensemble.count > 1000, `switching the perturbed copies off changed ${ensemble.count} pixels`);
  await page.locator("#show-ensemble").check();
  const on = await shot();
  assert.equal(differing(b, on, 0).count, 0, "the same state draws the same pixels");

  // The target overlay switches too.
  await page.locator("#show-target").uncheck();
  const noTarget = differing(b, await shot(), 8);
  console.log(`target off: ${noTarget.count} pixels differ`);
  assert.ok(noTarget.count > 300);
  await page.locator("#show-target").check();

  // Play runs the clock at the chosen speed; pause stops it.
  await showTime(page, 0);
  await page.locator("#speed").selectOption("2");
  await page.locator("#play").click();
  await page.waitForFunction(() => window.dloplan.state().t > 0.3, null, { timeout: 10_000 });
  assert.match(await page.locator("#play").textContent(), /Pause/);
  await page.locator("#play").click();
  const paused = await page.evaluate(() => window.dloplan.state());
  assert.equal(paused.playing, false);
  await page.waitForTimeout(200);
  assert.equal((await page.evaluate(() => window.dloplan.state())).t, paused.t, "paused means still");
  // Space plays to the end when the slider does not have the focus.
  await page.locator("#view").click();
  await page.locator("#speed").selectOption("4");
  await page.locator("#view").click();
  await page.keyboard.press(" ");
  await page.waitForFunction(() => !window.dloplan.state().playing, null, { timeout: 10_000 });
  assert.match(await page.locator("#step").textContent(), /^end/);
  assert.equal(await page.locator("#slider").inputValue(), "150");

  // A laptop-sized window: the canvas fills what the controls leave.
  await page.setViewportSize({ width: 1024, height: 600 });
  await page.waitForTimeout(100);
  const box = await canvas.boundingBox();
  assert.ok(box.width === 1024 && box.height > 450 && box.y + box.height <= 600, JSON.stringify(box));

  assert.equal(await page.locator("#camera-toggle").isHidden(), true, "no camera toggle without observations");

  // The page with the camera's view after step 1.
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.goto(pathToFileURL(observedHtml).href);
  await page.waitForFunction(() => window.dloplan !== undefined, null, { timeout: 30_000 });
  assert.equal(await page.locator("#show-camera").isVisible(), true);
  await showTime(page, 0.5);
  assert.equal((await page.evaluate(() => window.dloplan.state())).observation, -1, "not yet seen during step 1");
  await showTime(page, 1.5);
  assert.equal((await page.evaluate(() => window.dloplan.state())).observation, 0, "seen from the end of step 1");
  const withCamera = await shot();
  await page.locator("#show-camera").uncheck();
  const camera = differing(withCamera, await shot(), 8);
  const points = await page.evaluate(() => {
    const o = window.dloplan.data.observations[0], U = window.dloplan.data.unit;
    const out = [];
    for (let i = 0; i < o.points; i++) out.push(window.dloplan.toCanvas(o.x[2 * i] * U, o.x[2 * i + 1] * U));
    return out;
  });
  const marked = points.filter((p) => near(camera, ...p, 5)).length;
  console.log(`camera off: ${camera.count} pixels differ; ${marked} of ${points.length} observed points among them`);
  assert.ok(points.length >= 5 && marked === points.length, `${marked} of ${points.length} observed points drawn`);
  await page.locator("#show-camera").check();
  assert.equal(differing(withCamera, await shot(), 0).count, 0, "the camera switches back on");

  // Steps of their own durations: step 2 runs from 0.5 s to 2 s.
  await page.goto(pathToFileURL(retimedHtml).href);
  await page.waitForFunction(() => window.dloplan !== undefined, null, { timeout: 30_000 });
  for (const [t, step] of [[0.4, /^step 1 of 3: gripper on point 0$/], [0.6, /^step 2 of 3: gripper on point 18$/],
    [1.9, /^step 2 of 3: gripper on point 18$/], [2.1, /^step 3 of 3: gripper on point 6$/]]) {
    await showTime(page, t);
    assert.match(await page.locator("#step").textContent(), step, `at t = ${t} s`);
  }

  assert.deepEqual(problems, [], "no console errors, page errors or requests beyond file://");
} finally {
  await close();
}
console.log(`browser test passed in ${((Date.now() - started) / 1000).toFixed(1)} s`);
