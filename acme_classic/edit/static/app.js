// acme-edit's page: the scene drawn to scale, edited through the server's parser.
// No framework, nothing fetched from outside.  The page holds the scene *text*;
// every change is an edit the server makes on that text and checks with
// scene.parse_scene_text (acme_classic/edit/edits.py), so what is drawn is always
// what acme-sim would read.  Sections: the server, state, views and drawing,
// pointer tools, the forms, checks and lattices, files, runs.
"use strict";
(() => {
  const TOKEN = new URLSearchParams(location.search).get("token") || "";
  // This page's name to the server: a newer check (or lattice) from it supersedes the one still running.
  const PAGE = Array.from(crypto.getRandomValues(new Uint8Array(9)), (b) => b.toString(16).padStart(2, "0")).join("");
  const $ = (id) => document.getElementById(id);
  const DPR = window.devicePixelRatio || 1;
  const VIEWS_3D = [{ name: "xy", axes: [0, 1] }, { name: "xz", axes: [0, 2] }, { name: "yz", axes: [1, 2] }];

  const state = {
    file: null, version: null, writable: false, text: "", savedText: "", scene: null, error: null,
    selected: null, tool: "select", undo: [], redo: [], views: [], viewsKey: "",
    latticeOn: false, lattices: new Map(), latticeAsked: new Set(), problems: [], polygon: [],
    drag: null, pending: 0, checkSeq: 0, checkTimer: null, run: null, runTimer: null,
    busy: new Map(), busySeq: 0, busyTimer: null, warnings: [],
  };

  // -- the server ------------------------------------------------------------------
  // ``label``: what the page is waiting for, shown beside the spinner while it waits.
  async function api(method, path, body, label) {
    state.pending++;
    const id = ++state.busySeq;
    if (label) { state.busy.set(id, { label, start: performance.now() }); renderBusy(); }
    try {
      const opts = { method, headers: { "X-ACME-Token": TOKEN }, credentials: "omit" };
      if (body !== undefined) {
        opts.headers["Content-Type"] = "application/json";
        opts.body = JSON.stringify(body);
      }
      const res = await fetch(path, opts);
      let data;
      try { data = await res.json(); } catch (e) { data = { error: `HTTP ${res.status}` }; }
      return { ok: res.ok, status: res.status, data };
    } catch (e) {
      return { ok: false, status: 0, data: { error: "the editor's server does not answer (was it stopped?)" } };
    } finally {
      state.pending--;
      if (state.busy.delete(id)) renderBusy();
    }
  }

  // The spinner and what it waits for: the oldest request first, with its seconds past the first two;
  // shown once a request has taken a third of a second (a quick edit does not flicker it).
  function renderBusy() {
    const box = $("busy");
    clearTimeout(state.busyTimer);
    state.busyTimer = null;
    if (!state.busy.size) { box.hidden = true; return; }
    const [first, ...rest] = state.busy.values();
    const seconds = (performance.now() - first.start) / 1000;
    if (box.hidden && seconds < 0.3) { state.busyTimer = setTimeout(renderBusy, 300 - 1000 * seconds); return; }
    $("busy-text").textContent = `${first.label}…` + (seconds >= 2 ? ` ${Math.floor(seconds)} s` : "") +
      (rest.length ? ` (and ${rest.length} more)` : "");
    box.hidden = false;
    state.busyTimer = setTimeout(renderBusy, 500);
  }

  function status(message, isError) {
    const el = $("status");
    el.textContent = message || "";
    el.className = isError ? "error" : "";
  }

  // -- state -----------------------------------------------------------------------
  const objects = () => (state.scene ? state.scene.objects : []);
  const objectNamed = (name) => objects().find((o) => o.name === name) || null;
  const dirty = () => state.text !== state.savedText;

  function scales() {
    const s = state.scene;
    const ext = Math.max(...s.hi.map((h, i) => h - s.lo[i]));
    const step = Math.pow(10, Math.floor(Math.log10(ext / 100)));
    const arrow = state.arrowScale || ext / 20;     // scene units of arrow per unit/s of velocity
    return { step, arrow, vstep: step / arrow };
  }

  // The arrow scale, fixed when a scene is loaded: ext/20 a unit of speed, less (a 1-2-5 value)
  // when the fastest object's arrow would be longer than 0.4 of the box.
  function arrowScale(scene) {
    if (!scene) return null;
    const ext = Math.max(...scene.hi.map((h, i) => h - scene.lo[i]));
    const fastest = Math.max(0, ...scene.objects.map((o) => Math.hypot(...o.velocity)));
    let k = ext / 20;
    if (fastest * k > 0.4 * ext) {
      const raw = (0.4 * ext) / fastest, e = Math.pow(10, Math.floor(Math.log10(raw)));
      k = [5, 2, 1].map((m) => m * e).find((c) => c <= raw) || e;
    }
    return k;
  }
  const snap = (x, step) => +(Math.round(x / step) * step).toFixed(9);

  function adopt(page) {
    Object.assign(state, { file: page.file, version: page.version, writable: page.writable, text: page.text,
      savedText: page.text, scene: page.scene || null, error: page.error || null, selected: null,
      undo: [], redo: [], problems: [], polygon: [], checking: false, checkError: null, warnings: [] });
    state.arrowScale = arrowScale(state.scene);
    state.lattices.clear();
    state.latticeAsked.clear();
    if (state.error) status(state.error, true); else status(page.file ? `opened ${page.file}` : "a new scene");
    $("text-panel").open = !!state.error;
    renderAll();
  }

  function commit(text, scene, selected, how) {
    if (how !== "undo" && how !== "redo") { state.undo.push(state.text); state.redo = []; }
    state.text = text;
    state.scene = scene;
    state.error = null;
    if (selected) state.selected = selected;
    if (!state.arrowScale) state.arrowScale = arrowScale(scene);
    if (state.selected && !objectNamed(state.selected)) state.selected = null;
    renderAll();
  }

  async function edit(body) {
    const r = await api("POST", "/api/edit", Object.assign({ text: state.text, file: state.file }, body), "checking the edit");
    if (r.ok) { commit(r.data.text, r.data.scene, r.data.selected); status(""); }
    return r;
  }

  async function undoRedo(from, to, how) {
    if (!from.length) return;
    const text = from.pop();
    const r = await api("POST", "/api/edit", { text: state.text, file: state.file, op: "text", value: text },
      how === "undo" ? "undoing" : "redoing");
    if (!r.ok) { status(r.data.error, true); return; }
    to.push(state.text);
    commit(r.data.text, r.data.scene, null, how);
  }

  // -- views and drawing -------------------------------------------------------------
  function setupViews() {
    const box = $("views");
    const key = state.scene ? JSON.stringify([state.scene.lo, state.scene.hi]) : "";
    if (key === state.viewsKey) return;
    state.viewsKey = key;
    box.innerHTML = "";
    state.views = [];
    if (!state.scene) return;
    const { lo, hi, dim } = state.scene;
    const maxPx = dim === 2 ? 620 : 340, margin = 14;
    for (const spec of dim === 2 ? [{ name: "xy", axes: [0, 1] }] : VIEWS_3D) {
      const [a, b] = spec.axes;
      const s = (maxPx - 2 * margin) / Math.max(hi[a] - lo[a], hi[b] - lo[b]);
      const cw = Math.round((hi[a] - lo[a]) * s + 2 * margin), ch = Math.round((hi[b] - lo[b]) * s + 2 * margin);
      const div = document.createElement("div");
      div.className = "view";
      div.innerHTML = `<div class="caption">${spec.name} view (${"xyz"[a]} right, ${"xyz"[b]} up)</div>`;
      const canvas = document.createElement("canvas");
      canvas.id = `view-${spec.name}`;
      canvas.width = Math.round(cw * DPR);
      canvas.height = Math.round(ch * DPR);
      canvas.style.width = `${cw}px`;
      canvas.style.height = `${ch}px`;
      div.appendChild(canvas);
      box.appendChild(div);
      const v = { name: spec.name, axes: spec.axes, canvas, ctx: canvas.getContext("2d"), s, margin, cw, ch, hits: [] };
      canvas.addEventListener("pointerdown", (ev) => onDown(v, ev));
      canvas.addEventListener("pointermove", (ev) => onMove(v, ev));
      canvas.addEventListener("pointerup", (ev) => onUp(v, ev));
      canvas.addEventListener("dblclick", () => { if (state.tool === "polygon") finishPolygon(); });
      state.views.push(v);
    }
  }

  function toScreen(v, p) {
    const [a, b] = v.axes, lo = state.scene.lo;
    return [v.margin + (p[a] - lo[a]) * v.s, v.ch - v.margin - (p[b] - lo[b]) * v.s];
  }
  function fromScreen(v, x, y) {
    const [a, b] = v.axes, lo = state.scene.lo;
    return [lo[a] + (x - v.margin) / v.s, lo[b] + (v.ch - v.margin - y) / v.s];
  }
  const rgb = (c, f = 1) => `rgb(${c.map((x) => Math.round(x * f)).join(",")})`;

  function polygonInto(path, pts, oriented) {
    if (pts.length < 3) return;
    if (oriented) {                // one winding for every face, so a nonzero fill is their union
      let area = 0;
      for (let i = 0; i < pts.length; i++) {
        const [x0, y0] = pts[i], [x1, y1] = pts[(i + 1) % pts.length];
        area += x0 * y1 - x1 * y0;
      }
      if (Math.abs(area) < 1e-9) return;
      if (area < 0) pts = pts.slice().reverse();
    }
    path.moveTo(pts[0][0], pts[0][1]);
    for (let i = 1; i < pts.length; i++) path.lineTo(pts[i][0], pts[i][1]);
    path.closePath();
  }

  function objectPath(v, obj, offset) {
    const path = new Path2D();
    const P = (p) => toScreen(v, offset ? p.map((x, i) => x + offset[i]) : p);
    const three = state.scene.dim === 3;
    for (const g of obj.shapes) {
      if (g.kind === "round") {
        const [x, y] = P(g.center);
        path.moveTo(x + g.radius * v.s, y);
        path.arc(x, y, g.radius * v.s, 0, 2 * Math.PI);
      } else if (g.kind === "polygon" || g.kind === "curve") {
        polygonInto(path, (g.vertices || g.points).map(P), false);
      } else if (g.kind === "mesh") {
        for (const face of g.faces) polygonInto(path, face.map((k) => P(g.vertices[k])), true);
      } else if (g.kind === "surface") {
        const G = g.grid.map((row) => row.map(P));
        for (let i = 0; i + 1 < G.length; i++)
          for (let j = 0; j + 1 < G[i].length; j++) polygonInto(path, [G[i][j], G[i + 1][j], G[i + 1][j + 1], G[i][j + 1]], true);
      }
    }
    return { path, rule: three ? "nonzero" : "evenodd" };
  }

  function dragOffset(obj) {
    const d = state.drag;
    return d && d.kind === "move" && d.name === obj.name ? d.delta : null;
  }
  function velocityOf(obj) {
    const d = state.drag;
    return d && d.kind === "velocity" && d.name === obj.name ? d.value : obj.velocity;
  }
  function anchorOf(obj) {
    const off = dragOffset(obj);
    return off ? obj.anchor.map((x, i) => x + off[i]) : obj.anchor;
  }
  function arrowTip(v, obj) {
    const a = anchorOf(obj), vel = velocityOf(obj), k = scales().arrow;
    const [x0, y0] = toScreen(v, a), [x1, y1] = toScreen(v, a.map((x, i) => x + vel[i] * k));
    const short = Math.hypot(x1 - x0, y1 - y0) < 10;
    return { x0, y0, x1, y1, hx: short ? x0 + 14 : x1, hy: short ? y0 : y1 };
  }

  function draw() {
    for (const v of state.views) drawView(v);
  }

  function drawView(v) {
    const ctx = v.ctx, scene = state.scene;
    ctx.setTransform(DPR, 0, 0, DPR, 0, 0);
    ctx.fillStyle = "#d9d6ce";
    ctx.fillRect(0, 0, v.cw, v.ch);
    const [bx0, by0] = toScreen(v, scene.lo), [bx1, by1] = toScreen(v, scene.hi);
    ctx.fillStyle = "#fbfaf7";
    ctx.fillRect(bx0, by1, bx1 - bx0, by0 - by1);
    ctx.strokeStyle = "#777";
    ctx.lineWidth = 1;
    ctx.strokeRect(bx0, by1, bx1 - bx0, by0 - by1);
    v.hits = [];
    for (const obj of objects()) {
      const { path, rule } = objectPath(v, obj, dragOffset(obj));
      ctx.globalAlpha = state.latticeOn ? 0.28 : 1;
      ctx.fillStyle = rgb(obj.color);
      ctx.fill(path, rule);
      ctx.globalAlpha = 1;
      ctx.strokeStyle = rgb(obj.color, 0.6);
      ctx.lineWidth = 1;
      ctx.globalAlpha = obj.type === 5 ? 0.35 : 1;     // a sampled surface: its grid lightly
      ctx.stroke(path);
      ctx.globalAlpha = 1;
      if (obj.name === state.selected) {
        ctx.setLineDash([6, 4]);
        ctx.lineWidth = 2.5;
        ctx.strokeStyle = "#111";
        ctx.stroke(path);
        ctx.setLineDash([]);
      }
      v.hits.push({ name: obj.name, path, rule });
    }
    if (state.latticeOn) drawLattices(v);
    drawProblems(v);
    for (const obj of objects()) drawArrow(v, obj);
    drawPolygonInProgress(v);
  }

  function drawArrow(v, obj) {
    const ctx = v.ctx, t = arrowTip(v, obj);
    ctx.strokeStyle = "#111";
    ctx.fillStyle = "#111";
    ctx.lineWidth = 2;
    const len = Math.hypot(t.x1 - t.x0, t.y1 - t.y0);
    if (len >= 1) {
      ctx.beginPath();
      ctx.moveTo(t.x0, t.y0);
      ctx.lineTo(t.x1, t.y1);
      ctx.stroke();
      const ang = Math.atan2(t.y1 - t.y0, t.x1 - t.x0), h = Math.min(10, 0.5 * len + 3);
      ctx.beginPath();
      ctx.moveTo(t.x1, t.y1);
      ctx.lineTo(t.x1 - h * Math.cos(ang - 0.4), t.y1 - h * Math.sin(ang - 0.4));
      ctx.lineTo(t.x1 - h * Math.cos(ang + 0.4), t.y1 - h * Math.sin(ang + 0.4));
      ctx.closePath();
      ctx.fill();
    }
    ctx.beginPath();
    ctx.arc(t.hx, t.hy, 4.5, 0, 2 * Math.PI);
    ctx.fillStyle = "#fff";
    ctx.fill();
    ctx.lineWidth = 1.5;
    ctx.stroke();
  }

  function drawLattices(v) {
    const ctx = v.ctx;
    for (const obj of objects()) {
      const L = state.lattices.get(latticeKey(obj));
      if (!L || L.error) continue;
      const off = dragOffset(obj) || [0, 0, 0], d = L.dim, n = L.particles;
      const size = Math.max(1.5, Math.min(6, 0.6 * L.spacing * v.s));
      const at = (k) => {
        const p = [];
        for (let i = 0; i < d; i++) p.push(L.points[k * d + i] + off[i]);
        return toScreen(v, p);
      };
      ctx.fillStyle = rgb(obj.color);
      for (let k = 0; k < n; k++) {
        if (L.peripheral[k]) continue;
        const [x, y] = at(k);
        ctx.fillRect(x - size / 2, y - size / 2, size, size);
      }
      ctx.strokeStyle = "#111";
      ctx.lineWidth = 1;
      for (let k = 0; k < n; k++) {
        if (!L.peripheral[k]) continue;
        const [x, y] = at(k);
        ctx.fillRect(x - size / 2, y - size / 2, size, size);
        ctx.strokeRect(x - size / 2 - 0.5, y - size / 2 - 0.5, size + 1, size + 1);
      }
    }
  }

  function drawProblems(v) {
    const ctx = v.ctx;
    ctx.strokeStyle = "#d50000";
    for (const p of state.problems) {
      for (const name of p.objects) {
        const obj = objectNamed(name);
        if (!obj) continue;
        const { path } = objectPath(v, obj, dragOffset(obj));
        ctx.lineWidth = 2;
        ctx.stroke(path);
      }
      if (p.box) {
        const [x0, y0] = toScreen(v, p.box[0]), [x1, y1] = toScreen(v, p.box[1]);
        ctx.setLineDash([4, 3]);
        ctx.strokeRect(x0, y1, x1 - x0, y0 - y1);
        ctx.setLineDash([]);
      }
      p.points.forEach((pt, i) => {
        const [x, y] = toScreen(v, pt), r = i === 0 ? 7 : 3;
        ctx.lineWidth = i === 0 ? 2.5 : 1;
        ctx.beginPath();
        ctx.moveTo(x - r, y - r); ctx.lineTo(x + r, y + r);
        ctx.moveTo(x - r, y + r); ctx.lineTo(x + r, y - r);
        ctx.stroke();
      });
      if (p.kind === "contact" && p.points.length === 2) {
        const [x0, y0] = toScreen(v, p.points[0]), [x1, y1] = toScreen(v, p.points[1]);
        ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      }
    }
  }

  function drawPolygonInProgress(v) {
    if (state.tool !== "polygon" || !state.polygon.length) return;
    const ctx = v.ctx, pts = state.polygon.map((p) => toScreen(v, p));
    ctx.strokeStyle = "#111";
    ctx.lineWidth = 1.5;
    ctx.setLineDash([5, 3]);
    ctx.beginPath();
    pts.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    ctx.setLineDash([]);
    for (const [x, y] of pts) ctx.strokeRect(x - 3, y - 3, 6, 6);
  }

  // -- pointer tools -------------------------------------------------------------------
  function local(v, ev) {
    const r = v.canvas.getBoundingClientRect();
    return [ev.clientX - r.left, ev.clientY - r.top];
  }
  function hitHandle(v, x, y) {
    const order = objects().slice().sort((p, q) => (p.name === state.selected) - (q.name === state.selected)).reverse();
    for (const obj of order) {
      const t = arrowTip(v, obj);
      if (Math.hypot(x - t.hx, y - t.hy) <= 8) return obj;
    }
    return null;
  }
  function hitObject(v, x, y) {
    for (let i = v.hits.length - 1; i >= 0; i--) {
      const h = v.hits[i];
      if (v.ctx.isPointInPath(h.path, x * DPR, y * DPR, h.rule)) return h.name;
    }
    return null;
  }
  function scenePoint(v, x, y) {           // a full point: the view's two axes, the box's middle on the third
    const s = state.scene, { step } = scales();
    const p = s.lo.map((l, i) => snap(0.5 * (l + s.hi[i]), step));
    const [u, w] = fromScreen(v, x, y);
    p[v.axes[0]] = snap(u, step);
    p[v.axes[1]] = snap(w, step);
    return p;
  }

  function onDown(v, ev) {
    if (!state.scene || (state.drag && state.drag.done)) return;
    const [x, y] = local(v, ev);
    if (state.tool === "select") {
      const handle = hitHandle(v, x, y);
      const name = handle ? handle.name : hitObject(v, x, y);
      select(name);
      if (!name) return;
      v.canvas.setPointerCapture(ev.pointerId);
      state.drag = handle ? { kind: "velocity", name, view: v, value: handle.velocity.slice(), moved: false }
        : { kind: "move", name, view: v, start: [x, y], delta: state.scene.lo.map(() => 0), moved: false };
      return;
    }
    if (state.tool === "polygon") {
      const p = scenePoint(v, x, y).slice(0, 2), last = state.polygon[state.polygon.length - 1];
      if (!last || last[0] !== p[0] || last[1] !== p[1]) state.polygon.push(p);
      $("finish-polygon").hidden = false;
      draw();
      return;
    }
    addAt(state.tool, scenePoint(v, x, y));
  }

  function onMove(v, ev) {
    const d = state.drag;
    if (!d || d.view !== v || d.done) return;
    const [x, y] = local(v, ev), [a, b] = v.axes, sc = scales();
    if (d.kind === "move") {
      d.delta[a] = snap((x - d.start[0]) / v.s, sc.step);
      d.delta[b] = snap(-(y - d.start[1]) / v.s, sc.step);
      d.moved = d.delta.some((c) => c !== 0);
    } else {
      const obj = objectNamed(d.name), [u, w] = fromScreen(v, x, y);
      d.value[a] = snap((u - obj.anchor[a]) / sc.arrow, sc.vstep);
      d.value[b] = snap((w - obj.anchor[b]) / sc.arrow, sc.vstep);
      d.moved = true;
    }
    draw();
  }

  async function onUp(v, ev) {
    const d = state.drag;
    if (!d || d.view !== v || d.done) return;
    d.done = true;
    let r = { ok: true };
    if (d.moved && d.kind === "move") r = await edit({ op: "move", name: d.name, delta: d.delta });
    if (d.moved && d.kind === "velocity") r = await edit({ op: "velocity", name: d.name, value: d.value });
    if (!r.ok) status(r.data.error, true);
    state.drag = null;
    draw();
  }

  async function addAt(kind, at) {
    const r = await edit({ op: "add", kind, at });
    if (!r.ok) status(r.data.error, true);
    setTool("select");
  }

  async function finishPolygon() {
    const vertices = state.polygon.slice();
    if (vertices.length < 3) { status("a polygon needs three or more vertices: click them in the view", true); return; }
    const r = await edit({ op: "add", kind: "polygon", vertices });
    if (!r.ok) { status(r.data.error, true); return; }
    setTool("select");
  }

  function setTool(tool) {
    state.tool = tool;
    state.polygon = [];
    $("finish-polygon").hidden = true;
    for (const b of document.querySelectorAll("#tools [data-tool]")) b.classList.toggle("active", b.dataset.tool === tool);
    draw();
  }

  function select(name) {
    if (state.selected === name) return;
    state.selected = name;
    renderObjectForm();
    draw();
  }

  // -- the forms ---------------------------------------------------------------------
  function field(form, key, value, onChange, opts = {}) {
    const row = document.createElement("div");
    row.className = "field";
    const id = `${form.id}-${key}`;
    row.innerHTML = `<label for="${id}"></label><div class="value"><input type="text" id="${id}"></div><span class="error" id="${id}-error"></span>`;
    row.querySelector("label").textContent = key;
    const input = row.querySelector("input");
    input.value = value == null ? "" : value;
    input.dataset.key = key;
    if (opts.readonly) input.readOnly = true;
    input.addEventListener("change", async () => {
      const r = await onChange(input.value);
      if (r && !r.ok) {
        const target = form.querySelector(`#${form.id}-${r.data.field}-error`) || row.querySelector(".error");
        for (const e of form.querySelectorAll(".error")) e.textContent = "";
        target.textContent = r.data.error;
      }
    });
    if (opts.colour) {
      const pick = document.createElement("input");
      pick.type = "color";
      const c = opts.colour.map((x) => x.toString(16).padStart(2, "0")).join("");
      pick.value = `#${c}`;
      pick.addEventListener("change", () => {
        const h = pick.value.slice(1);
        input.value = [0, 2, 4].map((i) => parseInt(h.slice(i, i + 2), 16)).join(" ");
        input.dispatchEvent(new Event("change"));
      });
      row.querySelector(".value").appendChild(pick);
    }
    form.appendChild(row);
    return input;
  }

  function renderObjectForm() {
    const form = $("object-form"), obj = objectNamed(state.selected);
    const focused = document.activeElement && document.activeElement.id;
    form.innerHTML = "";
    if (!obj) {
      form.innerHTML = "<h2>No object selected</h2><p class='hint'>Click an object to edit it, drag it to move it, " +
        "drag the dot at its arrow's tip to set its velocity; the tools above add objects.</p>";
      return;
    }
    const h = document.createElement("h2");
    h.textContent = `${obj.type_name} ${obj.name} (line ${obj.line})`;
    form.appendChild(h);
    field(form, "name", obj.name, (value) => edit({ op: "rename", name: obj.name, new: value }));
    for (const [key, value] of Object.entries(obj.attrs)) {
      field(form, key, value, (text) => edit({ op: "set", name: obj.name, key, value: text }),
        { readonly: key === "type", colour: key === "color" ? obj.color : null });
    }
    const hint = document.createElement("p");
    hint.className = "hint";
    hint.textContent = "Every change is checked by the scene parser. Empty a field to remove its line. " +
      "Everything else (vertices, control points, more shapes) is in the block below.";
    form.appendChild(hint);
    const area = document.createElement("textarea");
    area.id = "object-block";
    area.rows = Math.min(16, obj.block.split("\n").length + 1);
    area.spellcheck = false;
    area.value = obj.block;
    form.appendChild(area);
    const apply = document.createElement("button");
    apply.type = "button";
    apply.textContent = "Apply block";
    const err = document.createElement("span");
    err.className = "error";
    err.id = "object-form-block-error";
    apply.addEventListener("click", async () => {
      const r = await edit({ op: "replace", name: obj.name, block: area.value });
      if (!r.ok) err.textContent = r.data.error;
    });
    form.append(apply, " ", err);
    if (focused && $(focused) && form.contains($(focused))) $(focused).focus();
  }

  function renderSceneForm() {
    const form = $("scene-form");
    form.innerHTML = "<h2>Scene</h2>";
    if (!state.scene) return;
    const methods = Object.keys(state.scene.methods);
    const more = document.createElement("details");
    more.innerHTML = "<summary>methods (defaults unless given)</summary>";
    for (const [key, value] of Object.entries(state.scene.directives)) {
      const into = methods.includes(key) ? more : form;
      const input = field(form, key, value, (text) => edit({ op: "set", key, value: text }));
      if (into === more) {
        input.placeholder = state.scene.methods[key];
        more.appendChild(input.closest(".field"));
      }
    }
    form.appendChild(more);
  }

  function renderProblems() {
    const list = $("problems");
    list.innerHTML = "";
    if (!state.scene) return;
    const item = (text, className) => {
      const li = document.createElement("li");
      li.textContent = text;
      if (className) li.className = className;
      list.appendChild(li);
    };
    if (state.checking) item("checking…", "ok");
    else if (state.checkError) item(`the start checks were not made: ${state.checkError}`, "first");
    else if (!state.problems.length) item("✓ the start checks pass (objects inside the extents, no overlaps)", "ok");
    else state.problems.forEach((p, i) => item((i === 0 ? "acme-sim would stop here: " : "") + p.message, i ? "" : "first"));
    if (!state.checking) for (const w of state.warnings) item(w, "warning");
  }

  function renderLegend() {
    if (!state.scene) { $("legend").textContent = ""; return; }
    const sc = scales();
    const arrow = +sc.arrow.toFixed(6);
    let text = `Arrows: 1 unit/s of velocity = ${arrow} scene unit${arrow === 1 ? "" : "s"}. Drags snap to ${sc.step}.`;
    if (state.latticeOn) {
      const parts = objects().map((o) => {
        const L = state.lattices.get(latticeKey(o));
        if (!L) return `${o.name}: cutting…`;
        if (L.error) return `${o.name}: ${L.error}`;
        return `${o.name}: ${L.particles} particles (${L.peripheral_count} peripheral, ringed), ` +
          `${L.counts.join(" × ")} grid, l = ${+L.spacing.toPrecision(6)}`;
      });
      text += ` Lattice (cutter ${state.scene.methods.cutter}): ${parts.join("; ")}.`;
    }
    $("legend").textContent = text;
  }

  function renderHeader() {
    $("file-name").textContent = state.file ? state.file + (state.writable ? "" : " (read-only: save as a new file)")
      : "new scene (not saved yet)";
    $("dirty").textContent = dirty() ? "●" : "";
    document.title = `${dirty() ? "* " : ""}${state.file || "new scene"} - acme-edit`;
    $("undo").disabled = !state.undo.length;
    $("redo").disabled = !state.redo.length;
    const dim = state.scene ? state.scene.dim : 0;
    for (const b of document.querySelectorAll("#tools [data-dim]")) b.hidden = +b.dataset.dim !== dim;
    if (document.activeElement !== $("scene-text")) $("scene-text").value = state.text;
    $("text-error").textContent = state.error || "";
  }

  function renderAll() {
    setupViews();
    renderHeader();
    renderObjectForm();
    renderSceneForm();
    renderLegend();
    draw();
    scheduleChecks();
    if (state.latticeOn) askLattices();
  }

  // -- checks and lattices -----------------------------------------------------------
  function scheduleChecks() {
    clearTimeout(state.checkTimer);
    state.problems = state.scene ? state.problems : [];
    state.checkTimer = null;
    if (!state.scene) { renderProblems(); return; }
    state.checkTimer = setTimeout(async () => {
      state.checkTimer = null;
      const seq = ++state.checkSeq;
      state.checking = true;
      renderProblems();
      const auto = objects().some(isAuto);
      const r = await api("POST", "/api/check", { text: state.text, file: state.file, page: PAGE },
        auto ? "start checks (resolving cells auto)" : "start checks");
      if (seq !== state.checkSeq) return;
      state.checking = false;
      state.problems = r.ok ? r.data.problems : [];
      state.warnings = r.ok ? r.data.warnings || [] : [];
      state.checkError = r.ok ? null : r.data.error;
      renderProblems();
      draw();
    }, 120);
  }

  // What an object's lattice depends on: its block and the cutter; with cells auto the whole scene
  // (the resolution looks at every object: impacts, spacings of objects that can touch).
  const isAuto = (obj) => !!obj.attrs.cells && /^auto$/i.test(obj.attrs.cells.trim());
  const latticeKey = (obj) => `${state.scene.methods.cutter}|` +
    (isAuto(obj) ? `${obj.name}|${state.text}` : obj.block.replace(/^object\s+\S+/, ""));

  function askLattices() {
    for (const obj of objects()) {
      const key = latticeKey(obj);
      if (state.lattices.has(key) || state.latticeAsked.has(key)) continue;
      state.latticeAsked.add(key);
      api("POST", "/api/lattice", { text: state.text, file: state.file, name: obj.name, page: PAGE },
        `cutting ${obj.name}'s lattice`).then((r) => {
        state.latticeAsked.delete(key);
        if (r.data.superseded) return;              // a newer text asked for it since
        state.lattices.set(key, r.ok ? r.data : { error: r.data.error });
        if (state.lattices.size > 80) state.lattices.delete(state.lattices.keys().next().value);
        renderLegend();
        draw();
      });
    }
  }

  // -- files ---------------------------------------------------------------------------
  async function load(file) {
    const r = await api("GET", "/api/scene" + (file ? `?file=${encodeURIComponent(file)}` : ""), undefined,
      `reading ${file || "the scene"}`);
    if (!r.ok) { status(r.data.error, true); return; }
    adopt(r.data);
    listFiles();
  }

  async function listFiles() {
    const r = await api("GET", "/api/files");
    if (!r.ok) return;
    const sel = $("file-list");
    sel.innerHTML = "";
    const names = r.data.files.slice();
    if (!state.file) names.unshift("");
    for (const name of names) {
      const opt = document.createElement("option");
      opt.value = name;
      opt.textContent = name || "(new scene)";
      opt.selected = name === (state.file || "");
      sel.appendChild(opt);
    }
  }

  const leave = () => !dirty() || confirm("The scene has changes that are not saved. Leave them?");

  async function save() {
    if (!state.file || !state.writable) { openSaveAs(); return; }
    const r = await api("POST", "/api/save", { file: state.file, text: state.text, base: state.version }, "saving");
    if (r.ok) savedAs(r.data);
    else if (r.status === 409) banner(r.data.error);
    else status(r.data.error, true);
  }

  function savedAs(data) {
    Object.assign(state, { file: data.file, version: data.version, writable: data.writable, savedText: state.text });
    status(`saved ${data.file}`);
    renderHeader();
    listFiles();
  }

  function openSaveAs() {
    const base = (state.file || "scene.dat").split("/").pop().replace(/\.dat$/, "");
    $("save-as-name").value = `${base}_edited.dat`;
    $("save-as-error").textContent = "";
    $("save-as-dialog").showModal();
  }

  async function saveAsOk() {
    const r = await api("POST", "/api/save", { name: $("save-as-name").value, text: state.text }, "saving");
    if (!r.ok) { $("save-as-error").textContent = r.data.error; return; }
    $("save-as-dialog").close();
    $("banner").hidden = true;
    savedAs(r.data);
  }

  function banner(message) {
    $("banner-text").textContent = message;
    $("banner").hidden = false;
    status("not saved", true);
  }

  // -- runs ----------------------------------------------------------------------------
  async function run() {
    const r = await api("POST", "/api/run", { text: state.text, file: state.file }, "starting the run");
    if (!r.ok) { status(r.data.error, true); return; }
    $("animation").hidden = true;
    showRun(r.data);
  }

  function showRun(info) {
    state.run = info;
    const running = info.state === "running" || info.state === "animating";
    $("run-button").disabled = running;
    $("stop-button").disabled = !running;
    const p = $("run-progress");
    p.max = info.total || 1;
    p.value = info.state === "done" ? p.max : info.done || 0;
    const el = $("run-status");
    el.className = info.state === "failed" ? "failed" : "";
    el.textContent = {
      idle: "not run yet", running: `simulating: frame ${info.done || 0}/${info.total} → ${info.folder}`,
      animating: "making the animation…", done: `done: ${info.folder}`,
      failed: `failed: ${info.message}`, stopped: info.message,
    }[info.state] || info.state;
    $("run-summary").textContent = info.summary || "";
    if (info.state === "done" && info.animation) {
      const img = $("animation");
      if (img.dataset.run !== String(info.run)) { img.dataset.run = String(info.run); img.src = `${info.animation}&token=${encodeURIComponent(TOKEN)}`; }
      img.hidden = false;
    }
    clearTimeout(state.runTimer);
    if (running) state.runTimer = setTimeout(pollRun, 300);
  }

  async function pollRun() {
    const r = await api("GET", "/api/run");
    if (r.ok) showRun(r.data); else state.runTimer = setTimeout(pollRun, 1000);
  }

  // -- wiring --------------------------------------------------------------------------
  function wire() {
    for (const b of document.querySelectorAll("#tools [data-tool]")) b.addEventListener("click", () => setTool(b.dataset.tool));
    $("finish-polygon").addEventListener("click", finishPolygon);
    $("duplicate").addEventListener("click", async () => {
      if (!state.selected) { status("select an object to duplicate", true); return; }
      const r = await edit({ op: "duplicate", name: state.selected });
      if (!r.ok) status(r.data.error, true);
    });
    $("delete").addEventListener("click", deleteSelected);
    $("lattice").addEventListener("change", () => { state.latticeOn = $("lattice").checked; renderAll(); });
    $("save").addEventListener("click", save);
    $("save-as").addEventListener("click", openSaveAs);
    $("save-as-ok").addEventListener("click", saveAsOk);
    $("save-as-cancel").addEventListener("click", () => $("save-as-dialog").close());
    $("reload").addEventListener("click", () => { if (leave()) load(state.file); });
    $("undo").addEventListener("click", () => undoRedo(state.undo, state.redo, "undo"));
    $("redo").addEventListener("click", () => undoRedo(state.redo, state.undo, "redo"));
    $("file-list").addEventListener("change", () => {
      const name = $("file-list").value;
      if (name && leave()) load(name); else listFiles();
    });
    $("new-scene").addEventListener("change", async () => {
      const dim = $("new-scene").value;
      $("new-scene").value = "";
      if (!dim || !leave()) return;
      const r = await api("GET", `/api/new?dim=${dim}`, undefined, "a new scene");
      if (r.ok) { adopt(r.data); listFiles(); }
    });
    $("banner-reload").addEventListener("click", () => { $("banner").hidden = true; load(state.file); });
    $("banner-save-as").addEventListener("click", openSaveAs);
    $("banner-close").addEventListener("click", () => { $("banner").hidden = true; });
    $("apply-text").addEventListener("click", async () => {
      const r = await edit({ op: "text", value: $("scene-text").value });
      $("text-error").textContent = r.ok ? "" : r.data.error;
    });
    $("paste").addEventListener("click", () => { $("paste-error").textContent = ""; $("paste-dialog").showModal(); });
    $("paste-cancel").addEventListener("click", () => $("paste-dialog").close());
    $("paste-example").addEventListener("change", async () => {
      const kind = $("paste-example").value;
      if (!kind) return;
      const r = await api("POST", "/api/template", { text: state.text, file: state.file, kind });
      if (r.ok) $("paste-text").value = r.data.block; else $("paste-error").textContent = r.data.error;
    });
    $("paste-add").addEventListener("click", async () => {
      const r = await edit({ op: "paste", block: $("paste-text").value });
      if (!r.ok) { $("paste-error").textContent = r.data.error; return; }
      $("paste-dialog").close();
    });
    $("run-button").addEventListener("click", run);
    $("stop-button").addEventListener("click", async () => {
      const r = await api("POST", "/api/run/stop", {});
      if (r.ok) showRun(r.data);
    });
    document.addEventListener("keydown", onKey);
    window.addEventListener("beforeunload", (ev) => {      // a reload or a closed tab asks first
      if (!dirty()) return undefined;
      ev.preventDefault();
      ev.returnValue = "The scene has changes that are not saved.";      // browsers before preventDefault()
      return ev.returnValue;
    });
  }

  async function deleteSelected() {
    if (!state.selected) { status("select an object to delete", true); return; }
    const r = await edit({ op: "delete", name: state.selected });
    if (!r.ok) status(r.data.error, true);
  }

  function onKey(ev) {
    const typing = /^(INPUT|TEXTAREA|SELECT)$/.test(ev.target.tagName);
    const mod = ev.ctrlKey || ev.metaKey;
    if (mod && ev.key === "s") { ev.preventDefault(); save(); return; }
    if (typing) return;
    if (mod && ev.key === "z") { ev.preventDefault(); undoRedo(state.undo, state.redo, "undo"); }
    else if (mod && ev.key === "y") { ev.preventDefault(); undoRedo(state.redo, state.undo, "redo"); }
    else if (ev.key === "Delete") { ev.preventDefault(); deleteSelected(); }
    else if (ev.key === "Enter" && state.tool === "polygon") finishPolygon();
    else if (ev.key === "Escape") setTool("select");
  }

  // What the browser test (tests/test_edit_browser.py) asks the page.
  window.acmeEditor = {
    state,
    idle: () => state.pending === 0 && !state.drag && state.checkTimer === null,
    scales,
    toClient(viewName, point) {             // CSS pixels from the canvas's top-left corner
      const v = state.views.find((w) => w.name === viewName);
      const [x, y] = toScreen(v, point);
      return { x, y, width: v.cw, height: v.ch };
    },
    handle(viewName, name) {
      const v = state.views.find((w) => w.name === viewName), t = arrowTip(v, objectNamed(name));
      return { x: t.hx, y: t.hy };
    },
  };

  wire();
  load(null);
  pollRun();
})();
