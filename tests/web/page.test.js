// The page in a real browser: Playwright (playwright-core) driving Debian's
// Chromium against `safeflight serve` started here on a free port. Screenshots
// go to build/web-artifacts/ (or $SAFEFLIGHT_ARTIFACTS).

import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { spawn, execFileSync } from "node:child_process";
import { mkdirSync, existsSync, readFileSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "../..");
// Waits are for events, not deadlines: on a busy machine (two suites at once)
// the server transcribes and flies several times slower than alone.
const WAIT = 90000;
const bin = process.env.SAFEFLIGHT_BIN || join(root, "build/safeflight");
const artifacts = process.env.SAFEFLIGHT_ARTIFACTS || join(root, "build/web-artifacts");
const browserPath = process.env.CHROMIUM || "/usr/bin/chromium";
mkdirSync(artifacts, { recursive: true });

let server, base, browser;
const serverLog = [];

/// Starts the server on a free port; resolves with its base URL.
function startServer() {
  return new Promise((ok, fail) => {
    server = spawn(bin, ["serve", "--port", "0", "--sim-speed", "2",
                         "--scenario", join(root, "scenarios/corridor.json")],
                   { stdio: ["ignore", "ignore", "pipe"] });
    const timer = setTimeout(() => fail(new Error("the server did not start:\n" + serverLog.join(""))), 15000);
    server.stderr.on("data", (d) => {
      serverLog.push(String(d));
      const m = String(d).match(/on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) { clearTimeout(timer); ok(m[1]); }
    });
    server.on("exit", (code) => fail(new Error(`the server exited (${code}):\n${serverLog.join("")}`)));
  });
}

before(async () => {
  assert.ok(existsSync(bin), `build the project first: ${bin} is missing`);
  assert.ok(existsSync(browserPath), `${browserPath} is missing: scripts/install-deps.sh installs Debian's chromium`);
  base = await startServer();
  browser = await chromium.launch({
    executablePath: browserPath,
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
});

after(async () => {
  await browser?.close();
  server?.kill("SIGTERM");
});

async function openPage(viewport, extra = {}) {
  const context = await browser.newContext({ viewport, ...extra });
  const page = await context.newPage();
  const foreign = [];
  page.on("request", (r) => { if (!r.url().startsWith(base)) foreign.push(r.url()); });
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto(base + "/");
  await page.waitForSelector("#conn.on", { timeout: WAIT });
  await page.waitForFunction(() => Number(document.querySelector("#map").dataset.draws || 0) > 3);
  return { page, context, foreign, errors };
}

const uavX = (page) => page.$eval("#map", (c) => Number(c.dataset.uavX));

async function api(path, body) {
  const res = await fetch(base + path, body === undefined ? {} : { method: "POST", body: JSON.stringify(body) });
  return res.json();
}

/// Waits until `done(state)` holds or the server's world has flown `simSeconds`
/// more of its simulated time (however slowly it runs on a busy machine).
async function untilSim(done, simSeconds) {
  const t0 = (await api("/api/v1/state")).time_s;
  for (;;) {
    const s = await api("/api/v1/state");
    if (await done(s)) return true;
    if (s.time_s - t0 > simSeconds) return false;
    await new Promise((r) => setTimeout(r, 50));
  }
}

/// Waits until the vehicle is idle on the ground again (a previous test may
/// have left it hovering after its emergency stop).
async function landed() {
  // A landing from 1.5 m takes a few simulated seconds, but among people the
  // landing guard may wait up to 30 s for a clear place first (the corridor's
  // walker crossing it) and then fail, hovering: asked again, at most three
  // times, each waited in the world's time.
  for (let attempt = 0; attempt < 3; ++attempt) {
    const s = await api("/api/v1/state");
    if (s.mode === "landed") return;
    if (s.mode === "hovering") {
      await api("/api/v1/missions", { script: { version: 1, steps: [{ skill: "land" }] } });
      await untilSim((st) => st.mode !== "hovering", 2);  // the landing under way
    }
    if (await untilSim((st) => st.mode === "landed" || st.mode === "hovering", 45) &&
        (await api("/api/v1/state")).mode === "landed") return;
  }
  const now = await api("/api/v1/state");
  throw new Error(`the vehicle did not land: ${JSON.stringify(now).slice(0, 600)}`);
}

test("chat: the request streams feedback, the UAV moves on the map, STOP stops it", async () => {
  await landed();
  const { page, context, foreign, errors } = await openPage({ width: 1280, height: 800 });
  const x0 = await uavX(page);
  await page.fill("#text", "take off and fly to the end of the corridor");
  await page.press("#text", "Enter");
  // The conversation: the user's words, the reply, then the mission's feedback.
  await page.waitForSelector("#log li.ev-user >> text=take off and fly to the end of the corridor");
  await page.waitForSelector("#log li.ev-reply >> text=Taking off");
  await page.waitForSelector("#log li.ev-step_finished >> text=Airborne", { timeout: WAIT });
  await page.waitForSelector("#log li.ev-step_started >> text=Flying to the end of corridor");
  assert.match(await page.textContent("#mission-text"), /Mission m-\d+: step 2 of 2 \(goto\)/);
  // The simulated battery and the failsafes (none raised) from /api/v1/state.
  await page.waitForFunction(() => /^\d+ %$/.test(document.querySelector("#battery").textContent));
  assert.equal(await page.textContent("#failsafes"), "none");
  // The marker moves along the corridor.
  await page.waitForFunction((x) => Number(document.querySelector("#map").dataset.uavX) > x + 3, x0, { timeout: WAIT });
  // Flying, the map draws the committed way out (along the plan, then braking).
  await page.waitForFunction(() => Number(document.querySelector("#map").dataset.wayOut) > 2, null, { timeout: WAIT });
  await page.screenshot({ path: join(artifacts, "desktop-flying.png") });
  // Emergency stop: the mission ends, the vehicle stays where it is (unless a
  // person comes: hovering, it gets out of their way and says so).
  const evasions = () => page.$$eval("#log li.ev-evading", (l) => l.length);
  const evadedBefore = await evasions();
  await page.click("#estop");
  await page.waitForSelector("#log li.ev-estop >> text=Emergency stop");
  await page.waitForSelector('#mission-text[data-status="stopped"]');
  const missions = await api("/api/v1/missions");
  assert.equal(missions.missions[0].status, "stopped");
  // Braked to a hover within a few simulated seconds, then still for one more.
  assert.ok(await untilSim((s) => s.speed_mps < 0.05, 5), "the UAV did not brake after STOP");
  const xStop = (await api("/api/v1/state")).position_m.x;
  await untilSim(() => false, 1.0);
  const later = await api("/api/v1/state");
  const xLater = later.position_m.x;
  if (Math.abs(xLater - xStop) >= 0.3) {
    const said = await page.$$eval("#log li", (l) => l.slice(-8).map((e) => `${e.className}: ${e.textContent}`));
    assert.ok(await evasions() > evadedBefore,
              `the UAV kept moving after STOP (x ${xStop.toFixed(2)} -> ${xLater.toFixed(2)}) ` +
              `without a person to get out of the way of:\n${said.join("\n")}\n` +
              JSON.stringify(later).slice(0, 800));
  }
  await page.screenshot({ path: join(artifacts, "desktop-stopped.png") });
  assert.deepEqual(foreign, [], "the page fetched something from elsewhere");
  assert.deepEqual(errors, []);
  await context.close();
});

test("text from the user or the LLM is shown as text, never run as HTML", async () => {
  const { page, context, errors } = await openPage({ width: 1280, height: 800 });
  const attacks = [`<img src=x onerror="window.__pwned=1">`, `<script>window.__pwned=2</script><b>bold</b>`];
  for (const a of attacks) {
    await page.fill("#text", a);
    await page.press("#text", "Enter");
    await page.waitForFunction((want) => [...document.querySelectorAll("#log li.ev-user")]
      .some((e) => e.textContent.includes(want)), a, { timeout: WAIT });
  }
  // (The page replays the stream from its start, so wait for these very texts.)
  await page.waitForFunction((want) => {
    const shown = [...document.querySelectorAll("#log li.ev-user")].map((e) => e.textContent);
    return want.every((a) => shown.some((t) => t.includes(a)));
  }, attacks, { timeout: WAIT });
  const users = await page.$$eval("#log li.ev-user", (els) => els.map((e) => e.textContent));
  for (const a of attacks) assert.ok(users.some((t) => t.includes(a)), `not shown as text: ${a}`);
  assert.equal(await page.$$eval("#log img, #log script, #log b", (els) => els.length), 0);
  assert.equal(await page.evaluate(() => window.__pwned), undefined);
  await page.screenshot({ path: join(artifacts, "desktop-injection.png") });
  assert.deepEqual(errors, []);
  await context.close();
});

test("phone width: nothing scrolls sideways, STOP is in view, the map draws", async () => {
  await landed();
  const { page, context, errors } = await openPage({ width: 390, height: 844 },
                                                   { isMobile: true, hasTouch: true, deviceScaleFactor: 2 });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 0, `the page is ${overflow} px wider than the phone`);
  const stop = await page.$("#estop");
  const box = await stop.boundingBox();
  assert.ok(box && box.y >= 0 && box.x + box.width <= 390, "STOP is not on screen");
  await page.fill("#text", "take off to one metre");
  await page.tap("#send");
  await page.waitForSelector("#log li.ev-step_finished >> text=Airborne", { timeout: WAIT });
  await page.screenshot({ path: join(artifacts, "phone.png") });
  // STOP stays on screen when the page is scrolled to the chat.
  await page.evaluate(() => window.scrollTo(0, document.body.scrollHeight));
  const after = await (await page.$("#estop")).boundingBox();
  assert.ok(after.y >= 0 && after.y < 844, "STOP scrolled away");
  await page.screenshot({ path: join(artifacts, "phone-chat.png") });
  assert.deepEqual(errors, []);
  await context.close();
});

test("replay: a log from `safeflight fly --record` opens and scrubs", async () => {
  const log = join(artifacts, "corridor-flight.jsonl");
  execFileSync(bin, ["fly", "--scenario", join(root, "scenarios/corridor.json"), "--record", log], { stdio: "ignore" });
  const { page, context, errors } = await openPage({ width: 1280, height: 800 });
  await page.click('.tabs button[data-tab="replay"]');
  await page.setInputFiles("#replay-file", log);
  await page.waitForSelector("#scrub:not([disabled])");
  const frames = Number(await page.$eval("#scrub", (s) => s.max)) + 1;
  assert.ok(frames > 100, `only ${frames} frames`);
  const at = async (i) => {
    await page.$eval("#scrub", (s, v) => { s.value = String(v); s.dispatchEvent(new Event("input")); }, i);
    return uavX(page);
  };
  const start = await at(0), middle = await at(Math.floor(frames / 2)), end = await at(frames - 1);
  assert.ok(start < middle && middle < end, `the UAV does not move along the log: ${start} ${middle} ${end}`);
  await at(Math.floor(frames * 0.45));
  assert.match(await page.textContent("#replay-time"), /\d+\.\d\d s \/ \d+\.\d\d s/);
  await page.screenshot({ path: join(artifacts, "replay.png") });
  // A flight around a long wall: its log carries the route (around the wall's
  // end), and the page draws it without errors.
  const wallLog = join(artifacts, "long-wall-flight.jsonl");
  execFileSync(bin, ["fly", "--scenario", join(root, "scenarios/long_wall.json"), "--record", wallLog], { stdio: "ignore" });
  const routed = readFileSync(wallLog, "utf8").trim().split("\n").slice(1).map((l) => JSON.parse(l))
    .filter((f) => (f.route || []).some((q) => Math.abs(q[1]) > 3));
  assert.ok(routed.length > 30, `only ${routed.length} frames route around the wall's end`);
  assert.ok(routed.every((f) => f.mode !== "flying" || (f.way_out || []).length > 1), "a flying frame without its way out");
  await page.setInputFiles("#replay-file", wallLog);
  await page.waitForSelector("#scrub:not([disabled])");
  const wallFrames = Number(await page.$eval("#scrub", (s) => s.max)) + 1;
  await page.$eval("#scrub", (s, v) => { s.value = String(v); s.dispatchEvent(new Event("input")); }, Math.floor(wallFrames / 3));
  await page.screenshot({ path: join(artifacts, "replay-route.png") });
  // A file that is not a flight log says so.
  await page.setInputFiles("#replay-file", { name: "x.jsonl", mimeType: "text/plain", buffer: Buffer.from("{\"a\": 1}\n") });
  await page.waitForSelector("#replay-time >> text=not a safeflight flight log");
  assert.deepEqual(errors, []);
  await context.close();
});

test("microphone: speech recorded in the browser is transcribed, shown, then flown", async () => {
  await landed();
  // Chromium's fake microphone plays this file: "take off to one point five
  // meters", then silence (espeak-ng, as the server's own voice tests).
  const speech = join(artifacts, "speech-takeoff.wav");
  execFileSync("espeak-ng", ["-v", "en-us+klatt", "-s", "150", "-m", "-w", speech,
                             'take off to one point five meters <break time="4s"/>']);
  const micBrowser = await chromium.launch({
    executablePath: browserPath, headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
           `--use-file-for-fake-audio-capture=${speech}`],
  });
  try {
    const context = await micBrowser.newContext({ viewport: { width: 1280, height: 800 } });
    await context.grantPermissions(["microphone"], { origin: base });
    const page = await context.newPage();
    const errors = [];
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(base + "/");
    await page.waitForSelector("#conn.on");
    await page.waitForSelector("#mic:not([hidden])");
    await page.click("#mic");
    await page.waitForSelector("#mic.on");
    await page.waitForTimeout(3500);
    await page.click("#mic");
    // The transcript first, marked as heard, then the reply and the flight.
    const heard = await page.waitForSelector("#log li.ev-voice", { timeout: WAIT });
    // "meters" and "metres" sound the same: the recognizer may spell either. On a
    // busy machine the fake microphone's first syllables can come out clipped
    // ("taken off" was heard once under two suites at once): what is checked
    // word for word is the voice tests' job (tests/server/voice_test.cpp); here,
    // that the page shows what was heard and that what is flown is what was said.
    assert.match(await heard.textContent(), /off to one point five met(er|re)s/);
    await page.waitForSelector("#log li.ev-reply >> text=Taking off to 1.5 m");
    await page.screenshot({ path: join(artifacts, "desktop-voice.png") });
    assert.deepEqual(errors, []);
    await context.close();
  } finally {
    await micBrowser.close();
  }
});

test("confirmation: a motion heard unsurely shows Yes and No; Yes flies it", async () => {
  // A whisper service that hears "take off" but is unsure (verbose_json: a
  // segment with a low mean log probability), and a server that uses it.
  const { createServer } = await import("node:http");
  const mock = createServer((req, res) => {
    req.resume();
    req.on("end", () => {
      res.setHeader("Content-Type", "application/json");
      res.end(JSON.stringify({ text: "take off",
                               segments: [{ text: "take off", avg_logprob: -1.5, no_speech_prob: 0.01 }] }));
    });
  });
  await new Promise((ok) => mock.listen(0, "127.0.0.1", ok));
  const log = [];
  const unsure = spawn(bin, ["serve", "--port", "0", "--sim-speed", "2",
                             "--scenario", join(root, "scenarios/corridor.json")],
                       { stdio: ["ignore", "ignore", "pipe"],
                         env: { ...process.env, SAFEFLIGHT_TRANSCRIBER: "whisper",
                                SAFEFLIGHT_WHISPER_URL: `http://127.0.0.1:${mock.address().port}/v1` } });
  try {
    const url = await new Promise((ok, fail) => {
      const timer = setTimeout(() => fail(new Error("no server:\n" + log.join(""))), 15000);
      unsure.stderr.on("data", (d) => {
        log.push(String(d));
        const m = String(d).match(/on (http:\/\/127\.0\.0\.1:\d+)/);
        if (m) { clearTimeout(timer); ok(m[1]); }
      });
    });
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await context.newPage();
    const errors = [];
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(url + "/");
    await page.waitForSelector("#conn.on");
    // Any WAV will do: the mock hears "take off" in it.
    const wav = readFileSync(join(artifacts, "speech-takeoff.wav"));
    const said = await (await fetch(url + "/api/v1/voice", { method: "POST", body: wav,
                                                             headers: { "Content-Type": "audio/wav" } })).json();
    assert.ok(said.confirmation, JSON.stringify(said));
    assert.equal(said.mission, undefined);
    const ask = await page.waitForSelector("#log li.ev-confirm", { timeout: WAIT });
    assert.match(await ask.textContent(), /I heard "take off".*Shall I\?/);
    await page.screenshot({ path: join(artifacts, "desktop-confirm.png") });
    const state = async () => (await fetch(url + "/api/v1/state")).json();
    assert.equal((await state()).mode, "landed");
    await page.click("#log li.ev-confirm button >> text=Yes");
    await page.waitForSelector("#log li.ev-confirmation_answered", { timeout: WAIT });
    await page.waitForSelector("#log li >> text=Taking off", { timeout: WAIT });
    assert.ok(await page.$eval("#log li.ev-confirm button", (b) => b.disabled));
    assert.deepEqual(errors, []);
    await context.close();
  } finally {
    unsure.kill("SIGTERM");
    mock.close();
  }
});
