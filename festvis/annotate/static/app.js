// festvis annotate: mark the reference points on a frontal and a profile photo.
// No libraries, no network: everything comes from the local festvis server.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const photo = $("photo");
  const pctx = photo.getContext("2d");
  const diagram = $("diagram");
  const dctx = diagram.getContext("2d");
  const HIT = 10; // css px: grab radius of a marker

  const state = {
    cfg: null,
    step: 0,
    view: "front",
    marks: { front: {}, profile: {} },
    images: {},
    xf: { front: null, profile: null }, // {s, ox, oy}: canvas = image * s + o (css px)
    drag: null,
  };

  // ------------------------------------------------------------------ geometry
  function canvasSize() {
    const r = photo.getBoundingClientRect();
    return { w: r.width, h: r.height, left: r.left, top: r.top };
  }
  function fit(view) {
    const img = state.cfg.photos[view].size;
    const c = canvasSize();
    const s = Math.min(c.w / img[0], c.h / img[1]) * 0.98;
    state.xf[view] = { s: s, ox: (c.w - img[0] * s) / 2, oy: (c.h - img[1] * s) / 2 };
  }
  function xf(view) {
    if (!state.xf[view]) fit(view);
    return state.xf[view];
  }
  function imageToClient(view, x, y) {
    const t = xf(view);
    const c = canvasSize();
    return { x: c.left + x * t.s + t.ox, y: c.top + y * t.s + t.oy };
  }
  function clientToImage(view, cx, cy) {
    const t = xf(view);
    const c = canvasSize();
    return { x: (cx - c.left - t.ox) / t.s, y: (cy - c.top - t.oy) / t.s };
  }
  function clampToImage(view, p) {
    const size = state.cfg.photos[view].size;
    return { x: Math.min(Math.max(p.x, 0), size[0]), y: Math.min(Math.max(p.y, 0), size[1]) };
  }
  function zoomAt(view, factor, cx, cy) {
    const t = xf(view);
    const c = canvasSize();
    const px = cx - c.left, py = cy - c.top;
    const s = Math.min(Math.max(t.s * factor, 0.02), 64);
    const k = s / t.s;
    state.xf[view] = { s: s, ox: px - (px - t.ox) * k, oy: py - (py - t.oy) * k };
    draw();
  }

  // ------------------------------------------------------------------ steps
  function current() { return state.cfg.steps[state.step]; }
  function pointInfo(name) { return state.cfg.points.find((p) => p.name === name); }
  function isPlaced(step) { return Object.prototype.hasOwnProperty.call(state.marks[step.view], step.name); }
  function goTo(i) {
    const n = state.cfg.steps.length;
    state.step = (i + n) % n;
    state.view = current().view;
    updatePanel();
    draw();
  }
  function nextUnplaced() {
    const n = state.cfg.steps.length;
    for (let k = 1; k <= n; k++) {
      const i = (state.step + k) % n;
      if (!isPlaced(state.cfg.steps[i])) return goTo(i);
    }
    updatePanel(); // all placed: stay
    draw();
  }

  function updatePanel() {
    const st = current();
    const info = pointInfo(st.name);
    const nDone = state.cfg.steps.filter(isPlaced).length;
    $("prompt").innerHTML = "";
    const text = document.createElement("span");
    text.append(`Point ${state.step + 1} of ${state.cfg.steps.length}: `);
    const b = document.createElement("b");
    b.textContent = info.label;
    text.append(b, ` in the ${st.view} photo — click where it lies, drag to correct.`);
    $("prompt").append(text);
    $("count").textContent = `${nDone}/${state.cfg.steps.length} placed`;
    $("help").textContent = info.help || "";
    $("diagram-caption").textContent = `${info.label} on the model (${st.view} view)`;
    for (const v of ["front", "profile"]) $("tab-" + v).classList.toggle("active", v === state.view);
    const list = $("steps");
    list.querySelectorAll("li").forEach((li, i) => {
      li.classList.toggle("current", i === state.step);
      li.classList.toggle("done", isPlaced(state.cfg.steps[i]));
    });
    drawDiagram();
  }

  // ------------------------------------------------------------------ drawing
  function resizeCanvas() {
    const c = canvasSize();
    const dpr = window.devicePixelRatio || 1;
    photo.width = Math.max(1, Math.round(c.w * dpr));
    photo.height = Math.max(1, Math.round(c.h * dpr));
    pctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }
  function draw() {
    const c = canvasSize();
    pctx.clearRect(0, 0, c.w, c.h);
    const view = state.view;
    const t = xf(view);
    const img = state.images[view];
    if (img && img.complete) {
      pctx.imageSmoothingEnabled = t.s < 2;
      pctx.drawImage(img, t.ox, t.oy, img.naturalWidth * t.s, img.naturalHeight * t.s);
    }
    const cur = current();
    pctx.font = "12px system-ui, sans-serif";
    for (const [name, p] of Object.entries(state.marks[view])) {
      const x = p[0] * t.s + t.ox, y = p[1] * t.s + t.oy;
      const isCur = cur.view === view && cur.name === name;
      pctx.beginPath();
      pctx.arc(x, y, isCur ? 7 : 5, 0, 2 * Math.PI);
      pctx.fillStyle = isCur ? "rgba(255,60,60,0.85)" : "rgba(255,211,107,0.85)";
      pctx.fill();
      pctx.lineWidth = 1.5;
      pctx.strokeStyle = "#000";
      pctx.stroke();
      pctx.fillStyle = "#fff";
      pctx.strokeStyle = "rgba(0,0,0,0.8)";
      pctx.lineWidth = 3;
      // the current point by name, the others by their number in the list
      const idx = state.cfg.steps.findIndex((s) => s.view === view && s.name === name);
      const label = isCur ? pointInfo(name).label : String(idx + 1);
      pctx.strokeText(label, x + 9, y - 6);
      pctx.fillText(label, x + 9, y - 6);
    }
  }
  function drawDiagram() {
    const st = current();
    const d = state.cfg.diagram[st.view];
    const W = diagram.width, H = diagram.height;
    dctx.clearRect(0, 0, W, H);
    const flip = st.view === "profile" && state.cfg.side === "left" ? -1 : 1;
    const all = d.points.concat(d.mesh || []);
    const xs = all.map((p) => flip * p[0]), ys = all.map((p) => p[1]);
    const minx = Math.min(...xs), maxx = Math.max(...xs), miny = Math.min(...ys), maxy = Math.max(...ys);
    const s = Math.min((W - 30) / (maxx - minx), (H - 30) / (maxy - miny));
    const tx = (x) => 15 + (flip * x - minx) * s + ((W - 30) - (maxx - minx) * s) / 2;
    const ty = (y) => 15 + (maxy - y) * s;
    dctx.fillStyle = "#dde0e6";
    for (const p of d.mesh || []) { dctx.fillRect(tx(p[0]) - 1, ty(p[1]) - 1, 2, 2); }
    dctx.fillStyle = "#8a909c";
    for (const p of d.points) { dctx.fillRect(tx(p[0]) - 1, ty(p[1]) - 1, 2, 2); }
    for (const [name, p] of Object.entries(d.refs)) {
      dctx.beginPath();
      dctx.arc(tx(p[0]), ty(p[1]), 2.5, 0, 2 * Math.PI);
      dctx.fillStyle = "#357";
      dctx.fill();
    }
    const p = d.refs[st.name];
    if (p) {
      dctx.beginPath();
      dctx.arc(tx(p[0]), ty(p[1]), 8, 0, 2 * Math.PI);
      dctx.lineWidth = 3;
      dctx.strokeStyle = "#e22";
      dctx.stroke();
    }
  }

  // ------------------------------------------------------------------ pointer
  function hitMarker(view, cx, cy) {
    let best = null, bestD = HIT;
    for (const [name, p] of Object.entries(state.marks[view])) {
      const c = imageToClient(view, p[0], p[1]);
      const dd = Math.hypot(c.x - cx, c.y - cy);
      if (dd <= bestD) { best = name; bestD = dd; }
    }
    return best;
  }
  photo.addEventListener("pointerdown", (ev) => {
    if (ev.button !== 0) return;
    photo.setPointerCapture(ev.pointerId);
    const name = hitMarker(state.view, ev.clientX, ev.clientY);
    state.drag = { name: name, x0: ev.clientX, y0: ev.clientY, lastX: ev.clientX, lastY: ev.clientY, moved: false };
    if (name) {
      photo.classList.add("dragging");
      const idx = state.cfg.steps.findIndex((s) => s.view === state.view && s.name === name);
      if (idx >= 0 && idx !== state.step) { state.step = idx; updatePanel(); }
    }
  });
  photo.addEventListener("pointermove", (ev) => {
    const d = state.drag;
    if (!d) return;
    if (Math.hypot(ev.clientX - d.x0, ev.clientY - d.y0) > 3) d.moved = true;
    if (d.name) {
      const p = clampToImage(state.view, clientToImage(state.view, ev.clientX, ev.clientY));
      state.marks[state.view][d.name] = [p.x, p.y];
    } else if (d.moved) {
      const t = xf(state.view);
      t.ox += ev.clientX - d.lastX;
      t.oy += ev.clientY - d.lastY;
    }
    d.lastX = ev.clientX;
    d.lastY = ev.clientY;
    draw();
  });
  photo.addEventListener("pointerup", (ev) => {
    const d = state.drag;
    state.drag = null;
    photo.classList.remove("dragging");
    if (!d) return;
    if (d.name) {
      const p = clampToImage(state.view, clientToImage(state.view, ev.clientX, ev.clientY));
      state.marks[state.view][d.name] = [p.x, p.y];
      setStatus("", "");
      updatePanel();
      draw();
    } else if (!d.moved) {
      const st = current();
      const p = clientToImage(state.view, ev.clientX, ev.clientY);
      const size = state.cfg.photos[state.view].size;
      if (st.view === state.view && p.x >= 0 && p.y >= 0 && p.x <= size[0] && p.y <= size[1]) {
        state.marks[state.view][st.name] = [p.x, p.y];
        setStatus("", "");
        nextUnplaced();
      }
    }
  });
  photo.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    zoomAt(state.view, Math.exp(-ev.deltaY * 0.0015), ev.clientX, ev.clientY);
  }, { passive: false });

  function zoomCenter(f) {
    const c = canvasSize();
    zoomAt(state.view, f, c.left + c.w / 2, c.top + c.h / 2);
  }

  // ------------------------------------------------------------------ saving
  function setStatus(text, kind) {
    const s = $("status");
    s.textContent = text;
    s.className = kind;
  }
  function knownDistance() {
    const cm = parseFloat($("kd-cm").value);
    if (!(cm > 0)) return null;
    return { view: $("kd-view").value, from: $("kd-from").value, to: $("kd-to").value, cm: cm };
  }
  async function save() {
    const doc = { front: state.marks.front, profile: state.marks.profile, side: state.cfg.side };
    const kd = knownDistance();
    if (kd) doc.known_distance = kd;
    setStatus("Saving…", "");
    try {
      const r = await fetch("/api/save", {
        method: "POST",
        headers: { "Content-Type": "application/json", "X-Festvis-Token": state.cfg.token },
        body: JSON.stringify(doc),
      });
      const res = await r.json();
      if (res.ok) setStatus(res.message, "ok"); else setStatus("Not saved: " + res.error, "error");
    } catch (e) {
      setStatus("Not saved: " + e, "error");
    }
  }

  // ------------------------------------------------------------------ start
  async function start() {
    const cfg = await (await fetch("/api/config")).json();
    state.cfg = cfg;
    if (cfg.initial) {
      for (const v of ["front", "profile"]) Object.assign(state.marks[v], cfg.initial[v] || {});
      const kd = cfg.initial.known_distance;
      if (kd) { $("kd-view").value = kd.view; $("kd-cm").value = kd.cm; }
    }
    const list = $("steps");
    cfg.steps.forEach((st, i) => {
      const li = document.createElement("li");
      li.textContent = `${pointInfo(st.name).label} (${st.view})`;
      li.addEventListener("click", () => goTo(i));
      list.append(li);
    });
    for (const sel of ["kd-from", "kd-to"]) {
      for (const p of cfg.points) {
        const o = document.createElement("option");
        o.value = p.name;
        o.textContent = p.label;
        $(sel).append(o);
      }
    }
    if (cfg.initial && cfg.initial.known_distance) {
      $("kd-from").value = cfg.initial.known_distance.from;
      $("kd-to").value = cfg.initial.known_distance.to;
    }
    await Promise.all(["front", "profile"].map((v) => new Promise((resolve) => {
      const img = new Image();
      img.onload = resolve;
      img.onerror = resolve;
      img.src = cfg.photos[v].url;
      state.images[v] = img;
    })));
    resizeCanvas();
    const first = cfg.steps.findIndex((st) => !isPlaced(st));
    goTo(first < 0 ? 0 : first);
    $("prev").addEventListener("click", () => goTo(state.step - 1));
    $("next").addEventListener("click", () => goTo(state.step + 1));
    $("zoom-in").addEventListener("click", () => zoomCenter(1.25));
    $("zoom-out").addEventListener("click", () => zoomCenter(0.8));
    $("zoom-fit").addEventListener("click", () => { fit(state.view); draw(); });
    $("save").addEventListener("click", save);
    for (const v of ["front", "profile"]) {
      $("tab-" + v).addEventListener("click", () => { state.view = v; updatePanel(); draw(); });
    }
    new ResizeObserver(() => { resizeCanvas(); draw(); }).observe(photo);
    document.addEventListener("keydown", (ev) => {
      if (ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement) return;
      if (ev.key === "+" || ev.key === "=") zoomCenter(1.25);
      else if (ev.key === "-") zoomCenter(0.8);
      else if (ev.key === "0") { fit(state.view); draw(); }
      else if (ev.key === "n" || ev.key === "ArrowRight") goTo(state.step + 1);
      else if (ev.key === "p" || ev.key === "ArrowLeft") goTo(state.step - 1);
      else if (ev.key === "s") save();
    });
    window.festvisAnnotate.ready = true;
  }

  // For tests and scripting: the page's coordinate mapping and state.
  window.festvisAnnotate = {
    ready: false,
    state: state,
    imageToClient: imageToClient,
    clientToImage: clientToImage,
    step: () => current(),
  };
  start().catch((e) => setStatus("Cannot start: " + e, "error"));
})();
