// Headless-Chromium test of a handpose view.html (run by .ci/view-browser).
//
//   node view.test.mjs VIEW_HTML MARKERS_CSV SHOT_DIR [REPORT_JSON]
//
// Loads the page, reads its state through window.handposeView and checks it against
// markers.csv (read here independently: frames, and the predicted markers of every frame),
// moves the slider with the mouse and the keyboard, clicks an event on the timeline, plays,
// times the drawing of a frame, and takes screenshots at two frames that must differ and
// not be blank. With REPORT_JSON (the run's report.json): the page's events of the kinds
// report.json holds (reidentified, rejected, jumped, suspect) are report.json's, and one of
// the tracker's one-frame events (rejected or jumped) is clicked on its own timeline row. Exit status 0 when every check passed; one line per failed check otherwise.
import { chromium } from 'playwright-core';
import { readFileSync, mkdirSync } from 'node:fs';
import { resolve, join, basename } from 'node:path';
import { pathToFileURL } from 'node:url';
import { tmpdir } from 'node:os';
import { mkdtempSync, rmSync } from 'node:fs';

const [htmlPath, markersCsv, shotDir, reportJson] = process.argv.slice(2);
if (!htmlPath || !markersCsv || !shotDir) {
  console.error('usage: node view.test.mjs VIEW_HTML MARKERS_CSV SHOT_DIR [REPORT_JSON]');
  process.exit(2);
}
mkdirSync(shotDir, { recursive: true });
const tag = basename(htmlPath, '.html');

// markers.csv: frame,time_s,marker,x_mm,y_mm,z_mm,status (marker names have no commas here).
const lines = readFileSync(markersCsv, 'utf8').trim().split('\n');
if (lines[0] !== 'frame,time_s,marker,x_mm,y_mm,z_mm,status') throw new Error(`${markersCsv}: unexpected header ${lines[0]}`);
const predicted = [];
for (const line of lines.slice(1)) {
  const cells = line.split(',');
  const k = Number(cells[0]);
  while (predicted.length <= k) predicted.push(0);
  if (cells[cells.length - 1] === 'predicted') predicted[k]++;
}
const frames = predicted.length;

let failed = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${tag}: ${what}`);
  if (!ok) failed++;
}

const profile = mkdtempSync(join(tmpdir(), 'handpose-view-chromium-'));
// A fresh profile (--user-data-dir) per run.
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync'],
  viewport: { width: 1400, height: 860 },
  deviceScaleFactor: 1,
});
try {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  // The page must need no network: every request but the file itself is refused.
  const requests = [];
  await page.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file:')) return route.continue();
    requests.push(url);
    return route.abort();
  });
  const t0 = Date.now();
  await page.goto(pathToFileURL(resolve(htmlPath)).href);
  await page.waitForFunction(() => window.handposeView && window.handposeView.ready, null, { timeout: 30000 });
  const loadMs = Date.now() - t0;
  const api = (f, arg) => page.evaluate(f, arg);

  const n = await api(() => window.handposeView.frameCount);
  check(n === frames, `frames loaded ${n} = markers.csv's ${frames} (page ready in ${loadMs} ms)`);

  const counts = await api(() => Array.from({ length: window.handposeView.frameCount }, (_, k) => window.handposeView.counts(k).predicted));
  const bad = counts.findIndex((c, k) => c !== predicted[k]);
  const kPred = predicted.indexOf(Math.max(...predicted));
  check(bad < 0, bad < 0
    ? `predicted markers of every frame = markers.csv's (most: ${predicted[kPred]} at frame ${kPred}, ${predicted.reduce((a, b) => a + b, 0)} in all)`
    : `frame ${bad}: page says ${counts[bad]} predicted, markers.csv ${predicted[bad]}`);

  // The slider, with the mouse: a click at 25 % of its width.
  const box = await page.locator('#slider').boundingBox();
  await page.mouse.click(box.x + 0.25 * box.width, box.y + box.height / 2);
  const k1 = await api(() => window.handposeView.getFrame());
  const want = 0.25 * (n - 1);
  check(Math.abs(k1 - want) <= 0.03 * n, `slider clicked at 25 %: current frame ${k1} (expected about ${want.toFixed(0)})`);
  const label = await page.locator('#framelabel').textContent();
  check(label.includes(`frame ${k1} `), `frame label shows it: "${label}"`);
  await page.keyboard.press('ArrowRight');
  const k2 = await api(() => window.handposeView.getFrame());
  check(k2 === Math.min(k1 + 1, n - 1), `→ on the slider: frame ${k1} → ${k2}`);

  // An event on the timeline, clicked.
  const ev = await api(() => {
    const v = window.handposeView;
    const i = v.events.findIndex((e) => e.kind === 'reappeared' && e.frame > 10);
    return i < 0 ? null : { i, frame: v.events[i].frame, at: v.timelinePoint(i) };
  });
  if (ev) {
    await page.mouse.click(ev.at.x, ev.at.y);
    const k3 = await api(() => window.handposeView.getFrame());
    check(k3 === ev.frame, `clicked the reappearance at frame ${ev.frame} on the timeline: current frame ${k3}`);
  } else {
    check(false, 'the recording has a reappearance to click');
  }

  // The timeline's event rows: every kind, each with what it means in the legend's tooltip.
  const KINDS = ['disappeared', 'reappeared', 'reidentified', 'rejected', 'jumped', 'suspect'];
  const kinds = await api(() => window.handposeView.eventKinds);
  check(JSON.stringify(kinds) === JSON.stringify(KINDS), `timeline rows ${kinds.join(', ')}`);
  for (const k of KINDS) {
    const meaning = await api((kind) => window.handposeView.eventMeaning(kind), k);
    const title = await page.locator(`#timelinelegend .ev[data-kind="${k}"]`).getAttribute('title');
    check(Boolean(meaning) && title === `${k}: ${meaning}`, `legend of ${k} says what it means: "${title}"`);
  }
  if (reportJson) {
    // The tracker's events in the page are report.json's, one for one.
    const report = JSON.parse(readFileSync(reportJson, 'utf8'));
    const key = (e) => `${e.frame}/${e.end ?? ''}/${e.kind}/${e.marker ?? ''}`;
    const fromReport = (report.events || []).filter((e) => KINDS.includes(e.kind) && e.kind !== 'disappeared' && e.kind !== 'reappeared').map(key).sort();
    const inPage = (await api(() => window.handposeView.events)).filter((e) => e.kind !== 'disappeared' && e.kind !== 'reappeared').map(key).sort();
    const byKind = (l) => KINDS.map((k) => `${k} ${l.filter((x) => x.split('/')[2] === k).length}`).filter((t) => !t.endsWith(' 0')).join(', ');
    check(JSON.stringify(fromReport) === JSON.stringify(inPage),
      `the page's tracker events are report.json's (${byKind(fromReport) || 'none'}; page: ${byKind(inPage) || 'none'})`);
    // A one-frame event of the tracker, clicked on its row: the frame and the line under the timeline.
    const one = await api(() => {
      const v = window.handposeView;
      // (The first of its kind at its frame: a click at its frame selects it.)
      const i = v.events.findIndex((e) => e.kind === 'jumped' || e.kind === 'rejected');
      return i < 0 ? null : { i, frame: v.events[i].frame, kind: v.events[i].kind, marker: v.events[i].marker, at: v.timelinePoint(i) };
    });
    if (one) {
      await page.mouse.click(one.at.x, one.at.y);
      const k = await api(() => window.handposeView.getFrame());
      const info = await api(() => window.handposeView.eventInfo());
      const meaning = await api((kind) => window.handposeView.eventMeaning(kind), one.kind);
      check(k === one.frame && info.startsWith(`frame ${one.frame}: ${one.kind}`) && info.includes(meaning),
        `clicked the ${one.kind} event of ${one.marker} at frame ${one.frame}: frame ${k}, "${info}"`);
    } else {
      console.log(`note ${tag}: report.json has no rejected or jumped event to click`);
    }
  }

  // Up axis button.
  const up0 = await api(() => window.handposeView.getUp());
  await page.click('#up');
  const up1 = await api(() => window.handposeView.getUp());
  check(up0 === 'z' && up1 !== up0, `up axis from the data ${up0}, button changes it to ${up1}`);
  await page.click('#up'); await page.click('#up');
  check((await api(() => window.handposeView.getUp())) === up0, 'three clicks come back to it');

  // Playback advances, and drawing a frame is fast.
  await api(() => { window.handposeView.setFrame(0); window.handposeView.play(); });
  await page.waitForTimeout(600);
  const k4 = await api(() => { window.handposeView.pause(); return window.handposeView.getFrame(); });
  check(k4 > 5, `played 0.6 s: frame 0 → ${k4}`);
  await page.click('#play');
  const playing = await api(() => window.handposeView.isPlaying());
  await page.keyboard.press(' ');
  const paused = !(await api(() => window.handposeView.isPlaying()));
  check(playing && paused, `play button plays (${playing}), space then pauses (${paused})`);
  await page.locator('#dofs tr', { hasText: 'ip_flex' }).first().click();
  const plotTitle = await page.locator('#plottitle').textContent();
  check(plotTitle.startsWith('thumb_ip_flex over time'), `clicking the thumb ip_flex row plots it: "${plotTitle}"`);
  const ms = await api(() => {
    const v = window.handposeView, steps = Math.min(300, v.frameCount);
    const t = performance.now();
    for (let k = 0; k < steps; k++) v.setFrame(k);
    return (performance.now() - t) / steps;
  });
  check(ms < 16, `drawing one frame takes ${ms.toFixed(2)} ms (< 16 ms for 60 frames/s)`);

  // Screenshots at two frames: a frame with predicted markers and frame 0.
  async function shot(k, name) {
    await api((f) => window.handposeView.setFrame(f), k);
    await page.waitForTimeout(50);
    const file = join(shotDir, `${tag}-${name}.png`);
    const png = await page.screenshot({ path: file });
    const stats = await api(() => {
      const c = document.getElementById('scene');
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let bright = 0;
      const colours = new Set();
      for (let i = 0; i < d.length; i += 4) {
        if (0.3 * d[i] + 0.59 * d[i + 1] + 0.11 * d[i + 2] > 110) bright++;
        if (i % 64 === 0) colours.add((d[i] >> 3) << 10 | (d[i + 1] >> 3) << 5 | (d[i + 2] >> 3));
      }
      return { bright: bright / (d.length / 4), colours: colours.size, pixels: Array.from(d.filter((_, i) => i % 16 === 0)) };
    });
    return { file, png, ...stats };
  }
  const a = await shot(kPred, `frame${kPred}`);
  const b = await shot(0, 'frame0');
  for (const s of [a, b]) check(s.bright > 0.002 && s.colours > 40, `${basename(s.file)} not blank: ${(100 * s.bright).toFixed(2)} % bright pixels, ${s.colours} colours`);
  let differ = 0;
  for (let i = 0; i < a.pixels.length; i++) if (Math.abs(a.pixels[i] - b.pixels[i]) > 24) differ++;
  check(!a.png.equals(b.png) && differ / a.pixels.length > 0.001,
    `screenshots of frames ${kPred} and 0 differ (${(100 * differ / a.pixels.length).toFixed(2)} % of the scene's samples)`);
  const unobserved = await page.locator('#unobserved li.pred').count();
  await api((f) => window.handposeView.setFrame(f), kPred);
  const listed = await page.locator('#unobserved li.pred').count();
  check(listed === predicted[kPred], `frame ${kPred}: ${listed} predicted markers listed in the panel (frame 0: ${unobserved})`);

  check(errors.length === 0, `no script errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
  check(requests.length === 0, `no network requests${requests.length ? ': ' + requests.join(' ') : ''}`);
} finally {
  await browser.close();
  rmSync(profile, { recursive: true, force: true });
}
console.log(failed ? `${tag}: ${failed} check(s) failed` : `${tag}: every check passed`);
process.exit(failed ? 1 : 0);
