// The report's 3D viewer of a run in space: plain JavaScript, no library. The chain of each
// frame, the prescribed ends' paths (dashed), the chain's shadow on a horizontal grid below
// it, the x, y, z axes along the grid's edges and a triad of the axes' directions, drawn
// in the #scene SVG in an orthographic projection seen from a camera that turns about the
// middle of the grid's box. Its azimuth is the angle of the camera's horizontal direction
// from +x towards +y and its elevation the angle above the horizontal (90 looks straight
// down). Drag turns the camera, shift-drag moves the picture, the wheel and the + and -
// buttons zoom; the view buttons (data-view) set the standard views and fit the grid to the
// picture. The address's fragment opens a view: `#view=NAME` (oblique, plan, front, ends),
// and `az=DEG`, `el=DEG`, `zoom=F` (a factor on the fitted size), e.g. `#view=plan&zoom=2`
// or `#az=0&el=10&frame=50`. The body's data-camera names the view shown ("custom" once
// turned by hand); #azimuth, #elevation and #zoom show the camera.
"use strict";

// The viewer of `data` (the page's #data of a run in space) in `svg`, its camera from the
// fragment's parameters `hash`; draw(i) shows frame i.
function spaceView(data, svg, hash) {
  const W = 900, H = 520, padX = 64, padY = 40, rad = Math.PI / 180;
  const links = data.links, g = data.grid;
  const centre = [(g.x[0] + g.x[1]) / 2, (g.y[0] + g.y[1]) / 2, (g.z[0] + g.z[1]) / 2];
  const views = standardViews(data);
  const cam = { name: "oblique", az: 0, el: 0, zoom: 1, fit: 1, pan: [0, 0] };
  const layer = (id) => svgElement("g", { id: id }, svg);
  const gridLayer = layer("grid"), pathLayer = layer("paths"), shadowLayer = layer("shadow");
  const chainLayer = layer("chain"), triadLayer = layer("triad");
  const shadow = svgElement("polyline", { fill: "none", stroke: "#c8c8c8", "stroke-width": 2.5, "stroke-linejoin": "round", class: "shadow" }, shadowLayer);
  const lines = [], dots = [];
  for (let l = 0; l < links; l++) lines.push(svgElement("line", { "stroke-width": 3, "stroke-linecap": "round", class: "link" }, chainLayer));
  for (let k = 0; k <= links; k++) dots.push(svgElement("circle", { r: 2.5, class: "node" }, chainLayer));
  let current = 0, project = null;

  // The camera's screen axes (right, up) and its direction towards the viewer, in x, y, z.
  function basis() {
    const a = cam.az * rad, e = cam.el * rad;
    const ca = Math.cos(a), sa = Math.sin(a), ce = Math.cos(e), se = Math.sin(e);
    return { r: [-sa, ca, 0], u: [-se * ca, -se * sa, ce], d: [ce * ca, ce * sa, se] };
  }
  // The scale (px per m) at which the grid's box fills the picture from the camera.
  function fitScale() {
    const B = basis();
    let ex = 0, ey = 0;
    for (const x of g.x) for (const y of g.y) for (const z of g.z) {
      const p = [x - centre[0], y - centre[1], z - centre[2]];
      ex = Math.max(ex, Math.abs(dot(p, B.r)));
      ey = Math.max(ey, Math.abs(dot(p, B.u)));
    }
    return Math.min((W - 2 * padX) / (2 * ex || 1), (H - 2 * padY) / (2 * ey || 1));
  }
  // The projection of the camera as it is: (x, y, z) to the picture's [px, py].
  function projector() {
    const B = basis(), s = cam.fit * cam.zoom;
    const cx = W / 2 + cam.pan[0], cy = H / 2 + cam.pan[1];
    return function (x, y, z) {
      const p = [x - centre[0], y - centre[1], z - centre[2]];
      return [cx + s * dot(p, B.r), cy - s * dot(p, B.u)];
    };
  }
  // Draws what depends on the camera only, then the current frame.
  function redraw() {
    project = projector();
    gridLayer.textContent = ""; pathLayer.textContent = ""; triadLayer.textContent = "";
    drawGrid(gridLayer, g, project, cam.fit * cam.zoom, basis());
    for (const path of data.paths) {
      svgElement("polyline", { points: path.map((p) => project(p[0], p[1], p[2]).join(",")).join(" "), fill: "none", stroke: "#999", "stroke-dasharray": "3 3", class: "end-path" }, pathLayer);
    }
    drawTriad(triadLayer, basis(), [W - 50, 50]);
    showCamera();
    draw(current);
  }
  // The camera as the page and its body tell it.
  function showCamera() {
    const az = ((cam.az % 360) + 540) % 360 - 180;
    document.getElementById("azimuth").textContent = String(Math.round(az * 10) / 10);
    document.getElementById("elevation").textContent = String(Math.round(cam.el * 10) / 10);
    document.getElementById("zoom").textContent = String(Number(cam.zoom.toPrecision(3)));
    document.body.dataset.camera = cam.name;
    for (const b of document.querySelectorAll("#view-controls [data-view]")) {
      const on = b.dataset.view === cam.name;
      b.setAttribute("aria-pressed", String(on));
      b.style.fontWeight = on ? "bold" : "";
    }
  }
  // The standard view `name`, fitted, unzoomed and centred.
  function setView(name) {
    const v = views[name];
    cam.name = name; cam.az = v[0]; cam.el = v[1];
    cam.zoom = 1; cam.pan = [0, 0]; cam.fit = fitScale();
  }
  // Places the chain of frame i and its shadow.
  function draw(i) {
    current = i;
    const p = data.nodes[i];
    const q = [];
    for (let k = 0; k <= links; k++) q.push(project(p[3 * k], p[3 * k + 1], p[3 * k + 2]));
    shadow.setAttribute("points", q.map((_, k) => project(p[3 * k], p[3 * k + 1], g.z[0]).join(",")).join(" "));
    for (let l = 0; l < links; l++) {
      const e = lines[l];
      e.setAttribute("x1", q[l][0]); e.setAttribute("y1", q[l][1]);
      e.setAttribute("x2", q[l + 1][0]); e.setAttribute("y2", q[l + 1][1]);
      const slack = data.slack !== null && data.slack[i][l] === 1;
      let stroke = "#334";
      if (slack) stroke = "#bbb";
      else if (data.tensions !== null) stroke = tensionColour(Math.max(0, Math.min(1, data.tensions[i][l] / data.tension_max)));
      e.setAttribute("stroke", stroke);
      e.setAttribute("stroke-dasharray", slack ? "4 4" : "none");
    }
    for (let k = 0; k <= links; k++) {
      dots[k].setAttribute("cx", q[k][0]); dots[k].setAttribute("cy", q[k][1]);
    }
  }
  openCamera(cam, views, hash, setView, fitScale);
  controlCamera(svg, cam, setView, redraw);
  redraw();
  return { draw: draw };
}

// The dot product of two 3-vectors.
function dot(a, b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// The standard views of `data`'s run as [azimuth, elevation] (degrees): the plan from
// above (x right, y up), the elevation along -y (x right, z up), the elevation square to
// the vertical plane through the ends at the first frame (the left end on the left, z up;
// the x-z plane when the ends are on one vertical) and an oblique view from above, turned
// 30 degrees from that one.
function standardViews(data) {
  const p = data.nodes[0], n = data.links;
  let ux = p[3 * n] - p[0], uy = p[3 * n + 1] - p[1];
  const span = Math.hypot(ux, uy);
  if (span > 0) { ux /= span; uy /= span; } else { ux = 1; uy = 0; }
  const ends = Math.atan2(-ux, uy) * 180 / Math.PI;
  return { oblique: [ends + 30, 25], plan: [-90, 90], front: [-90, 0], ends: [ends, 0] };
}

// The camera `cam` the address's fragment `hash` asks for: its view (oblique without one),
// then its azimuth, elevation and zoom.
function openCamera(cam, views, hash, setView, fitScale) {
  const name = hash.get("view");
  setView(Object.prototype.hasOwnProperty.call(views, name) ? name : "oblique");
  const number = (key) => (hash.has(key) ? Number(hash.get(key)) : NaN);
  const az = number("az"), el = number("el"), zoom = number("zoom");
  if (Number.isFinite(az) || Number.isFinite(el)) {
    if (Number.isFinite(az)) cam.az = az;
    if (Number.isFinite(el)) cam.el = Math.max(-90, Math.min(90, el));
    cam.name = "custom";
    cam.fit = fitScale();
  }
  if (Number.isFinite(zoom) && zoom > 0) cam.zoom = zoom;
}

// The mouse and the buttons on the camera `cam`: drag on `svg` turns it (shift-drag moves
// the picture), the wheel and #zoom-in, #zoom-out zoom about the picture's middle, the view
// buttons set a view; `redraw` after each change.
function controlCamera(svg, cam, setView, redraw) {
  svg.style.cursor = "grab";
  svg.style.touchAction = "none";
  let drag = null;
  function move(e) {
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (drag.pan) {
      cam.pan = [drag.pan[0] + dx, drag.pan[1] + dy];
    } else {
      cam.az = drag.az - 0.5 * dx;
      cam.el = Math.max(-90, Math.min(90, drag.el + 0.5 * dy));
      cam.name = "custom";
    }
    redraw();
  }
  function end() {
    drag = null;
    svg.style.cursor = "grab";
    window.removeEventListener("pointermove", move);
    window.removeEventListener("pointerup", end);
  }
  svg.addEventListener("pointerdown", function (e) {
    if (e.button !== 0) return;
    e.preventDefault();
    drag = { x: e.clientX, y: e.clientY, az: cam.az, el: cam.el, pan: e.shiftKey ? cam.pan.slice() : null };
    svg.style.cursor = "grabbing";
    window.addEventListener("pointermove", move);
    window.addEventListener("pointerup", end);
  });
  const zoom = (f) => { cam.zoom = Math.max(0.05, Math.min(100, cam.zoom * f)); redraw(); };
  svg.addEventListener("wheel", function (e) {
    e.preventDefault();
    zoom(Math.exp(-0.002 * e.deltaY));
  }, { passive: false });
  document.getElementById("zoom-in").addEventListener("click", () => zoom(1.25));
  document.getElementById("zoom-out").addEventListener("click", () => zoom(1 / 1.25));
  for (const b of document.querySelectorAll("#view-controls [data-view]")) {
    b.addEventListener("click", () => { setView(b.dataset.view); redraw(); });
  }
}

// A tick's value as text: the step's multiple without the sum's rounding.
function tickText(v) {
  const t = Number(v.toPrecision(9));
  return String(t === 0 ? 0 : t);
}

// The grid `g` in `parent`, through `project` at `scale` px per m, seen from the camera
// `B`: its lines, the x axis along its edge y = y0, the y axis along x = x0, the z axis up
// from their corner, each with its ticks' values and its name.
function drawGrid(parent, g, project, scale, B) {
  const z0 = g.z[0];
  const line = (a, b, attrs) => svgElement("line", Object.assign({ x1: a[0], y1: a[1], x2: b[0], y2: b[1] }, attrs), parent);
  const steps = (lo, hi, s) => {
    const out = [];
    for (let k = Math.ceil(lo / s - 1e-9); k <= Math.floor(hi / s + 1e-9); k++) out.push(k * s);
    return out;
  };
  const xs = steps(g.x[0], g.x[1], g.step), ys = steps(g.y[0], g.y[1], g.step);
  const thin = { stroke: "#d6d9e0", "stroke-width": 1, class: "grid" };
  for (const x of xs) line(project(x, g.y[0], z0), project(x, g.y[1], z0), thin);
  for (const y of ys) line(project(g.x[0], y, z0), project(g.x[1], y, z0), thin);
  const x0 = g.x[0], y0 = g.y[0];
  const axes = [
    { name: "x", k: 0, out: [0, -1, 0], ticks: xs, from: x0, to: g.x[1], at: (v) => [v, y0, z0] },
    { name: "y", k: 1, out: [-1, 0, 0], ticks: ys, from: y0, to: g.y[1], at: (v) => [x0, v, z0] },
    { name: "z", k: 2, out: [-Math.SQRT1_2, -Math.SQRT1_2, 0], ticks: steps(z0, g.z[1], g.z_step), from: z0, to: g.z[1], at: (v) => [x0, y0, v] },
  ];
  // Seen edge-on, the grid's x and y values would share one line of the picture: only the
  // axis nearer to the picture's horizontal keeps them.
  if (Math.abs(B.d[2]) < 0.15) axes[Math.abs(B.r[0]) < Math.abs(B.r[1]) ? 0 : 1].quiet = true;
  for (const a of axes) {
    const p = (v) => project.apply(null, a.at(v));
    line(p(a.from), p(a.to), { stroke: "#667", "stroke-width": 1.5, class: "axis" });
    drawTicks(parent, a, p, scale, B);
  }
}

// The smallest of 1, 2, 5, 10, 20, ... at least `n`.
function roundUp(n) {
  let m = 1;
  for (;;) {
    for (const f of [1, 2, 5]) if (f * m >= n) return f * m;
    m *= 10;
  }
}

// The ticks' values and the name of the axis `a` (its index k, its outward side, its
// ticks' coordinates on multiples of its step, its ends `from` and `to`, its points `p` in
// the picture): the values on multiples of a round number of steps at least 36 px apart,
// none within 14 px of the grid's corner; neither values nor name when `a.quiet` or when
// the camera sees the axis end-on.
function drawTicks(parent, a, p, scale, B) {
  const dir = [0, 0, 0];
  dir[a.k] = 1;
  let dx = dot(dir, B.r), dy = -dot(dir, B.u);
  const dl = Math.hypot(dx, dy), perMetre = dl * scale;
  const step = a.ticks.length > 1 ? a.ticks[1] - a.ticks[0] : 1;
  if (perMetre * (a.to - a.from) < 2 || perMetre * step < 2) return;
  dx /= dl; dy /= dl;
  // The values sit square to the axis on the picture, on its outward side (below it when
  // that side is not clear).
  let ox = -dy, oy = dx;
  const side = ox * dot(a.out, B.r) - oy * dot(a.out, B.u);
  if (Math.abs(side) > 0.2 ? side < 0 : oy < 0) { ox = -ox; oy = -oy; }
  const anchor = ox < -0.5 ? "end" : ox > 0.5 ? "start" : "middle";
  const gap = anchor === "middle" ? 14 : 9;
  const text = (x, y, s, attrs) => {
    const t = svgElement("text", Object.assign({ x: x, y: y, "font-size": 11, fill: "#556", stroke: "#fcfcff", "stroke-width": 3, "paint-order": "stroke" }, attrs), parent);
    t.textContent = s;
  };
  const corner = p(a.from), every = roundUp(36 / (perMetre * step));
  for (const v of a.ticks) {
    if (Math.round(v / step) % every !== 0) continue;
    const q = p(v);
    svgElement("line", { x1: q[0], y1: q[1], x2: q[0] + 5 * ox, y2: q[1] + 5 * oy, stroke: "#667", class: "tick" }, parent);
    if (a.quiet || Math.hypot(q[0] - corner[0], q[1] - corner[1]) < 14) continue;
    text(q[0] + gap * ox, q[1] + gap * oy, tickText(v), { "text-anchor": anchor, "dominant-baseline": "middle", class: "tick-label" });
  }
  // The name beyond the axis's far end, along the axis on the picture.
  if (a.quiet) return;
  const end = p(a.to);
  text(end[0] + 10 * dx, end[1] + 10 * dy, a.name + " (m)", {
    "text-anchor": dx > 0.3 ? "start" : dx < -0.3 ? "end" : "middle",
    "dominant-baseline": dy > 0.3 ? "hanging" : dy < -0.3 ? "auto" : "middle",
    "font-size": 12, "font-weight": "bold", fill: "#334", class: "axis-label",
  });
}

// The directions of x, y and z as seen from the camera `B`, at `at` in the picture, each
// named at its tip (moved down when it would cover a name already there); an axis
// pointing away from the viewer is dashed.
function drawTriad(parent, B, at) {
  svgElement("circle", { cx: at[0], cy: at[1], r: 40, fill: "#fff", "fill-opacity": 0.85, stroke: "#ddd" }, parent);
  const colours = ["#c0392b", "#27863c", "#2c5fb8"], placed = [];
  ["x", "y", "z"].forEach(function (name, k) {
    const e = [0, 0, 0];
    e[k] = 1;
    const dx = 28 * dot(e, B.r), dy = -28 * dot(e, B.u);
    svgElement("line", { x1: at[0], y1: at[1], x2: at[0] + dx, y2: at[1] + dy, stroke: colours[k], "stroke-width": 2, "stroke-dasharray": dot(e, B.d) < -0.05 ? "3 2" : "none", class: "triad-axis" }, parent);
    const l = Math.hypot(dx, dy);
    const f = l > 3 ? (l + 9) / l : 0;
    const q = [at[0] + f * dx + (f ? 0 : 8), at[1] + f * dy - (f ? 0 : 8)];
    while (placed.some((o) => Math.hypot(o[0] - q[0], o[1] - q[1]) < 11)) q[1] += 11;
    placed.push(q);
    const t = svgElement("text", { x: q[0], y: q[1], "text-anchor": "middle", "dominant-baseline": "middle", "font-size": 12, "font-weight": "bold", fill: colours[k], class: "triad-label" }, parent);
    t.textContent = name;
  });
}
