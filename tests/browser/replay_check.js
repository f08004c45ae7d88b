// Injected after the replay's own script by tests/tests/trace.rs, which also sets
// `window.chainsimExpect` from the trace file it read in Rust:
//   { tick, robots: [{id, x, y, state, failed, removed}], stale: [[x, y], ...], play }
// It steps the player to that tick and checks, by reading canvas pixels, that every robot is
// drawn at its recorded pose in its state's colour, and that no robot is drawn at `stale`
// points (where robots were at another tick and none is now). The verdict goes into
// <pre id="chainsim-result"> as JSON, which the test reads from Chromium's --dump-dom. With
// `play` set it then plays for a second and reports the tick reached in
// <pre id="chainsim-played">.
(function () {
  const out = { ok: false, checked: 0, stale_checked: 0, errors: [] };
  const fail = (m) => { if (out.errors.length < 20) out.errors.push(m); };
  try {
    const exp = window.chainsimExpect;
    const cs = window.chainsim;
    if (!cs) throw new Error("window.chainsim hook missing");
    const shown = cs.seek(exp.tick);
    if (shown !== exp.tick) fail("seek(" + exp.tick + ") showed tick " + shown);
    const drawn = cs.robotsAt(exp.tick);
    if (drawn.length !== exp.robots.length) {
      fail("robotsAt gives " + drawn.length + " robots, the trace " + exp.robots.length);
    }
    const ctx = cs.canvas.getContext("2d");
    const pixel = (x, y) => {
      const [px, py] = cs.canvasPoint(x, y);
      return Array.from(ctx.getImageData(Math.floor(px), Math.floor(py), 1, 1).data);
    };
    const rgb = (hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
    const near = (a, b) => a.every((v, i) => Math.abs(v - b[i]) <= 3);
    const fills = cs.meta.states.map((s) => rgb(s.colour)).concat([rgb(cs.meta.failed_colour)]);
    for (const e of exp.robots) {
      const d = drawn[e.id - 1];
      if (!d || d.id !== e.id) { fail("robot " + e.id + " missing"); continue; }
      if (Math.abs(d.x - e.x) > 1e-4 || Math.abs(d.y - e.y) > 1e-4) {
        fail("robot " + e.id + " at (" + d.x + ", " + d.y + "), trace (" + e.x + ", " + e.y + ")");
      }
      if (d.state !== e.state || d.failed !== e.failed || d.removed !== e.removed) {
        fail("robot " + e.id + " status differs");
      }
      if (e.removed) continue;
      const want = rgb(cs.colourOf(e));
      const got = pixel(e.x, e.y);
      if (!near(got.slice(0, 3), want)) {
        fail("robot " + e.id + ": pixel " + got + " at its pose, want " + want);
      }
      out.checked++;
    }
    for (const [x, y] of exp.stale) {
      const got = pixel(x, y).slice(0, 3);
      if (fills.some((f) => near(got, f))) fail("a robot colour " + got + " at stale point " + x + "," + y);
      out.stale_checked++;
    }
    out.ok = out.errors.length === 0 && out.checked > 0;
  } catch (err) {
    fail(String(err && err.stack || err));
  }
  const pre = document.createElement("pre");
  pre.id = "chainsim-result";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
  // Then press play: one (virtual) second at 10x real time should move the player about
  // 100 ticks on from the seek.
  if (window.chainsimExpect.play) {
    const cs = window.chainsim;
    cs.setSpeed(10);
    cs.play();
    setTimeout(() => {
      const played = document.createElement("pre");
      played.id = "chainsim-played";
      played.textContent = JSON.stringify({ tick: cs.currentTick(), playing: cs.isPlaying() });
      cs.pause();
      document.body.appendChild(played);
    }, 1000);
  }
})();
