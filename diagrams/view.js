/* The page of diagrams/view.py: the EMR diagram of a run, its power links set by the slider's
   time, the energy audit, time series (uPlot) and the energy flows (d3-sankey). */
(function () {
  "use strict";
  const T0 = performance.now();
  const DATA = JSON.parse(document.getElementById("emr-data").textContent);
  const T_PARSE = performance.now() - T0;
  const $ = (id) => document.getElementById(id);
  const SVGNS = "http://www.w3.org/2000/svg";
  const WMIN = 1.0, WMAX = 16.0;
  const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
                   "#7f7f7f", "#bcbd22"];
  const state = { run: null, k: 0, playing: false, speed: 20, hover: null, selected: null, plots: [], last: 0,
                  simT: 0 };
  const view = { ready: false, readyMs: null, errors: [] };
  window.emrView = view;

  // --- data -------------------------------------------------------------------------------
  function decode(b64, type) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new type(bytes.buffer);
  }
  function arrays(run) {
    if (!run._cache) {
      run._cache = { frame: {}, plot: {} };
      run.tFrame = decode(run.t_frame, Float64Array);
      run.tPlot = decode(run.t_plot, Float64Array);
      run.auditArr = {};
      for (const el of run.audit_order) {
        const a = run.audit[el], o = {};
        for (const key in a) o[key] = decode(a[key], Float32Array);
        run.auditArr[el] = o;
      }
    }
    return run._cache;
  }
  function canon(run, name) { return run.aliases[name] || name; }
  function frameOf(run, name) {
    const c = arrays(run).frame, key = canon(run, name);
    if (!(key in c)) c[key] = decode(run.variables[key].frame, Float32Array);
    return c[key];
  }
  function plotOf(run, name) {
    const c = arrays(run).plot, key = canon(run, name);
    if (!(key in c)) c[key] = decode(run.variables[key].plot, Float32Array);
    return c[key];
  }
  function unitOf(run, name) { const v = run.variables[canon(run, name)]; return v ? v.unit : ""; }
  function descOf(run, name) { const v = run.variables[canon(run, name)]; return v ? v.desc : ""; }

  // --- numbers ----------------------------------------------------------------------------
  const PREFIXED = { W: true, J: true, V: false };
  function fmt(v, unit) {
    if (!isFinite(v)) return String(v) + (unit ? " " + unit : "");
    let scale = 1, pre = "";
    if (PREFIXED[unit]) {
      const a = Math.abs(v);
      if (a >= 1e9) { scale = 1e9; pre = "G"; } else if (a >= 1e6) { scale = 1e6; pre = "M"; }
      else if (a >= 1e3) { scale = 1e3; pre = "k"; }
    }
    const x = v / scale;
    let s = Math.abs(x) >= 1e5 || (Math.abs(x) < 1e-3 && x !== 0) ? x.toExponential(3) : String(Number(x.toPrecision(4)));
    return s + (unit && unit !== "-" ? " " + pre + unit : (pre ? " " + pre : ""));
  }
  function powerUnit(pmax) { return pmax >= 1e6 ? [1e6, "MW"] : pmax >= 1e3 ? [1e3, "kW"] : [1, "W"]; }

  // --- colour and width of a power band ----------------------------------------------------
  function mix(a, b, f) {
    const p = (c, i) => parseInt(c.substr(1 + 2 * i, 2), 16);
    let out = "#";
    for (let i = 0; i < 3; i++) out += Math.round(p(a, i) + (p(b, i) - p(a, i)) * f).toString(16).padStart(2, "0");
    return out;
  }
  function bandStyle(p, pmax) {
    const f = pmax > 0 ? Math.min(1, Math.abs(p) / pmax) : 0;
    const colour = p >= 0 ? mix("#fdd0a2", "#b30000", Math.sqrt(f)) : mix("#c6dbef", "#08306b", Math.sqrt(f));
    return { width: WMIN + (WMAX - WMIN) * f, colour: colour, f: f };
  }

  // --- the run on the page -----------------------------------------------------------------
  function showRun(index) {
    const run = DATA.runs[index];
    state.run = run;
    arrays(run);
    const box = $("emr-diagram");
    box.innerHTML = `<div class="emr-stack">${run.svg}${run.overlay}</div>`;
    const svg = box.querySelector(".emr-stack");
    box.querySelector("svg").removeAttribute("width");
    box.querySelector("svg").removeAttribute("height");
    // the page's own tips replace the SVG's titles
    svg.querySelectorAll(".emr-link > title, [data-element] > title").forEach((t) => t.remove());
    run.bands = {};
    for (const ln of run.links) {
      const sel = `[data-link="${CSS.escape(ln.id)}"]`;
      run.bands[ln.id] = { link: ln, path: svg.querySelector(".emr-power" + sel),
                           dir: svg.querySelector(".emr-power-dir" + sel), geo: run.geo[ln.id],
                           p: frameOf(run, "P[" + ln.id + "]") };
    }
    svg.querySelectorAll(".emr-link, .emr-power, .emr-power-dir").forEach((g) => {
      const id = g.getAttribute("data-link");
      g.addEventListener("mousemove", (e) => hover({ link: id }, e));
      g.addEventListener("mouseleave", () => hover(null));
      g.addEventListener("click", () => select({ link: id }));
    });
    svg.querySelectorAll("[data-element]").forEach((g) => {
      const name = g.getAttribute("data-element");
      g.addEventListener("mousemove", (e) => hover({ element: name }, e));
      g.addEventListener("mouseleave", () => hover(null));
      g.addEventListener("click", () => select({ element: name }));
    });
    const slider = $("emr-slider");
    slider.max = String(run.tFrame.length - 1);
    const info = run.info || {};
    $("emr-info").textContent = `${run.graph}: ${info.method || ""}, dt = ${info.dt} s, ` +
      `${run.rows} logged rows, t = ${fmt(run.tFrame[0], "s")} … ${fmt(run.tFrame[run.tFrame.length - 1], "s")}`;
    buildAudit(run);
    legend(run);
    sankey(run);
    closePlots();
    state.k = Math.min(state.k, run.tFrame.length - 1);
    setFrame(state.k);
    document.querySelectorAll("#emr-timeline rect.emr-leg").forEach((r, i) =>
      r.classList.toggle("emr-selected", i === index));
    const sel = $("emr-run-select");
    if (sel) sel.value = String(index);
  }

  function setFrame(k) {
    const run = state.run;
    k = Math.max(0, Math.min(run.tFrame.length - 1, k | 0));
    state.k = k;
    const t = run.tFrame[k];
    $("emr-slider").value = String(k);
    $("emr-time").textContent = "t = " + fmt(t, "s");
    $("emr-audit-t").textContent = "t = " + fmt(t, "s");
    for (const id in run.bands) {
      const b = run.bands[id], p = b.p[k], st = bandStyle(p, run.pmax);
      if (b.path) {
        b.path.setAttribute("stroke-width", st.width.toFixed(2));
        b.path.setAttribute("stroke", st.colour);
        b.path.setAttribute("data-power", String(p));
      }
      if (b.dir && b.geo) {
        const s = 0.6 + st.width / 14, ang = b.geo[2] + (p < 0 ? 180 : 0);
        b.dir.setAttribute("transform", `translate(${b.geo[0]},${b.geo[1]}) rotate(${ang}) scale(${s.toFixed(2)})`);
        b.dir.setAttribute("data-direction", p < 0 ? "upstream" : "downstream");
        b.dir.firstChild.setAttribute("fill", p < 0 ? "#08306b" : "#7f0000");
        b.dir.setAttribute("opacity", st.f < 0.002 ? "0.25" : "1");
      }
    }
    updateAudit(run, k);
    if (state.hover) tipContent();
    for (const pl of state.plots) placeCursor(pl, t);
  }

  // --- energy audit up to t ---------------------------------------------------------------
  const AUDIT_KEYS = ["in", "out", "stored", "lost", "supplied"];
  function buildAudit(run) {
    const body = document.querySelector("#emr-audit tbody");
    body.innerHTML = "";
    run.auditCells = {};
    for (const el of run.audit_order) {
      const tr = document.createElement("tr");
      tr.setAttribute("data-element", el);
      const name = document.createElement("td");
      name.textContent = el;
      tr.appendChild(name);
      run.auditCells[el] = AUDIT_KEYS.map((key) => {
        const td = document.createElement("td");
        td.setAttribute("data-key", key);
        tr.appendChild(td);
        return td;
      });
      tr.addEventListener("click", () => select({ element: el }));
      body.appendChild(tr);
    }
  }
  function updateAudit(run, k) {
    for (const el of run.audit_order) {
      const a = run.auditArr[el], cells = run.auditCells[el];
      for (let j = 0; j < AUDIT_KEYS.length; j++) cells[j].textContent = fmt(a[AUDIT_KEYS[j]][k], "J");
    }
  }

  // --- legend of the power scale -----------------------------------------------------------
  function legend(run) {
    const [scale, unit] = powerUnit(run.pmax);
    const steps = [0.25, 0.5, 1.0];
    let x = 10, parts = [`<text x="10" y="15" font-size="11">power of a link (width ∝ |p|, ` +
      `max ${fmt(run.pmax, "W")}):</text>`];
    x = 10;
    for (const f of steps) {
      const p = f * run.pmax, down = bandStyle(p, run.pmax), up = bandStyle(-p, run.pmax);
      parts.push(`<line x1="${x}" y1="32" x2="${x + 50}" y2="32" stroke="${down.colour}" stroke-width="${down.width}" stroke-opacity="0.7"/>`);
      parts.push(`<line x1="${x}" y1="54" x2="${x + 50}" y2="54" stroke="${up.colour}" stroke-width="${up.width}" stroke-opacity="0.7"/>`);
      parts.push(`<text x="${x + 56}" y="36" font-size="11" class="emr-legend-value">${Number((p / scale).toPrecision(3))} ${unit}</text>`);
      x += 130;
    }
    parts.push(`<text x="${x}" y="36" font-size="11">▶ downstream (positive)</text>`);
    parts.push(`<text x="${x}" y="58" font-size="11">◀ upstream (negative)</text>`);
    $("emr-legend").innerHTML = `<svg xmlns="${SVGNS}" width="${x + 170}" height="66" class="emr-power-legend" ` +
      `data-unit="${unit}">${parts.join("")}</svg>`;
  }

  // --- hover tips ----------------------------------------------------------------------------
  function hover(what, e) {
    state.hover = what;
    const tip = $("emr-tip");
    if (!what) { tip.hidden = true; return; }
    tipContent();
    tip.hidden = false;
    if (e) {
      tip.style.left = Math.min(e.clientX + 14, window.innerWidth - tip.offsetWidth - 4) + "px";
      tip.style.top = (e.clientY + 14) + "px";
    }
  }
  function row(label, value, key) {
    return `<tr><td>${label}</td><td data-key="${key}">${value}</td></tr>`;
  }
  function tipContent() {
    const run = state.run, k = state.k, what = state.hover, tip = $("emr-tip");
    if (what.link) {
      const b = run.bands[what.link];
      if (!b) return;
      const ln = b.link, e = frameOf(run, ln.effort)[k], f = frameOf(run, ln.flow)[k];
      tip.innerHTML = `<strong>${ln.name}</strong> at t = ${fmt(run.tFrame[k], "s")}<table>` +
        row(ln.effort, fmt(e, ln.effort_unit), "effort") + row(ln.flow, fmt(f, ln.flow_unit), "flow") +
        row("power", fmt(b.p[k], "W"), "power") + "</table>";
    } else if (what.element) {
      const el = run.elements.find((x) => x.name === what.element);
      const a = run.auditArr[what.element];
      let rows = "";
      if (a) for (const key of AUDIT_KEYS) rows += row(key, fmt(a[key][k], "J"), key);
      tip.innerHTML = `<strong>${what.element}</strong> (${el ? el.type + ", " + el.kind : ""})<br>` +
        (a ? `energy up to t = ${fmt(run.tFrame[k], "s")}<table>${rows}</table>` : "control level");
    }
  }

  // --- time series ---------------------------------------------------------------------------
  function seriesFor(run, what) {
    if (what.link) {
      const ln = run.bands[what.link].link;
      return { title: "link " + ln.name, names: [ln.effort, ln.flow, "P[" + ln.id + "]"] };
    }
    return { title: what.element, names: (run.plots && run.plots[what.element]) || [] };
  }
  function closePlots() {
    for (const pl of state.plots) pl.u.destroy();
    state.plots = [];
    $("emr-plots").hidden = true;
    $("emr-plots-body").innerHTML = "";
    document.querySelectorAll(".emr-selected").forEach((n) => n.classList.remove("emr-selected"));
    state.selected = null;
  }
  function select(what) {
    const run = state.run;
    closePlots();
    state.selected = what;
    const { title, names } = seriesFor(run, what);
    $("emr-plots-title").textContent = title;
    const mark = what.link ? `.emr-power[data-link="${CSS.escape(what.link)}"]`
      : `[data-element="${CSS.escape(what.element)}"]`;
    document.querySelectorAll(mark).forEach((n) => n.classList.add("emr-selected"));
    const groups = {};
    for (const n of names) {
      if (!(canon(run, n) in run.variables)) continue;
      const u = unitOf(run, n);
      (groups[u] = groups[u] || []).push(n);
    }
    const body = $("emr-plots-body");
    const width = Math.max(300, body.clientWidth || $("emr-left").clientWidth - 20);
    let c = 0;
    for (const unit in groups) {
      const div = document.createElement("div");
      div.className = "emr-plot";
      div.setAttribute("data-unit", unit);
      body.appendChild(div);
      const series = [{ label: "t [s]" }], data = [run.tPlot];
      for (const n of groups[unit].slice(0, 10)) {
        series.push({ label: n, stroke: COLOURS[c++ % COLOURS.length], width: 1.2,
                      value: (u, v) => (v == null ? "—" : fmt(v, unit)) });
        data.push(plotOf(run, n));
      }
      const u = new uPlot({ width: width, height: 170, series: series, legend: { live: true },
        scales: { x: { time: false } },
        // uPlot draws after this call returns: the cursor is placed once its scales are set
        hooks: { draw: [(u) => { if (u.emrPlot) placeCursor(u.emrPlot, state.run.tFrame[state.k]); }] },
        axes: [{ label: "time [s]" }, { label: `[${unit}]`, size: 70 }] }, data, div);
      const cursor = document.createElement("div");
      cursor.className = "emr-cursor";
      u.over.appendChild(cursor);
      const pl = { u: u, cursor: cursor, unit: unit, names: groups[unit] };
      u.emrPlot = pl;
      state.plots.push(pl);
      placeCursor(pl, run.tFrame[state.k]);
    }
    $("emr-plots").hidden = false;
    if (!state.plots.length) $("emr-plots-body").textContent = "no logged variable of " + title;
  }
  function placeCursor(pl, t) {
    const x = pl.u.valToPos(t, "x");
    pl.cursor.style.left = x + "px";
    pl.cursor.style.height = "100%";
    pl.cursor.setAttribute("data-t", String(t));
  }

  // --- energy flows (d3-sankey) ---------------------------------------------------------------
  function sankey(run) {
    const box = $("emr-sankey");
    const nodes = run.sankey.nodes.map((n) => Object.assign({}, n));
    const links = run.sankey.links.map((l) => Object.assign({}, l));
    if (!links.length) { box.textContent = "no energy flowed"; return; }
    const W = 960, H = Math.max(260, 26 * nodes.length);
    let graph;
    try {
      graph = d3.sankey().nodeId((d) => d.id).nodeWidth(12).nodePadding(14)
        .extent([[4, 8], [W - 4, H - 8]])({ nodes: nodes, links: links });
    } catch (err) {
      box.textContent = "energy flows cannot be laid out: " + err.message;
      return;
    }
    const colour = { element: "#ffcc66", loss: "#e45756", store: "#54a24b", reservoir: "#4c78a8" };
    const path = d3.sankeyLinkHorizontal();
    const parts = [];
    for (const l of graph.links) {
      parts.push(`<path class="emr-flow" d="${path(l)}" fill="none" stroke="${colour[l.source.kind] || "#999"}" ` +
        `stroke-opacity="0.45" stroke-width="${Math.max(1, l.width).toFixed(1)}" data-value="${l.value}">` +
        `<title>${l.source.label} → ${l.target.label}: ${fmt(l.value, "J")}</title></path>`);
    }
    for (const n of graph.nodes) {
      const right = n.x0 > W / 2;
      parts.push(`<g class="emr-flow-node" data-node="${n.id}"><rect x="${n.x0}" y="${n.y0}" width="${n.x1 - n.x0}" ` +
        `height="${Math.max(1, n.y1 - n.y0)}" fill="${colour[n.kind] || "#999"}" stroke="#555" stroke-width="0.5">` +
        `<title>${n.label}: ${fmt(n.value, "J")}</title></rect>` +
        // a label where the node is tall enough to carry it (an element's energy on hovering,
        // as for the nodes too short for a label)
        (n.y1 - n.y0 >= 11 ? `<text x="${right ? n.x0 - 4 : n.x1 + 4}" y="${(n.y0 + n.y1) / 2 + 4}" ` +
          `font-size="11" text-anchor="${right ? "end" : "start"}" paint-order="stroke" stroke="#fff" ` +
          `stroke-width="3">${n.kind === "element" ? n.label : n.label + " (" + fmt(n.value, "J") + ")"}</text>` : "") +
        `</g>`);
    }
    box.innerHTML = `<svg xmlns="${SVGNS}" viewBox="0 0 ${W} ${H}" class="emr-sankey">${parts.join("")}</svg>`;
  }

  // --- several runs: a switch, or the legs of a day on a time line ---------------------------
  function runSwitch() {
    const runs = DATA.runs;
    if (runs.length < 2) return;
    if (DATA.timeline) {
      const box = $("emr-timeline");
      box.hidden = false;
      const t0 = Math.min(...runs.map((r) => r.start));
      const t1 = Math.max(...runs.map((r) => r.start + (decode(r.t_frame, Float64Array).slice(-1)[0] -
                                                           decode(r.t_frame, Float64Array)[0])));
      const W = 1000, span = Math.max(t1 - t0, 1e-9);
      let parts = [];
      runs.forEach((r, i) => {
        const tf = decode(r.t_frame, Float64Array), dur = tf[tf.length - 1] - tf[0];
        const x = 4 + (W - 8) * (r.start - t0) / span, w = Math.max(2, (W - 8) * dur / span);
        parts.push(`<rect class="emr-leg" data-run="${i}" x="${x}" y="4" width="${w}" height="22" ` +
          `fill="${COLOURS[i % COLOURS.length]}" fill-opacity="0.75"><title>${r.label}</title></rect>`);
        if (w > 40) parts.push(`<text x="${x + 3}" y="40" font-size="10">${r.label.slice(0, Math.floor(w / 6))}</text>`);
      });
      box.innerHTML = `<svg xmlns="${SVGNS}" viewBox="0 0 ${W} 46" preserveAspectRatio="none">${parts.join("")}</svg>`;
      box.querySelectorAll("rect.emr-leg").forEach((r) =>
        r.addEventListener("click", () => showRun(+r.getAttribute("data-run"))));
    } else {
      const sel = document.createElement("select");
      sel.id = "emr-run-select";
      runs.forEach((r, i) => { const o = document.createElement("option"); o.value = String(i);
        o.textContent = r.label; sel.appendChild(o); });
      sel.addEventListener("change", () => showRun(+sel.value));
      const label = document.createElement("label");
      label.textContent = "run ";
      label.appendChild(sel);
      $("emr-runs").appendChild(label);
    }
  }

  // --- playback -------------------------------------------------------------------------------
  function frameAt(run, t) {
    const a = run.tFrame;
    let lo = 0, hi = a.length - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (a[mid] <= t) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function tick(now) {
    if (!state.playing) return;
    const run = state.run, dt = (now - state.last) / 1000;
    state.last = now;
    state.simT += dt * state.speed;
    const end = run.tFrame[run.tFrame.length - 1];
    if (state.simT >= end) { state.simT = end; setFrame(run.tFrame.length - 1); play(false); return; }
    setFrame(frameAt(run, state.simT));
    requestAnimationFrame(tick);
  }
  function play(on) {
    const run = state.run;
    state.playing = on;
    $("emr-play").innerHTML = on ? "&#10074;&#10074; pause" : "&#9654; play";
    if (on) {
      if (state.k >= run.tFrame.length - 1) state.k = 0;
      state.simT = run.tFrame[state.k];
      state.last = performance.now();
      requestAnimationFrame(tick);
    }
  }

  function init() {
    $("emr-title").textContent = DATA.title;
    document.title = DATA.title + " — EMR view";
    runSwitch();
    $("emr-slider").addEventListener("input", (e) => { setFrame(+e.target.value); });
    $("emr-play").addEventListener("click", () => play(!state.playing));
    $("emr-speed").addEventListener("change", (e) => { state.speed = +e.target.value; });
    $("emr-plots-close").addEventListener("click", closePlots);
    document.addEventListener("keydown", (e) => {
      if (e.target.tagName === "SELECT") return;
      if (e.code === "Space") { e.preventDefault(); play(!state.playing); }
    });
    showRun(0);
    view.timing = { scriptStart: T0, parse: T_PARSE, init: performance.now() - T0 };
    view.readyMs = performance.now();
    view.ready = true;
  }
  view.setFrame = setFrame;
  view.showRun = showRun;
  view.select = select;
  view.state = state;
  view.data = DATA;
  view.frameTime = (k) => state.run.tFrame[k];

  init();
})();
