//! The trace player: one self-contained HTML file (no network, no external script) that
//! animates the stick figures of every experiment of a study in the side and front views and a
//! close-up of the feet, with a time slider, play/pause, 0.25x to 2x speed and the contact
//! forces. The figures are computed here by [`StickFigure`] (the rbd kinematics); the page only
//! projects and draws them, so the player and the snapshot strips show the same geometry.
//!
//! `player.html#track=<name>&t=<seconds>` opens a track at a time: the page sets its slider
//! and fires the slider's own `input` event, so a link (or a test) moves the figure the way a
//! reader's hand does.

use super::stick_figure::StickFigure;
use serde_json::json;

/// One experiment's animation.
pub struct Track {
    pub name: String,
    pub title: String,
    /// When and why the run failed (its first broken rule), if it did.
    pub failure: Option<(f64, String)>,
    /// `(t, figure)` at the trace rate.
    pub frames: Vec<(f64, StickFigure)>,
}

/// Metres to 0.1 mm: enough for a millimetre lift, and a third of the file size of full
/// precision.
fn r4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

fn frame_json(t: f64, f: &StickFigure) -> serde_json::Value {
    let v3 = |out: &mut Vec<f64>, v: &nalgebra::Vector3<f64>| out.extend(v.iter().map(|x| r4(*x)));
    let mut joints = Vec::new();
    for j in &f.points {
        v3(&mut joints, j);
    }
    let mut soles = Vec::new();
    for s in &f.soles {
        for c in s {
            v3(&mut soles, c);
        }
    }
    let mut com = Vec::new();
    v3(&mut com, &f.com);
    let mut contacts = Vec::new();
    for c in &f.contacts {
        v3(&mut contacts, &c.at);
        contacts.extend(c.force.iter().map(|x| (x * 10.0).round() / 10.0));
    }
    json!({"t": r4(t), "J": joints, "S": soles, "C": com, "P": contacts})
}

/// The page. `metres_per_newton` scales the force arrows (the strips use the same);
/// `lift_height` (m), the lift rule's threshold, is drawn in the feet views.
pub fn player_html(
    title: &str,
    tracks: &[Track],
    metres_per_newton: f64,
    lift_height: Option<f64>,
) -> String {
    let data = json!({
        "title": title,
        "mpn": metres_per_newton,
        "lift_height": lift_height,
        "tracks": tracks.iter().map(|tr| json!({
            "name": tr.name,
            "title": tr.title,
            "failure_t": tr.failure.as_ref().map(|f| f.0),
            "failure": tr.failure.as_ref().map(|f| f.1.clone()),
            // The segments and joint count are the model's: the same for every frame.
            "links": tr.frames.first().map(|f| f.1.links.clone()).unwrap_or_default(),
            "joints": tr.frames.first().map_or(0, |f| f.1.joints),
            "frames": tr.frames.iter().map(|(t, f)| frame_json(*t, f)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    // `</` inside a script would end it early; JSON never needs it.
    let data = data.to_string().replace("</", "<\\/");
    PAGE.replace("__TITLE__", &html_escape(title))
        .replace("__DATA__", &data)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

const PAGE: &str = r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>__TITLE__ - trace player</title>
<style>
body { font-family: sans-serif; margin: 12px; color: #222; }
#controls { display: flex; gap: 10px; align-items: center; flex-wrap: wrap; margin: 8px 0; }
#slider { width: 420px; }
#views { display: flex; gap: 8px; flex-wrap: wrap; }
.view { border: 1px solid #ccc; }
.view.failed { border: 3px solid #d62728; }
.caption { font-size: 12px; color: #444; }
#status { font-weight: bold; }
#status.failed { color: #d62728; }
</style></head>
<body>
<h2>__TITLE__: trace player</h2>
<div class="caption">Stick figures from the traces' configurations: links between joint origins,
soles green, CoM orange with its ground projection, contact forces purple (<span id="mpn"></span>
mm of arrow per N), contact points in the air as red rings. Equal axes, one scale per
experiment; the views turn red from the failure on.<span id="lift"></span></div>
<div id="controls">
<label>experiment <select id="track"></select></label>
<button id="play" type="button">play</button>
<input id="slider" type="range" min="0" max="0" value="0" step="1">
<label>speed <select id="speed">
<option value="0.25">0.25x</option><option value="0.5">0.5x</option>
<option value="1" selected>1x</option><option value="1.5">1.5x</option>
<option value="2">2x</option></select></label>
<label><input id="forces" type="checkbox" checked> contact forces</label>
<span id="time"></span>
</div>
<div id="status"></div>
<div id="views">
<div><div class="caption">side (x-z)</div><svg id="side" class="view" width="420" height="460"></svg></div>
<div><div class="caption">front (y-z)</div><svg id="front" class="view" width="300" height="460"></svg></div>
<div><div class="caption">feet, side (x4)</div><svg id="feet_side" class="view" width="420" height="150"></svg>
<div class="caption">feet, front (x4)</div><svg id="feet_front" class="view" width="420" height="150"></svg></div>
</div>
<script>
"use strict";
const DATA = __DATA__;
const el = (id) => document.getElementById(id);
const trackSel = el("track"), slider = el("slider"), playBtn = el("play"),
  speedSel = el("speed"), forcesBox = el("forces");
let track = null, frame = 0, playing = false, lastStamp = null, clock = 0;
let box = null;
const VIEWS = ["side", "front", "feet_side", "feet_front"];
const FEET_ZOOM = 4;
el("mpn").textContent = (DATA.mpn * 1000).toPrecision(3);
el("lift").textContent = DATA.lift_height === null ? "" :
  ` The feet views are ${FEET_ZOOM} times larger; their red dashed line is the lift rule's ${(DATA.lift_height * 1000).toPrecision(2)} mm.`;

DATA.tracks.forEach((t, i) => {
  const o = document.createElement("option");
  o.value = String(i); o.textContent = t.name + (t.failure ? " (fails)" : "");
  trackSel.appendChild(o);
});

// One scale for the track over every frame, the figure centred in its view: a fixed frame
// while it plays. The feet views are FEET_ZOOM times larger, the ground near their bottom.
function bounds(tr) {
  const lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
  const feetLo = [1e9, 1e9], feetHi = [-1e9, -1e9];
  for (const f of tr.frames) {
    for (const arr of [f.J, f.S]) {
      for (let k = 0; k < arr.length; k += 3) {
        for (let a = 0; a < 3; a++) {
          lo[a] = Math.min(lo[a], arr[k + a]); hi[a] = Math.max(hi[a], arr[k + a]);
        }
      }
    }
    for (let k = 0; k < f.S.length; k += 3) {
      for (let a = 0; a < 2; a++) {
        feetLo[a] = Math.min(feetLo[a], f.S[k + a]); feetHi[a] = Math.max(feetHi[a], f.S[k + a]);
      }
    }
  }
  const pad = 0.1, W = { side: 420, front: 300 }, H = 460;
  const top = hi[2] + pad, bottom = Math.min(0, lo[2]) - pad;
  const scale = Math.min(W.side / (hi[0] - lo[0] + 2 * pad), W.front / (hi[1] - lo[1] + 2 * pad),
    H / (top - bottom));
  const centred = (a, w, s) => (lo[a] + hi[a]) / 2 - w / (2 * s);
  const feet = (a) => (feetLo[a] + feetHi[a]) / 2 - 420 / (2 * scale * FEET_ZOOM);
  // The feet views show 10 cm above the ground: a lifted edge and the ankles over it.
  const feetTop = 0.1;
  return {
    scale,
    side: { u0: centred(0, W.side, scale), v1: top, axes: [0, 2] },
    front: { u0: centred(1, W.front, scale), v1: top, axes: [1, 2] },
    feet_side: { u0: feet(0), v1: feetTop, axes: [0, 2], zoom: FEET_ZOOM },
    feet_front: { u0: feet(1), v1: feetTop, axes: [1, 2], zoom: FEET_ZOOM },
  };
}

function draw(id, view, f) {
  const s = box.scale * (view.zoom || 1), a = view.axes;
  const X = (p) => ((p[a[0]] - view.u0) * s).toFixed(1);
  const Y = (p) => ((view.v1 - p[a[1]]) * s).toFixed(1);
  const pt = (arr, k) => [arr[k], arr[k + 1], arr[k + 2]];
  let out = `<line x1="0" x2="2000" y1="${Y([0, 0, 0])}" y2="${Y([0, 0, 0])}" stroke="#777" stroke-width="1.5"/>`;
  if (view.zoom && DATA.lift_height !== null) {
    const y = Y([0, 0, DATA.lift_height]);
    out += `<line x1="0" x2="2000" y1="${y}" y2="${y}" stroke="#d62728" stroke-dasharray="2 2"/>`;
  }
  for (let k = 0; k < f.S.length; k += 12) {
    const pts = [0, 3, 6, 9].map((o) => X(pt(f.S, k + o)) + "," + Y(pt(f.S, k + o))).join(" ");
    out += `<polygon points="${pts}" fill="#2a7f2a" fill-opacity="0.25" stroke="#2a7f2a" stroke-width="2"/>`;
  }
  for (const [i, j] of track.links) {
    const p = pt(f.J, 3 * i), q = pt(f.J, 3 * j);
    out += `<line x1="${X(p)}" y1="${Y(p)}" x2="${X(q)}" y2="${Y(q)}" stroke="#1f3b73" stroke-width="2.5" stroke-linecap="round"/>`;
  }
  for (let k = 0; k < 3 * track.joints; k += 3) {
    const p = pt(f.J, k);
    out += `<circle cx="${X(p)}" cy="${Y(p)}" r="2.5" fill="#1f3b73"/>`;
  }
  const c = f.C, g = [c[0], c[1], 0];
  out += `<line x1="${X(c)}" y1="${Y(c)}" x2="${X(g)}" y2="${Y(g)}" stroke="#ff7f0e" stroke-dasharray="4 3"/>`;
  out += `<circle cx="${X(g)}" cy="${Y(g)}" r="3" fill="#ff7f0e"/>`;
  out += `<circle cx="${X(c)}" cy="${Y(c)}" r="5" fill="white" stroke="#ff7f0e" stroke-width="1.5"/>`;
  for (let k = 0; k < f.P.length; k += 6) {
    const p = pt(f.P, k), F = pt(f.P, k + 3);
    const loaded = F[2] > 0;
    if (loaded && forcesBox.checked) {
      const q = [p[0] + F[0] * DATA.mpn, p[1] + F[1] * DATA.mpn, p[2] + F[2] * DATA.mpn];
      out += `<line x1="${X(p)}" y1="${Y(p)}" x2="${X(q)}" y2="${Y(q)}" stroke="#9467bd" stroke-width="1.5"/>`;
      out += `<circle cx="${X(q)}" cy="${Y(q)}" r="2" fill="#9467bd"/>`;
    }
    out += loaded
      ? `<circle cx="${X(p)}" cy="${Y(p)}" r="3" fill="#2a7f2a"/>`
      : `<circle cx="${X(p)}" cy="${Y(p)}" r="4" fill="white" stroke="#d62728" stroke-width="2"/>`;
  }
  el(id).innerHTML = out;
}

function show(k) {
  frame = Math.max(0, Math.min(track.frames.length - 1, k));
  const f = track.frames[frame];
  const failed = track.failure_t !== null && f.t >= track.failure_t;
  for (const id of VIEWS) {
    draw(id, box[id], f);
    el(id).classList.toggle("failed", failed);
  }
  el("time").textContent = `t = ${f.t.toFixed(3)} s`;
  const st = el("status");
  st.textContent = track.title + (track.failure ? ` (first broken rule: ${track.failure})` : "");
  st.classList.toggle("failed", failed);
}

function selectTrack(i) {
  track = DATA.tracks[i];
  box = bounds(track);
  slider.max = String(Math.max(0, track.frames.length - 1));
  slider.value = "0";
  clock = track.frames.length ? track.frames[0].t : 0;
  show(0);
}

function frameAt(t) {
  let k = 0;
  while (k + 1 < track.frames.length && track.frames[k + 1].t <= t) k++;
  return k;
}

function tick(stamp) {
  if (!playing) return;
  if (lastStamp !== null) {
    clock += ((stamp - lastStamp) / 1000) * Number(speedSel.value);
  }
  lastStamp = stamp;
  const last = track.frames[track.frames.length - 1].t;
  if (clock > last) { playing = false; playBtn.textContent = "play"; clock = last; }
  const k = frameAt(clock);
  slider.value = String(k);
  show(k);
  if (playing) requestAnimationFrame(tick);
}

trackSel.addEventListener("change", () => { playing = false; playBtn.textContent = "play"; selectTrack(Number(trackSel.value)); });
slider.addEventListener("input", () => { const k = Number(slider.value); clock = track.frames[k].t; show(k); });
forcesBox.addEventListener("change", () => show(frame));
playBtn.addEventListener("click", () => {
  playing = !playing;
  playBtn.textContent = playing ? "pause" : "play";
  if (playing) {
    if (frame >= track.frames.length - 1) { clock = track.frames[0].t; }
    lastStamp = null;
    requestAnimationFrame(tick);
  }
});

// `#track=<name>&t=<seconds>`: open a track at a time, through the slider's own handler.
function fromHash() {
  const h = new URLSearchParams(location.hash.slice(1));
  const name = h.get("track");
  const i = DATA.tracks.findIndex((t) => t.name === name);
  if (i >= 0) { trackSel.value = String(i); selectTrack(i); }
  const t = Number(h.get("t"));
  if (h.has("t") && Number.isFinite(t)) {
    slider.value = String(frameAt(t));
    slider.dispatchEvent(new Event("input"));
  }
}
window.addEventListener("hashchange", fromHash);
if (DATA.tracks.length) { selectTrack(0); fromHash(); }
else { el("status").textContent = "no traces in this study"; }
</script>
</body></html>
"##;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn figure(x: f64) -> StickFigure {
        StickFigure {
            points: vec![Vector3::new(x, 0.0, 1.0), Vector3::new(x, 0.0, 0.0)],
            joints: 1,
            links: vec![[0, 1]],
            soles: vec![[Vector3::zeros(); 4]],
            com: Vector3::new(x, 0.0, 0.8),
            contacts: vec![],
        }
    }

    #[test]
    fn the_page_carries_every_frame_and_loads_nothing_from_outside() {
        let tracks = [Track {
            name: "push</script>".into(),
            title: "t".into(),
            failure: Some((0.5, "heel".into())),
            frames: vec![(0.0, figure(0.0)), (0.01, figure(0.123456789))],
        }];
        let html = player_html("study", &tracks, 1e-3, Some(0.005));
        assert!(!html.contains("http://") && !html.contains("https://") && !html.contains(" src="));
        // The name cannot close the script early.
        assert_eq!(html.matches("</script>").count(), 1);
        let json = html
            .split("const DATA = ")
            .nth(1)
            .unwrap()
            .split(";\nconst el")
            .next()
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&json.replace("<\\/", "</")).unwrap();
        let frames = v["tracks"][0]["frames"].as_array().unwrap();
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[1]["J"][0].as_f64().unwrap(), 0.1235);
        assert_eq!(v["tracks"][0]["failure_t"].as_f64().unwrap(), 0.5);
    }
}
