// The report's animation: plain JavaScript, no library. Reads the frames from the page's
// JSON (#data), draws the chain in the #scene SVG, and moves it with the slider or the
// play button. `#frame=K` in the address opens at frame K; `#play` starts playing. A run in
// space (`dimensions` 3 in the data) is drawn by the 3D viewer of the page's other script
// (spaceView, which reads its camera from the address too); a planar run in the x-y plane
// of the data, y up. The body's data-viewer says which: "space" or "plane".
"use strict";
window.addEventListener("error", function (e) {
  const b = document.body;
  b.dataset.errors = String(Number(b.dataset.errors || 0) + 1);
  document.getElementById("script-errors").textContent += (e.message || "error") + "\n";
});

// The link colour for a tension `s` of the scale's top (0 to 1): blue (0) through orange to
// red (1), linear in between.
function tensionColour(s) {
  const stops = [[30, 90, 220], [245, 150, 30], [200, 20, 20]];
  const x = 2 * s, i = Math.min(1, Math.floor(x)), f = x - i;
  const c = stops[i].map((v, k) => Math.round(v + f * (stops[i + 1][k] - v)));
  return "rgb(" + c.join(",") + ")";
}

// An SVG element `name` with the attributes `attrs`, appended to `parent`.
function svgElement(name, attrs, parent) {
  const e = document.createElementNS("http://www.w3.org/2000/svg", name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  parent.appendChild(e);
  return e;
}

// The planar view of `data` in `svg`: the water, the bed and the ends' paths once, and
// draw(i), which places the chain of frame i.
function planeView(data, svg) {
  const links = data.links;
  const W = 900, H = 520, pad = 30;
  const b = data.bounds; // [xmin, xmax, ymin, ymax]
  const scale = Math.min((W - 2 * pad) / (b[1] - b[0] || 1), (H - 2 * pad) / (b[3] - b[2] || 1));
  const ox = (W - scale * (b[1] - b[0])) / 2, oy = (H - scale * (b[3] - b[2])) / 2;
  const px = (x) => ox + scale * (x - b[0]);
  const py = (y) => H - oy - scale * (y - b[2]);
  const el = (name, attrs) => svgElement(name, attrs, svg);
  if (data.water !== null) {
    el("rect", { x: 0, y: py(data.water), width: W, height: Math.max(0, H - py(data.water)), fill: "#e6f0fb" });
    el("line", { x1: 0, x2: W, y1: py(data.water), y2: py(data.water), stroke: "#3b7dd8", "stroke-width": 1.5, id: "water" });
  }
  if (data.bed !== null) {
    el("rect", { x: 0, y: py(data.bed), width: W, height: Math.max(0, H - py(data.bed)), fill: "#efe6d6" });
    el("line", { x1: 0, x2: W, y1: py(data.bed), y2: py(data.bed), stroke: "#8a6d3b", "stroke-width": 2, id: "seabed" });
  }
  for (const path of data.paths) {
    el("polyline", { points: path.map((p) => px(p[0]) + "," + py(p[1])).join(" "), fill: "none", stroke: "#999", "stroke-dasharray": "3 3", class: "end-path" });
  }
  const lines = [], dots = [];
  for (let l = 0; l < links; l++) lines.push(el("line", { "stroke-width": 3, "stroke-linecap": "round", class: "link" }));
  for (let k = 0; k <= links; k++) dots.push(el("circle", { r: 2.5, class: "node" }));
  function draw(i) {
    const p = data.nodes[i];
    for (let l = 0; l < links; l++) {
      const e = lines[l];
      e.setAttribute("x1", px(p[2 * l])); e.setAttribute("y1", py(p[2 * l + 1]));
      e.setAttribute("x2", px(p[2 * l + 2])); e.setAttribute("y2", py(p[2 * l + 3]));
      const slack = data.slack !== null && data.slack[i][l] === 1;
      let stroke = "#334";
      if (slack) stroke = "#bbb";
      else if (data.tensions !== null) stroke = tensionColour(Math.max(0, Math.min(1, data.tensions[i][l] / data.tension_max)));
      e.setAttribute("stroke", stroke);
      e.setAttribute("stroke-dasharray", slack ? "4 4" : "none");
    }
    for (let k = 0; k <= links; k++) {
      const d = dots[k];
      d.setAttribute("cx", px(p[2 * k])); d.setAttribute("cy", py(p[2 * k + 1]));
      const resting = data.resting !== null && data.resting[i][k] === 1;
      d.setAttribute("fill", resting ? "#8a6d3b" : "#111");
      d.setAttribute("r", resting ? 4 : 2.5);
    }
  }
  return { draw: draw };
}

(function () {
  const data = JSON.parse(document.getElementById("data").textContent);
  const svg = document.getElementById("scene");
  const slider = document.getElementById("slider");
  const play = document.getElementById("play");
  const timeText = document.getElementById("time");
  const frameText = document.getElementById("frame");
  const frames = data.t.length;
  const space = data.dimensions === 3;
  document.body.dataset.frames = String(frames);
  document.body.dataset.viewer = space ? "space" : "plane";
  if (frames === 0) { // a run that failed before its first output row
    play.disabled = true; slider.disabled = true;
    for (const b of document.querySelectorAll("#view-controls button")) b.disabled = true;
    return;
  }
  const hash = new URLSearchParams(location.hash.slice(1));
  const view = space ? spaceView(data, svg, hash) : planeView(data, svg);
  let current = 0;
  function draw(i) {
    current = i;
    view.draw(i);
    slider.value = String(i);
    timeText.textContent = String(data.t[i]);
    frameText.textContent = String(i + 1);
    document.body.dataset.frame = String(i);
  }
  slider.max = String(frames - 1);
  slider.addEventListener("input", () => draw(Number(slider.value)));
  let timer = null;
  function toggle() {
    if (timer === null) {
      play.textContent = "Pause";
      timer = setInterval(() => draw(current + 1 < frames ? current + 1 : 0), 1000 / 30);
    } else {
      clearInterval(timer); timer = null; play.textContent = "Play";
    }
  }
  play.addEventListener("click", toggle);
  const start = Number(hash.get("frame") || 0);
  draw(Math.max(0, Math.min(frames - 1, Number.isFinite(start) ? start : 0)));
  if (hash.has("play")) toggle();
})();
