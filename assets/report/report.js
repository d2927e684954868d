// report.html's script: the prediction profiler, the surface explorer and
// the page's self-check over the data the program wrote into #data. No
// network, no library: SVG for the profiler and the explorer's marks, a
// canvas for its colour map. The polynomials are evaluated exactly as the
// Rust code does (same coding, same term order, same sums), so the self-check
// and a test reading the DOM compare equal numbers, not close ones.
"use strict";

(function () {
  const D = JSON.parse(document.getElementById("data").textContent);
  const F = D.factors;
  const R = D.responses;
  const O = D.objectives;
  const SVG = "http://www.w3.org/2000/svg";
  // The factor values the page shows: the box centre, or the fragment's.
  const current = F.map((f) => 0.5 * (f.low + f.high));
  const messages = document.getElementById("messages");

  window.addEventListener("error", (e) => {
    const p = document.createElement("p");
    p.className = "error";
    p.setAttribute("data-script-error", String(e.message));
    p.textContent = "Script error: " + e.message;
    messages.appendChild(p);
  });

  // ---- numbers ---------------------------------------------------------

  /** Six significant digits, never NaN: "—" where there is no number. */
  function fmt(v) {
    if (typeof v !== "number" || !Number.isFinite(v)) return "—";
    if (v === 0) return "0";
    const a = Math.abs(v);
    if (a >= 1e6 || a < 1e-4) return v.toExponential(4);
    return String(Number(v.toPrecision(6)));
  }

  // ---- the surfaces ----------------------------------------------------

  /** (x − mid)/half per factor: Coding::code. */
  function coded(r, x) {
    return x.map((v, j) => {
      const lo = r.coding[j][0];
      const hi = r.coding[j][1];
      return (v - 0.5 * (lo + hi)) / (0.5 * (hi - lo));
    });
  }

  /** Every term's monomial at coded xc: Term::eval, in the fit's order. */
  function row(r, xc) {
    return r.powers.map((pw) => {
      let v = 1.0;
      for (let j = 0; j < pw.length; j++) {
        for (let k = 0; k < pw[j]; k++) v *= xc[j];
      }
      return v;
    });
  }

  /**
   * The prediction at actual x: value and, where the fit has a residual
   * mean square, the 95 % confidence interval of the mean,
   * ŷ ± t·√(σ̂²·x₀ᵀ(XᵀX)⁻¹x₀) (Analysis::predict_coded).
   */
  function predict(r, x) {
    if (r.kind === "constant") return { value: r.value };
    if (r.kind !== "poly") return null;
    const x0 = row(r, coded(r, x));
    const p = x0.length;
    let value = 0.0;
    for (let i = 0; i < p; i++) value += r.coef[i] * x0[i];
    if (r.mse === null || r.t975 === null) return { value };
    let h = 0.0;
    for (let i = 0; i < p; i++) {
      let s = 0.0;
      for (let j = 0; j < p; j++) s += r.xtx_inv[i * p + j] * x0[j];
      h += x0[i] * s;
    }
    const w = r.t975 * Math.sqrt(r.mse * (0.0 + h));
    return { value, low95: value - w, high95: value + w };
  }

  const byName = new Map(R.map((r) => [r.name, r]));

  function valueOf(name, x) {
    const r = byName.get(name);
    const p = r ? predict(r, x) : null;
    return p ? p.value : NaN;
  }

  // ---- objectives --------------------------------------------------------

  /** Derringer–Suich dᵢ(y) (Desire::d). */
  function desirability(t, y) {
    const ramp = (num, den) => Math.pow(Math.min(Math.max(num / den, 0), 1), t.weight);
    if (t.want === "minimize") return ramp(t.high - y, t.high - t.low);
    if (t.want === "maximize") return ramp(y - t.low, t.high - t.low);
    if (y <= t.target) return ramp(y - t.low, t.target - t.low);
    return ramp(t.high - y, t.high - t.target);
  }

  /** The objective's own value on the surfaces (Σ wᵢrᵢ/sᵢ, or D) and each
   *  desirability term's dᵢ. */
  function objective(o, x) {
    if (o.goal === "minimize") {
      let v = 0;
      for (const t of o.terms) v += (t.weight * valueOf(t.response, x)) / t.scale;
      return { value: v, terms: [] };
    }
    const d = o.terms.map((t) => desirability(t, valueOf(t.response, x)));
    let total = 0;
    let log = 0;
    o.terms.forEach((t, i) => {
      total += t.importance;
      log += t.importance * Math.log(d[i]);
    });
    // D = 1 − cost, as Objective::value computes it from the cost 1 − D.
    return { value: 1 - (1 - Math.exp(log / total)), terms: d };
  }

  /** g = a·x + c·r − b of each constraint (≤ 0 when met). */
  function excesses(o, x) {
    return o.constraints.map((c) => {
      let g = -c.bound;
      c.factors.forEach((a, j) => (g += a * x[j]));
      for (const [name, a] of c.responses) g += a * valueOf(name, x);
      return g;
    });
  }

  /** Whether x meets the constraints, within the optimiser's FEASIBILITY
   *  relative to each constraint's magnitude (the larger of |b| and its left
   *  side at the box centre, as the program wrote it); NaN, a response
   *  without a surface, fails. */
  function feasible(o, x) {
    return excesses(o, x).every((g, k) => g <= D.feasibility * o.constraints[k].scale);
  }

  // ---- the fragment: #tha=16.5&thb=13 --------------------------------------

  function say(text, attr) {
    const p = document.createElement("p");
    p.className = "error";
    p.setAttribute("data-error", attr);
    p.textContent = text;
    messages.appendChild(p);
  }

  /** Sets the current point from the fragment; a name that is no factor, a
   *  value outside its bounds or a part that does not decode is said on the
   *  page, not ignored, and the valid parts still apply. */
  function readFragment() {
    messages.querySelectorAll("[data-error]").forEach((e) => e.remove());
    F.forEach((f, j) => (current[j] = 0.5 * (f.low + f.high)));
    const h = location.hash.replace(/^#/, "");
    if (!h) return;
    for (const part of h.split("&")) {
      if (!part) continue;
      const eq = part.indexOf("=");
      let k;
      let v;
      try {
        k = decodeURIComponent(eq < 0 ? part : part.slice(0, eq));
        v = eq < 0 ? "" : decodeURIComponent(part.slice(eq + 1));
      } catch (e) {
        say(`The link's part "${part}" is not valid percent-encoding; it is ignored.`, "bad-encoding");
        continue;
      }
      const j = F.findIndex((f) => f.name === k);
      if (j < 0) {
        say(`The link names "${k}", which is not a factor (the factors: ${F.map((f) => f.name).join(", ")}).`, "unknown-factor");
        continue;
      }
      const x = v.trim() === "" ? NaN : Number(v);
      if (!Number.isFinite(x)) {
        say(`The link sets ${k} to "${v}", which is not a number.`, "not-a-number");
        continue;
      }
      if (x < F[j].low || x > F[j].high) {
        say(`The link sets ${k} = ${v}, outside its range [${F[j].low}, ${F[j].high}]; ${k} stays at ${current[j]}.`, "out-of-bounds");
        continue;
      }
      current[j] = x;
    }
  }

  function writeFragment() {
    const h = F.map((f, j) => `${encodeURIComponent(f.name)}=${current[j]}`).join("&");
    history.replaceState(null, "", "#" + h);
  }

  // ---- SVG helpers -------------------------------------------------------

  function el(name, attrs, parent) {
    const e = document.createElementNS(SVG, name);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (parent) parent.appendChild(e);
    return e;
  }

  function html(name, attrs, parent, text) {
    const e = document.createElement(name);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }

  const SAMPLES = 61;

  function along(j) {
    const f = F[j];
    return Array.from({ length: SAMPLES }, (_, i) => f.low + ((f.high - f.low) * i) / (SAMPLES - 1));
  }

  function at(j, v) {
    const x = current.slice();
    x[j] = v;
    return x;
  }

  // ---- the profiler ------------------------------------------------------

  const CW = 190;
  const CH = 110;
  const PAD = 6;

  /** One cell: curves (and a band) along factor j, over the row's y range. */
  function cell(svg, j, series, band, yr, shade, labels) {
    svg.textContent = "";
    const f = F[j];
    const sx = (v) => PAD + ((CW - 2 * PAD) * (v - f.low)) / (f.high - f.low);
    const sy = (v) => CH - PAD - ((CH - 2 * PAD) * (v - yr[0])) / (yr[1] - yr[0] || 1);
    el("rect", { x: 0, y: 0, width: CW, height: CH, class: "frame" }, svg);
    const xs = along(j);
    for (const [a, b] of shade) {
      el("rect", { x: sx(a), y: 0, width: Math.max(sx(b) - sx(a), 1), height: CH, class: "infeasible" }, svg);
    }
    if (band) {
      const ok = band.every((p) => Number.isFinite(p[0]) && Number.isFinite(p[1]));
      if (ok) {
        const top = xs.map((v, i) => `${sx(v)},${sy(band[i][1])}`);
        const bottom = xs.map((v, i) => `${sx(v)},${sy(band[i][0])}`).reverse();
        el("polygon", { points: top.concat(bottom).join(" "), class: "band" }, svg);
      }
    }
    for (const [ys, cls] of series) {
      const pts = xs.map((v, i) => [sx(v), sy(ys[i])]).filter((p) => Number.isFinite(p[1]));
      if (pts.length > 1) el("polyline", { points: pts.map((p) => p.join(",")).join(" "), class: cls }, svg);
    }
    el("line", { x1: sx(current[j]), x2: sx(current[j]), y1: 0, y2: CH, class: "now" }, svg);
    if (labels) {
      el("text", { x: 2, y: 9, class: "tick" }, svg).textContent = fmt(yr[1]);
      el("text", { x: 2, y: CH - 2, class: "tick" }, svg).textContent = fmt(yr[0]);
    }
  }

  /** Where along factor j the objective's constraints fail: [a, b] spans. */
  function infeasibleSpans(o, j) {
    if (!o || o.constraints.length === 0) return [];
    const xs = along(j);
    const bad = xs.map((v) => !feasible(o, at(j, v)));
    const spans = [];
    const half = (F[j].high - F[j].low) / (SAMPLES - 1) / 2;
    bad.forEach((b, i) => {
      if (!b) return;
      const a = Math.max(xs[i] - half, F[j].low);
      const e = Math.min(xs[i] + half, F[j].high);
      if (spans.length && Math.abs(spans[spans.length - 1][1] - a) < 1e-12) spans[spans.length - 1][1] = e;
      else spans.push([a, e]);
    });
    return spans;
  }

  function range(values) {
    let lo = Infinity;
    let hi = -Infinity;
    for (const v of values) {
      if (Number.isFinite(v)) {
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
    if (!Number.isFinite(lo)) return [0, 1];
    if (hi === lo) return [lo - (Math.abs(lo) || 1) * 0.01, hi + (Math.abs(hi) || 1) * 0.01];
    const m = 0.05 * (hi - lo);
    return [lo - m, hi + m];
  }

  const profiler = document.getElementById("profiler");
  const readouts = []; // redraws of the readouts

  /** A dragged value on a grid of a thousandth of the factor's range, so
   *  the boxes and the link read 16.53, not 16.530612244897958. */
  function snap(f, v) {
    const step = Math.pow(10, Math.floor(Math.log10((f.high - f.low) / 1000)));
    const x = Math.round(v / step) * step;
    return Math.min(Math.max(Number(x.toPrecision(12)), f.low), f.high);
  }

  /** Sets an attribute to a number's shortest text, or removes it where
   *  there is no number (the page never shows NaN). */
  function number(e, name, v) {
    if (Number.isFinite(v)) e.setAttribute(name, String(v));
    else e.removeAttribute(name);
  }

  function dragging(svg, j) {
    let down = false;
    const set = (e) => {
      const box = svg.getBoundingClientRect();
      const t = (e.clientX - box.left - (PAD * box.width) / CW) / (box.width * (1 - (2 * PAD) / CW));
      const f = F[j];
      current[j] = snap(f, f.low + t * (f.high - f.low));
      update(false);
    };
    svg.addEventListener("pointerdown", (e) => {
      down = true;
      svg.setPointerCapture(e.pointerId);
      set(e);
    });
    svg.addEventListener("pointermove", (e) => down && set(e));
    // The link is written once, when the drag ends: browsers rate-limit
    // history.replaceState (Safari throws after ~100 calls in 10 s).
    const end = () => {
      if (!down) return;
      down = false;
      writeFragment();
    };
    svg.addEventListener("pointerup", end);
    svg.addEventListener("pointercancel", end);
  }

  function responseRow(table, r) {
    const tr = html("tr", {}, table);
    const head = html("th", { class: "rowhead" }, tr);
    html("div", { class: "name" }, head, r.name);
    html("div", { class: "unit" }, head, r.unit);
    const out = html("div", { class: "readout", "data-prediction": r.name }, head);
    const svgs = F.map((_, j) => {
      const td = html("td", {}, tr);
      const svg = el("svg", { viewBox: `0 0 ${CW} ${CH}`, width: CW, height: CH, class: "cell" }, td);
      dragging(svg, j);
      return svg;
    });
    const draw = () => {
      const p = predict(r, current);
      if (!p) {
        out.removeAttribute("data-value");
        out.textContent = `no surface: ${r.error}`;
      } else {
        number(out, "data-value", p.value);
        if (p.low95 !== undefined) {
          number(out, "data-low95", p.low95);
          number(out, "data-high95", p.high95);
          out.textContent = `${fmt(p.value)}  [${fmt(p.low95)}, ${fmt(p.high95)}]`;
        } else {
          out.textContent = `${fmt(p.value)}  (${r.kind === "constant" ? "constant" : "no residual error: no interval"})`;
        }
      }
      if (!p) {
        svgs.forEach((s) => (s.textContent = ""));
        return;
      }
      const curves = F.map((_, j) => along(j).map((v) => predict(r, at(j, v))));
      const all = [];
      curves.forEach((c) => c.forEach((q) => all.push(q.value, q.low95, q.high95)));
      const yr = range(all);
      F.forEach((_, j) => {
        const c = curves[j];
        const band = c[0].low95 === undefined ? null : c.map((q) => [q.low95, q.high95]);
        cell(svgs[j], j, [[c.map((q) => q.value), "curve"]], band, yr, [], j === 0);
      });
    };
    readouts.push(draw);
  }

  function objectiveRow(table, o) {
    const tr = html("tr", { class: "objective" }, table);
    const head = html("th", { class: "rowhead" }, tr);
    html("div", { class: "name" }, head, `${o.name} (${o.sense})`);
    const out = html("div", { class: "readout", "data-objective": o.name }, head);
    const terms = html("div", { class: "terms" }, head);
    const svgs = F.map((_, j) => {
      const td = html("td", {}, tr);
      const svg = el("svg", { viewBox: `0 0 ${CW} ${CH}`, width: CW, height: CH, class: "cell" }, td);
      dragging(svg, j);
      return svg;
    });
    readouts.push(() => {
      const v = objective(o, current);
      const ok = feasible(o, current);
      number(out, "data-value", v.value);
      out.setAttribute("data-feasible", String(ok));
      out.textContent = `${fmt(v.value)}${ok ? "" : "  (breaks a constraint)"}`;
      terms.textContent = "";
      o.terms.forEach((t, i) => {
        if (o.goal === "desirability") {
          const d = html("div", { "data-desirability": t.response }, terms, `d(${t.response}) = ${fmt(v.terms[i])}`);
          number(d, "data-value", v.terms[i]);
        }
      });
      const curves = F.map((_, j) => along(j).map((x) => objective(o, at(j, x))));
      const all = [];
      curves.forEach((c) => c.forEach((q) => all.push(q.value, ...q.terms)));
      const yr = o.goal === "desirability" ? [-0.02, 1.02] : range(all);
      F.forEach((_, j) => {
        const c = curves[j];
        const series = [[c.map((q) => q.value), "curve"]];
        if (o.goal === "desirability") o.terms.forEach((_, i) => series.push([c.map((q) => q.terms[i]), "term"]));
        cell(svgs[j], j, series, null, yr, infeasibleSpans(o, j), j === 0);
      });
    });
  }

  function buildProfiler() {
    const used = R.filter((r) => r.used);
    const other = R.filter((r) => !r.used);
    const table = html("table", { class: "grid" }, profiler);
    const head = html("tr", {}, table);
    html("th", {}, head, "");
    F.forEach((f) => {
      const th = html("th", {}, head);
      html("div", { class: "name" }, th, f.name);
      html("div", { class: "unit" }, th, `${f.key}${f.unit ? ", " + f.unit : ""}`);
      html("div", { class: "unit" }, th, `${f.low} … ${f.high}`);
    });
    used.forEach((r) => responseRow(table, r));
    O.forEach((o) => objectiveRow(table, o));
    if (other.length) {
      const details = html("details", {}, profiler);
      html("summary", {}, details, `${other.length} more responses (not used by an objective)`);
      const t2 = html("table", { class: "grid" }, details);
      other.forEach((r) => responseRow(t2, r));
    }
  }

  // ---- the factor boxes and the presets ------------------------------------

  const boxes = [];

  function buildControls() {
    const c = document.getElementById("controls");
    const row = html("div", { class: "factors" }, c);
    F.forEach((f, j) => {
      const label = html("label", {}, row, `${f.name} `);
      const input = html("input", { type: "number", min: f.low, max: f.high, step: "any", "data-factor": f.name }, label);
      html("span", { class: "unit" }, label, ` ${f.unit || ""} [${f.low}, ${f.high}]`);
      input.addEventListener("change", () => {
        // An empty box (cleared, or a partial number the browser cannot
        // read, which it reports as "") leaves the point where it is:
        // Number("") would be 0.
        if (input.value.trim() === "") {
          input.value = current[j];
          return;
        }
        const x = Number(input.value);
        messages.querySelectorAll("[data-error]").forEach((e) => e.remove());
        if (!Number.isFinite(x) || x < f.low || x > f.high) {
          say(`${f.name} = ${input.value} is outside [${f.low}, ${f.high}]; ${f.name} stays at ${current[j]}.`, "out-of-bounds");
          input.value = current[j];
          return;
        }
        current[j] = x;
        update(true);
      });
      boxes.push(input);
    });
    const presets = html("div", { class: "presets" }, c);
    for (const m of D.marks) {
      const b = html("button", { type: "button", "data-mark": m.name }, presets, `${m.name}${m.kind === "baseline" ? "" : " " + m.kind}`);
      b.addEventListener("click", () => {
        m.x.forEach((v, j) => (current[j] = v));
        update(true);
      });
    }
    const centre = html("button", { type: "button", "data-mark": "centre" }, presets, "box centre");
    centre.addEventListener("click", () => {
      F.forEach((f, j) => (current[j] = 0.5 * (f.low + f.high)));
      update(true);
    });
    const pick = html("select", { "data-points": String(D.points.length) }, presets);
    html("option", { value: "" }, pick, `design point… (${D.points.length}${D.points_note ? ", " + D.points_note : ""})`);
    D.points.forEach((x, i) => html("option", { value: String(i) }, pick, `${i}: ${x.map((v, j) => `${F[j].name}=${v}`).join(", ")}`));
    pick.addEventListener("change", () => {
      if (pick.value === "") return;
      D.points[Number(pick.value)].forEach((v, j) => (current[j] = v));
      pick.value = "";
      update(true);
    });
  }

  // ---- the surface explorer ---------------------------------------------------

  const GRID = 81;
  const SIZE = 360;
  // The map's margins: room for the axes' ticks and names, and for the
  // markers of points on the box's edges.
  const ML = 56;
  const MR = 14;
  const MT = 14;
  const MB = 44;

  function colour(t) {
    // viridis at five stops, linearly between.
    const stops = [
      [68, 1, 84],
      [59, 82, 139],
      [33, 145, 140],
      [94, 201, 98],
      [253, 231, 37],
    ];
    const u = Math.min(Math.max(t, 0), 1) * (stops.length - 1);
    const i = Math.min(Math.floor(u), stops.length - 2);
    const f = u - i;
    return stops[i].map((a, k) => Math.round(a + f * (stops[i + 1][k] - a)));
  }

  /** Line segments of the level set z = c over the grid (marching squares). */
  function contour(z, c, sx, sy) {
    const segs = [];
    const n = GRID;
    const edge = (i0, j0, i1, j1) => {
      const a = z[i0][j0];
      const b = z[i1][j1];
      const t = (c - a) / (b - a);
      return [sx(i0 + t * (i1 - i0)), sy(j0 + t * (j1 - j0))];
    };
    for (let i = 0; i + 1 < n; i++) {
      for (let j = 0; j + 1 < n; j++) {
        const v = [z[i][j], z[i + 1][j], z[i + 1][j + 1], z[i][j + 1]];
        if (!v.every(Number.isFinite)) continue;
        const e = [];
        // edges: bottom (00-10), right (10-11), top (01-11), left (00-01)
        if (v[0] < c !== v[1] < c) e.push(edge(i, j, i + 1, j));
        if (v[1] < c !== v[2] < c) e.push(edge(i + 1, j, i + 1, j + 1));
        if (v[3] < c !== v[2] < c) e.push(edge(i, j + 1, i + 1, j + 1));
        if (v[0] < c !== v[3] < c) e.push(edge(i, j, i, j + 1));
        for (let k = 0; k + 1 < e.length; k += 2) segs.push(`M${e[k][0]},${e[k][1]}L${e[k + 1][0]},${e[k + 1][1]}`);
      }
    }
    return segs.join("");
  }

  let explorerDraw = () => {};

  /** Hatches the cells where `bad` holds on the colour map's canvas (one
   *  clip path and one set of diagonals, not a shape per cell); returns how
   *  many cells it hatched. */
  function hatch(ctx, bad, cellW) {
    let count = 0;
    ctx.save();
    ctx.beginPath();
    for (let i = 0; i < GRID; i++) {
      for (let j = 0; j < GRID; j++) {
        if (!bad[i][j]) continue;
        ctx.rect(i * cellW, SIZE - (j + 1) * cellW, cellW + 0.5, cellW + 0.5);
        count++;
      }
    }
    if (count > 0) {
      ctx.clip();
      ctx.beginPath();
      for (let d = -SIZE; d < SIZE; d += 8) {
        ctx.moveTo(d, SIZE);
        ctx.lineTo(d + SIZE, 0);
      }
      ctx.strokeStyle = "rgba(0, 0, 0, 0.45)";
      ctx.lineWidth = 2;
      ctx.stroke();
    }
    ctx.restore();
    return count;
  }

  function buildExplorer() {
    const host = document.getElementById("explorer");
    if (F.length < 2) {
      html("p", {}, host, "One factor: the profiler above is the whole surface.");
      return;
    }
    const menus = html("div", { class: "menus" }, host);
    const pickX = html("select", { "data-axis": "x" }, html("label", {}, menus, "x "));
    const pickY = html("select", { "data-axis": "y" }, html("label", {}, menus, " y "));
    const pickR = html("select", { "data-axis": "response" }, html("label", {}, menus, " response "));
    const pickO = html("select", { "data-axis": "constraints" }, html("label", {}, menus, " hatch where breaking "));
    F.forEach((f, j) => {
      html("option", { value: j }, pickX, f.name);
      html("option", { value: j }, pickY, f.name);
    });
    pickY.value = "1";
    R.filter((r) => r.kind !== "none").forEach((r) => html("option", { value: r.name }, pickR, r.name));
    html("option", { value: "" }, pickO, "no objective");
    O.forEach((o) => html("option", { value: o.name }, pickO, o.name));
    const withConstraints = O.find((o) => o.constraints.length > 0);
    if (withConstraints) pickO.value = withConstraints.name;
    const firstUsed = R.find((r) => r.used && r.kind !== "none");
    if (firstUsed) pickR.value = firstUsed.name;
    const W = ML + SIZE + MR;
    const H = MT + SIZE + MB;
    // Sizes through the CSSOM, not `style` attributes, which the page's
    // Content-Security-Policy refuses.
    const wrap = html("div", { class: "map" }, host);
    Object.assign(wrap.style, { width: `${W}px`, height: `${H}px` });
    const canvas = html("canvas", { width: SIZE, height: SIZE }, wrap);
    Object.assign(canvas.style, { left: `${ML}px`, top: `${MT}px` });
    const outer = el("svg", { viewBox: `0 0 ${W} ${H}`, width: W, height: H, class: "overlay" }, wrap);
    const axes = el("g", {}, outer);
    const svg = el("g", { transform: `translate(${ML},${MT})` }, outer);
    const legend = html("div", { class: "legend" }, host);
    [pickX, pickY, pickR, pickO].forEach((s) => s.addEventListener("change", () => explorerDraw()));
    outer.addEventListener("click", (e) => {
      const box = outer.getBoundingClientRect();
      const jx = Number(pickX.value);
      const jy = Number(pickY.value);
      const u = ((e.clientX - box.left) * (W / box.width) - ML) / SIZE;
      const v = 1 - ((e.clientY - box.top) * (H / box.height) - MT) / SIZE;
      if (u < 0 || u > 1 || v < 0 || v > 1) return;
      current[jx] = snap(F[jx], F[jx].low + u * (F[jx].high - F[jx].low));
      current[jy] = snap(F[jy], F[jy].low + v * (F[jy].high - F[jy].low));
      update(true);
    });

    explorerDraw = () => {
      const jx = Number(pickX.value);
      const jy = Number(pickY.value);
      const r = byName.get(pickR.value);
      const o = O.find((q) => q.name === pickO.value);
      svg.textContent = "";
      axes.textContent = "";
      const ctx = canvas.getContext("2d");
      ctx.clearRect(0, 0, SIZE, SIZE);
      if (!r || jx === jy) {
        legend.textContent = jx === jy ? "Pick two different factors." : "No response with a surface.";
        return;
      }
      const fx = F[jx];
      const fy = F[jy];
      const gx = (i) => fx.low + ((fx.high - fx.low) * i) / (GRID - 1);
      const gy = (j) => fy.low + ((fy.high - fy.low) * j) / (GRID - 1);
      const z = [];
      const bad = [];
      for (let i = 0; i < GRID; i++) {
        z.push([]);
        bad.push([]);
        for (let j = 0; j < GRID; j++) {
          const x = current.slice();
          x[jx] = gx(i);
          x[jy] = gy(j);
          z[i].push(predict(r, x).value);
          bad[i].push(o ? !feasible(o, x) : false);
        }
      }
      const [lo, hi] = range(z.flat());
      const cellW = SIZE / GRID;
      for (let i = 0; i < GRID; i++) {
        for (let j = 0; j < GRID; j++) {
          const [cr, cg, cb] = colour((z[i][j] - lo) / (hi - lo));
          ctx.fillStyle = `rgb(${cr},${cg},${cb})`;
          ctx.fillRect(i * cellW, SIZE - (j + 1) * cellW, cellW + 0.5, cellW + 0.5);
        }
      }
      canvas.setAttribute("data-hatched", String(hatch(ctx, bad, cellW)));
      const sx = (i) => (i + 0.5) * cellW;
      const sy = (j) => SIZE - (j + 0.5) * cellW;
      for (let k = 1; k < 10; k++) {
        const c = lo + ((hi - lo) * k) / 10;
        el("path", { d: contour(z, c, sx, sy), class: "iso" }, svg);
      }
      const px = (v) => ((v - fx.low) / (fx.high - fx.low)) * SIZE;
      const py = (v) => SIZE - ((v - fy.low) / (fy.high - fy.low)) * SIZE;
      // The design points, their simulated values on hover.
      (r.data || []).forEach(([x, y]) => {
        const c = el("circle", { cx: px(x[jx]), cy: py(x[jy]), r: 4, class: "design" }, svg);
        el("title", {}, c).textContent = `${F.map((f, j) => `${f.name}=${x[j]}`).join(", ")}: ${r.name} simulated ${fmt(y)}`;
      });
      for (const m of D.marks) {
        const g = el("g", { class: `mark ${m.kind}` }, svg);
        const cx = px(m.x[jx]);
        const cy = py(m.x[jy]);
        if (m.kind === "baseline") el("rect", { x: cx - 5, y: cy - 5, width: 10, height: 10 }, g);
        else el("polygon", { points: `${cx},${cy - 7} ${cx + 6},${cy + 5} ${cx - 6},${cy + 5}` }, g);
        el("title", {}, g).textContent = `${m.name} (${m.kind}): ${F.map((f, j) => `${f.name}=${fmt(m.x[j])}`).join(", ")}`;
      }
      el("circle", { cx: px(current[jx]), cy: py(current[jy]), r: 6, class: "current" }, svg);
      // The axes: the ends and the middle of each factor's range.
      for (const t of [0, 0.5, 1]) {
        const vx = fx.low + t * (fx.high - fx.low);
        const vy = fy.low + t * (fy.high - fy.low);
        el("text", { x: ML + t * SIZE, y: MT + SIZE + 16, class: "tick", "text-anchor": "middle" }, axes).textContent = fmt(vx);
        el("text", { x: ML - 6, y: MT + (1 - t) * SIZE + 4, class: "tick", "text-anchor": "end" }, axes).textContent = fmt(vy);
      }
      el("text", { x: ML + SIZE / 2, y: MT + SIZE + 36, class: "axis", "text-anchor": "middle" }, axes).textContent = `${fx.name}${fx.unit ? " (" + fx.unit + ")" : ""}`;
      el("text", { x: 14, y: MT + SIZE / 2, class: "axis", "text-anchor": "middle", transform: `rotate(-90 14 ${MT + SIZE / 2})` }, axes).textContent = `${fy.name}${fy.unit ? " (" + fy.unit + ")" : ""}`;
      const fixed = F.map((f, j) => (j === jx || j === jy ? null : `${f.name} = ${fmt(current[j])}`)).filter((s) => s);
      legend.textContent = `${r.name} (${r.unit}) from ${fmt(lo)} (dark) to ${fmt(hi)} (light), nine contours between; ${fx.name} ${fx.low}…${fx.high} across, ${fy.name} ${fy.low}…${fy.high} up${fixed.length ? "; " + fixed.join(", ") : ""}${o && o.constraints.length ? `; hatched: ${o.name}'s constraints broken` : ""}. Circles: design points; triangles: optima; square: baseline; ring: the current point.`;
    };
  }

  // ---- the self-check -----------------------------------------------------------

  /** Evaluates the page's polynomials at every design point the program
   *  wrote a prediction for, and its objectives and their feasibility at
   *  every marked point (the optima, the baseline); the worst relative
   *  difference goes to #selfcheck, and a feasibility the page judges
   *  otherwise fails it. */
  function selfCheck() {
    let worst = 0;
    let where = "";
    let count = 0;
    const rel = (a, b) => (a === b ? 0 : Math.abs(a - b) / Math.max(Math.abs(b), Number.MIN_VALUE));
    for (const m of D.marks) {
      for (const o of O) {
        const want = m.objectives[o.name];
        const got = objective(o, m.x).value;
        const e = want.value === null ? (Number.isFinite(got) ? Infinity : 0) : Number.isFinite(got) ? rel(got, want.value) : Infinity;
        const agrees = feasible(o, m.x) === want.feasible;
        count += 2;
        if (!(e <= worst) || !agrees) {
          worst = agrees ? e : Infinity;
          where = `${o.name} at ${m.name} (${m.kind})${agrees ? "" : ": feasibility differs"}`;
        }
      }
    }
    for (const r of R) {
      for (const c of r.check || []) {
        const p = predict(r, c.x);
        const pairs = [[p ? p.value : NaN, c.value]];
        if (c.low95 !== undefined) pairs.push([p ? p.low95 : NaN, c.low95], [p ? p.high95 : NaN, c.high95]);
        for (const [a, b] of pairs) {
          const e = Number.isFinite(a) ? rel(a, b) : Infinity;
          count++;
          if (!(e <= worst)) {
            worst = e;
            where = `${r.name} at (${c.x.join(", ")})`;
          }
        }
      }
    }
    const s = document.getElementById("selfcheck");
    const ok = worst <= D.selfcheck_tolerance;
    s.setAttribute("data-ok", String(ok));
    s.setAttribute("data-worst", String(worst));
    s.setAttribute("data-count", String(count));
    s.className = ok ? "pass" : "fail";
    s.textContent = ok
      ? `Self-check passed: the page's polynomials and objectives reproduce the program's ${count} predictions at the design points and objective values and feasibilities at the marked points (worst relative difference ${worst.toExponential(1)}).`
      : `Self-check FAILED: the page's numbers differ from the program's by ${worst.toExponential(3)} relative (${where}). Do not trust this page's numbers.`;
  }

  // ---- the whole page ----------------------------------------------------------

  function update(fromUser) {
    boxes.forEach((b, j) => {
      b.value = String(current[j]);
      b.setAttribute("value", String(current[j]));
    });
    readouts.forEach((f) => f());
    explorerDraw();
    if (fromUser) writeFragment();
  }

  buildControls();
  buildProfiler();
  buildExplorer();
  readFragment();
  update(false);
  selfCheck();
  window.addEventListener("hashchange", () => {
    readFragment();
    update(false);
  });
})();
