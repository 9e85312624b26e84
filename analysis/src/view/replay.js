// The replay page's script: decodes the trace the page carries (see
// analysis/src/view/replay.rs for the format), places every robot by
// interpolating the trace's own segments at the current time, draws the
// arena, the panels and the F(t) chart, and runs the controls.
//
// window.replay exposes the page's state to tests and to the console:
// seek(t), play(), pause(), shown() (what the last frame drew), frames...
"use strict";
(function () {
  // ---------------------------------------------------------------- data
  const D = JSON.parse(document.getElementById("replay-data").textContent);
  const H = D.header;
  const N = H.n_robots;
  const L = H.arena_side;
  const R = H.robot_radius;
  const T_END = H.duration;
  const STATES = D.states;
  const COLORS = {
    wait: "#0072B2",
    search: "#E69F00",
    capture: "#CC79A7",
    delivery: "#009E73",
    return: "#D55E00",
    deposit: "#56B4E9",
  };
  const STATE_COLOR = STATES.map((s) => COLORS[s] || "#777777");
  const WAIT = STATES.indexOf("wait");

  const perTime = Math.round(1 / D.units.time);
  const perLength = Math.round(1 / D.units.length);
  const perAngle = Math.round(1 / D.units.angle);
  const perFood = Math.round(1 / D.units.food);

  // Running sums of a difference-coded integer column, then scaled.
  function integrate(deltas, per) {
    const out = new Float64Array(deltas.length);
    let acc = 0;
    for (let i = 0; i < deltas.length; i++) {
      acc += deltas[i];
      out[i] = acc / per;
    }
    return out;
  }
  function scaled(values, per) {
    const out = new Float64Array(values.length);
    for (let i = 0; i < values.length; i++) out[i] = values[i] / per;
    return out;
  }
  // Index of the first entry greater than t in a sorted array.
  function upperBound(a, t, lo, hi) {
    lo = lo === undefined ? 0 : lo;
    hi = hi === undefined ? a.length : hi;
    while (lo < hi) {
      const m = (lo + hi) >> 1;
      if (a[m] <= t) lo = m + 1;
      else hi = m;
    }
    return lo;
  }

  // Robots: row k of robot i (offset[i] <= k < offset[i + 1]) starts a
  // segment at time RT[k], position (RX, RY)[k], heading RH[k] turning at
  // RW[k] rad/s, in state RS[k]; the robot's last row is where it ends.
  const OFF = Int32Array.from(D.robots.offset);
  const RT = integrate(D.robots.t, perTime);
  const RX = integrate(D.robots.x, perLength);
  const RY = integrate(D.robots.y, perLength);
  const RH = integrate(D.robots.heading, perAngle);
  const RW = scaled(D.robots.omega, perAngle);
  const RS = Uint8Array.from(D.robots.state);
  const EXPONENT = D.robots.n || null;
  const THETA0 = D.robots.theta0 || null;

  // The segment robot i is in at t: the last one starting at or before t
  // (a zero-length segment is passed over by the one that follows it).
  function segmentAt(i, t) {
    let a = OFF[i];
    let b = OFF[i + 1] - 2;
    while (a < b) {
      const m = (a + b + 1) >> 1;
      if (RT[m] <= t) a = m;
      else b = m - 1;
    }
    return a;
  }

  // Where robot i is at t, written into out[0..3] = x, y, heading, state.
  function place(i, t, out) {
    const k = segmentAt(i, t);
    const t0 = RT[k];
    const t1 = RT[k + 1];
    const tc = Math.min(Math.max(t, t0), t1);
    const f = t1 > t0 ? (tc - t0) / (t1 - t0) : 0;
    out[0] = RX[k] + (RX[k + 1] - RX[k]) * f;
    out[1] = RY[k] + (RY[k + 1] - RY[k]) * f;
    out[2] = RH[k] + RW[k] * (tc - t0);
    out[3] = RS[k];
    return k;
  }

  // Events, in time order.
  const EV = D.events;
  const ET = integrate(EV.t, perTime);
  const EK = Uint8Array.from(EV.kind);
  const ER = Int32Array.from(EV.robot);
  const EO = Float64Array.from(EV.other);
  const KIND_AVOID = EV.kinds.indexOf("avoid");
  const KIND_DEPOSIT = EV.kinds.indexOf("deposit");

  function timesOf(kind) {
    const out = [];
    for (let j = 0; j < ET.length; j++) if (EK[j] === kind) out.push(j);
    return out;
  }
  const avoidIdx = timesOf(KIND_AVOID);
  const AVOID_T = Float64Array.from(avoidIdx, (j) => ET[j]);
  const AVOID_R = Int32Array.from(avoidIdx, (j) => ER[j]);
  const DEPOSIT_T = Float64Array.from(timesOf(KIND_DEPOSIT), (j) => ET[j]);
  // Where each avoidance happened (its robot's position at that instant).
  const AVOID_X = new Float64Array(AVOID_T.length);
  const AVOID_Y = new Float64Array(AVOID_T.length);
  {
    const p = new Float64Array(4);
    for (let a = 0; a < AVOID_T.length; a++) {
      if (AVOID_R[a] < 0) continue;
      place(AVOID_R[a], AVOID_T[a], p);
      AVOID_X[a] = p[0];
      AVOID_Y[a] = p[1];
    }
  }
  // Each robot's avoidance times, grouped by robot.
  function groupByRobot(robots, times) {
    const start = new Int32Array(N + 1);
    for (let a = 0; a < robots.length; a++) if (robots[a] >= 0) start[robots[a] + 1]++;
    for (let i = 0; i < N; i++) start[i + 1] += start[i];
    const fill = start.slice(0, N);
    const t = new Float64Array(robots.length);
    const order = new Int32Array(robots.length);
    for (let a = 0; a < robots.length; a++) {
      const r = robots[a];
      if (r < 0) continue;
      order[fill[r]] = a;
      t[fill[r]++] = times[a];
    }
    return { start, t, order };
  }
  const AVOIDS_BY_ROBOT = groupByRobot(AVOID_R, AVOID_T);

  // Food items: shown from t_spawn until t_taken.
  const FOOD_X = scaled(D.food.x, perLength);
  const FOOD_Y = scaled(D.food.y, perLength);
  const FOOD_SPAWN = scaled(D.food.t_spawn, perTime);
  const FOOD_TAKEN = Float64Array.from(D.food.t_taken, (v) => (v < 0 ? Infinity : v / perTime));

  // F(t): breakpoints, and the slope after each one.
  const LEDGER = D.ledger;
  const ROBOT_RATE = LEDGER.robot_cost_per_step / LEDGER.control_period;
  const SWARM_RATE = LEDGER.swarm_cost_per_step / LEDGER.control_period;
  const FL_T = integrate(D.food_level.t, perTime);
  const FL_F = scaled(D.food_level.f, perFood);
  const FL_A = Int32Array.from(D.food_level.active);
  function foodAt(t) {
    const k = Math.max(0, upperBound(FL_T, t) - 1);
    return FL_F[k] - ((ROBOT_RATE * FL_A[k] + SWARM_RATE) * (t - FL_T[k])) / LEDGER.food_energy;
  }

  // RTSM's m (eq. 5): reports since the last T3 window.
  const M_T = D.rtsm_m ? integrate(D.rtsm_m.t, perTime) : null;
  const M_V = D.rtsm_m ? D.rtsm_m.value : null;
  function rtsmM(t) {
    return M_V[Math.max(0, upperBound(M_T, t) - 1)];
  }
  // Per-robot threshold changes (ARTM).
  const TC = D.theta_changes;
  const THETA_BY_ROBOT = groupByRobot(TC.robot, scaled(TC.t, perTime));
  function ownTheta(i, t) {
    const g = THETA_BY_ROBOT;
    const j = upperBound(g.t, t, g.start[i], g.start[i + 1]) - 1;
    if (j >= g.start[i]) return TC.theta[g.order[j]];
    return THETA0 ? THETA0[i] : null;
  }

  // Every instant something happens: a segment starts, an event is applied.
  const INSTANTS = (function () {
    const all = new Float64Array(RT.length + ET.length);
    all.set(RT, 0);
    all.set(ET, RT.length);
    all.sort();
    const out = [];
    for (let j = 0; j < all.length; j++) {
      if (out.length === 0 || all[j] > out[out.length - 1]) out.push(all[j]);
    }
    return Float64Array.from(out);
  })();
  const SAME_INSTANT = 0.5 / perTime;

  // ---------------------------------------------------------- the frame
  const state = {
    t: 0,
    playing: false,
    speed: 10,
    selected: -1,
    trails: false,
    trailLength: 30,
    dirty: true,
    frames: 0,
    drawMs: 0,
  };
  // What the last frame showed.
  const PX = new Float64Array(N);
  const PY = new Float64Array(N);
  const PH = new Float64Array(N);
  const PS = new Uint8Array(N);
  const PK = new Int32Array(N);
  const COUNTS = new Int32Array(STATES.length);
  let shownT = 0;

  function computeAt(t) {
    const p = new Float64Array(4);
    COUNTS.fill(0);
    for (let i = 0; i < N; i++) {
      PK[i] = place(i, t, p);
      PX[i] = p[0];
      PY[i] = p[1];
      PH[i] = p[2];
      PS[i] = p[3];
      COUNTS[p[3]]++;
    }
    shownT = t;
  }

  // ----------------------------------------------------- arena drawing
  const arena = document.getElementById("arena");
  const ctx = arena.getContext("2d");
  const view = { scale: 1, ox: 0, oy: 0, fitted: false };
  let dpr = 1;

  function resizeArena() {
    dpr = window.devicePixelRatio || 1;
    const w = Math.max(100, Math.round(arena.clientWidth * dpr));
    const h = Math.max(100, Math.round(arena.clientHeight * dpr));
    if (arena.width !== w || arena.height !== h) {
      arena.width = w;
      arena.height = h;
      fit();
    }
  }
  function fit() {
    const w = arena.width;
    const h = arena.height;
    view.scale = (Math.min(w, h) * 0.96) / L;
    view.ox = (w - L * view.scale) / 2;
    view.oy = h - (h - L * view.scale) / 2;
    state.dirty = true;
  }
  const sx = (x) => view.ox + x * view.scale;
  const sy = (y) => view.oy - y * view.scale;

  // Discs and rings are drawn once into small pictures and stamped: far
  // cheaper than a path per robot when there are thousands.
  const sprites = new Map();
  function sprite(radius, fill, stroke, width) {
    const key = radius.toFixed(2) + fill + stroke + width;
    let sp = sprites.get(key);
    if (sp) return sp;
    if (sprites.size > 200) sprites.clear();
    const half = Math.ceil(radius + width + 1);
    const c = document.createElement("canvas");
    c.width = 2 * half;
    c.height = 2 * half;
    const g = c.getContext("2d");
    g.beginPath();
    g.arc(half, half, radius, 0, 2 * Math.PI);
    if (fill) {
      g.fillStyle = fill;
      g.fill();
    }
    if (stroke) {
      g.lineWidth = fill ? Math.max(1, width / 1.5) : width;
      g.strokeStyle = stroke;
      g.stroke();
    }
    sp = { canvas: c, half };
    sprites.set(key, sp);
    return sp;
  }
  // (at whole pixels: a picture drawn between pixels is resampled, which
  // costs more than the rest of the frame; positions themselves stay exact)
  function stamp(sp, x, y) {
    ctx.drawImage(sp.canvas, Math.round(x) - sp.half, Math.round(y) - sp.half);
  }

  function drawArena(t) {
    const w = arena.width;
    const h = arena.height;
    const s = view.scale;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#eef1f4";
    ctx.fillRect(0, 0, w, h);
    // The floor and its walls.
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(sx(0), sy(L), L * s, L * s);
    ctx.lineWidth = Math.max(2, 2 * dpr);
    ctx.strokeStyle = "#2b3138";
    ctx.strokeRect(sx(0), sy(L), L * s, L * s);
    // The nest.
    ctx.beginPath();
    ctx.arc(sx(H.nest_center[0]), sy(H.nest_center[1]), H.nest_radius * s, 0, 2 * Math.PI);
    ctx.fillStyle = "#f1e9d6";
    ctx.fill();
    ctx.lineWidth = dpr;
    ctx.strokeStyle = "#b9a77a";
    ctx.stroke();

    // How long (simulated seconds) an avoidance or a new item stays marked:
    // about a quarter of a second on screen, between 0.5 and 2 s.
    const flash = Math.min(2, Math.max(0.5, 0.25 * state.speed));
    // Food: present items; a ring on the ones that have just appeared.
    const fr = Math.max(H.food_radius * s, 1.2 * dpr);
    const food = sprite(fr, fr >= 3 * dpr ? "#F0E442" : "#d8c300", fr >= 3 * dpr ? "#8a7d00" : null, dpr);
    const fresh = sprite(2.5 * fr, null, "rgba(138, 125, 0, 0.6)", dpr);
    const taken = sprite(2.5 * fr, null, "rgba(0, 158, 115, 0.8)", 1.5 * dpr);
    const lastSpawned = upperBound(FOOD_SPAWN, t);
    const freshFrom = upperBound(FOOD_SPAWN, t - flash);
    for (let j = 0; j < lastSpawned; j++) {
      if (FOOD_TAKEN[j] <= t) {
        if (FOOD_TAKEN[j] > t - flash) stamp(taken, sx(FOOD_X[j]), sy(FOOD_Y[j]));
        continue;
      }
      const x = sx(FOOD_X[j]);
      const y = sy(FOOD_Y[j]);
      stamp(food, x, y);
      if (j >= freshFrom && FOOD_SPAWN[j] > 0) stamp(fresh, x, y);
    }

    if (state.trails) drawTrails(t);

    // Robots: discs of their true radius, by state; then headings.
    const rr = Math.max(R * s, 1.5 * dpr);
    const outline = rr >= 4 * dpr ? "rgba(0, 0, 0, 0.55)" : null;
    const discs = STATE_COLOR.map((c) => sprite(rr, c, outline, dpr));
    for (let i = 0; i < N; i++) stamp(discs[PS[i]], sx(PX[i]), sy(PY[i]));
    if (rr >= 2.5 * dpr) {
      ctx.beginPath();
      for (let i = 0; i < N; i++) {
        const x = sx(PX[i]);
        const y = sy(PY[i]);
        ctx.moveTo(x, y);
        ctx.lineTo(x + rr * Math.cos(PH[i]), y - rr * Math.sin(PH[i]));
      }
      ctx.lineWidth = Math.max(1, rr / 5);
      ctx.strokeStyle = "#111111";
      ctx.stroke();
    }

    // Avoidances: a red ring where each one happened, widening and fading
    // (four ages, one picture each).
    const rings = [0, 1, 2, 3].map((g) =>
      sprite(rr * (1.4 + g / 4), null, "rgba(214, 39, 40, " + (1 - g / 4) + ")", 2 * dpr)
    );
    const first = upperBound(AVOID_T, t - flash);
    const last = upperBound(AVOID_T, t);
    for (let a = first; a < last; a++) {
      const age = Math.min(3, Math.floor(((t - AVOID_T[a]) / flash) * 4));
      stamp(rings[age], sx(AVOID_X[a]), sy(AVOID_Y[a]));
    }

    // The selected robot.
    if (state.selected >= 0) {
      const i = state.selected;
      ctx.beginPath();
      ctx.arc(sx(PX[i]), sy(PY[i]), rr + 4 * dpr, 0, 2 * Math.PI);
      ctx.lineWidth = 2 * dpr;
      ctx.strokeStyle = "#0b5fa5";
      ctx.stroke();
      ctx.font = 12 * dpr + "px sans-serif";
      ctx.fillStyle = "#0b5fa5";
      ctx.fillText(String(i), sx(PX[i]) + rr + 6 * dpr, sy(PY[i]) - rr - 4 * dpr);
    }
    ctx.font = 13 * dpr + "px sans-serif";
    ctx.fillStyle = "#2b3138";
    ctx.fillText("t = " + t.toFixed(2) + " s   " + fmtSpeed(state.speed), 8 * dpr, 18 * dpr);
  }

  // Each robot's path over the last trailLength seconds, from its
  // segments' own corners (at most 64 corners a robot: the trail, not the
  // motion, is thinned).
  function drawTrails(t) {
    const from = Math.max(0, t - state.trailLength);
    const p = new Float64Array(4);
    ctx.beginPath();
    for (let i = 0; i < N; i++) {
      if (i === state.selected) continue;
      const k0 = segmentAt(i, from);
      const k1 = PK[i];
      place(i, from, p);
      ctx.moveTo(sx(p[0]), sy(p[1]));
      const step = Math.max(1, Math.ceil((k1 - k0) / 64));
      for (let k = k0 + 1; k <= k1; k += step) ctx.lineTo(sx(RX[k]), sy(RY[k]));
      ctx.lineTo(sx(PX[i]), sy(PY[i]));
    }
    ctx.lineWidth = dpr;
    ctx.strokeStyle = "rgba(60, 60, 60, 0.35)";
    ctx.stroke();
    if (state.selected >= 0) {
      const i = state.selected;
      ctx.beginPath();
      place(i, from, p);
      ctx.moveTo(sx(p[0]), sy(p[1]));
      for (let k = segmentAt(i, from) + 1; k <= PK[i]; k++) ctx.lineTo(sx(RX[k]), sy(RY[k]));
      ctx.lineTo(sx(PX[i]), sy(PY[i]));
      ctx.lineWidth = 2 * dpr;
      ctx.strokeStyle = "rgba(11, 95, 165, 0.8)";
      ctx.stroke();
    }
  }

  // ------------------------------------------------------------ chart
  const chart = document.getElementById("chart");
  const cctx = chart.getContext("2d");
  let chartBackground = null;
  const chartBox = { left: 34, right: 8, top: 8, bottom: 18, lo: 0, hi: 1 };

  function chartX(t) {
    const w = chart.width / dpr - chartBox.left - chartBox.right;
    return (chartBox.left + (t / T_END) * w) * dpr;
  }
  function chartY(f) {
    const h = chart.height / dpr - chartBox.top - chartBox.bottom;
    return (chartBox.top + (1 - (f - chartBox.lo) / (chartBox.hi - chartBox.lo)) * h) * dpr;
  }

  function drawChartBackground() {
    const w = Math.max(100, Math.round(chart.clientWidth * dpr));
    const h = Math.max(60, Math.round(chart.clientHeight * dpr));
    chart.width = w;
    chart.height = h;
    let lo = Math.min(0, LEDGER.desired_food);
    let hi = Math.max(LEDGER.buffer_food, LEDGER.desired_food);
    for (let k = 0; k < FL_F.length; k++) {
      lo = Math.min(lo, FL_F[k]);
      hi = Math.max(hi, FL_F[k]);
    }
    lo = Math.min(lo, foodAt(T_END));
    const pad = 0.05 * (hi - lo || 1);
    chartBox.lo = lo - pad;
    chartBox.hi = hi + pad;
    const off = document.createElement("canvas");
    off.width = w;
    off.height = h;
    const g = off.getContext("2d");
    g.fillStyle = "#ffffff";
    g.fillRect(0, 0, w, h);
    g.font = 10 * dpr + "px sans-serif";
    g.fillStyle = "#5d6873";
    g.fillText(chartBox.hi.toFixed(0), 2 * dpr, chartY(chartBox.hi) + 9 * dpr);
    g.fillText(chartBox.lo.toFixed(0), 2 * dpr, chartY(chartBox.lo));
    g.fillText("0", chartX(0), h - 4 * dpr);
    g.fillText(T_END.toFixed(0) + " s", chartX(T_END) - 34 * dpr, h - 4 * dpr);
    // F_d and the buffer.
    // (label above the higher line, below the lower one)
    const marks = [
      [LEDGER.desired_food, "#009E73", "F_d " + LEDGER.desired_food, 10],
      [LEDGER.buffer_food, "#D55E00", "buffer " + LEDGER.buffer_food, -3],
    ];
    g.setLineDash([4 * dpr, 3 * dpr]);
    g.lineWidth = dpr;
    for (const [f, color, label, dy] of marks) {
      g.strokeStyle = color;
      g.beginPath();
      g.moveTo(chartX(0), chartY(f));
      g.lineTo(chartX(T_END), chartY(f));
      g.stroke();
      g.fillStyle = color;
      g.fillText(label, chartX(0) + 4 * dpr, chartY(f) + dy * dpr);
    }
    g.setLineDash([]);
    // F(t): piecewise linear between breakpoints, jumps at deposits and
    // avoidances; thinned to a min-max envelope per pixel when dense.
    g.strokeStyle = "#1d232a";
    g.lineWidth = dpr;
    g.beginPath();
    const columns = w;
    if (FL_T.length < 4 * columns) {
      g.moveTo(chartX(0), chartY(FL_F[0]));
      for (let k = 0; k < FL_T.length; k++) {
        const t1 = k + 1 < FL_T.length ? FL_T[k + 1] : T_END;
        g.lineTo(chartX(FL_T[k]), chartY(FL_F[k]));
        g.lineTo(chartX(t1), chartY(foodAt(t1 - 1e-9)));
      }
    } else {
      let k = 0;
      for (let c = 0; c < columns; c++) {
        const ta = (c / columns) * T_END;
        const tb = ((c + 1) / columns) * T_END;
        let a = foodAt(ta);
        let b = a;
        while (k < FL_T.length && FL_T[k] < tb) {
          a = Math.min(a, FL_F[k]);
          b = Math.max(b, FL_F[k]);
          k++;
        }
        const end = foodAt(tb);
        a = Math.min(a, end);
        b = Math.max(b, end);
        g.moveTo(chartX(ta), chartY(a));
        g.lineTo(chartX(ta), chartY(b) - 0.5);
      }
    }
    g.stroke();
    chartBackground = off;
  }

  function drawChart(t, f) {
    if (!chartBackground) drawChartBackground();
    cctx.setTransform(1, 0, 0, 1, 0, 0);
    cctx.drawImage(chartBackground, 0, 0);
    cctx.strokeStyle = "#0b5fa5";
    cctx.lineWidth = dpr;
    cctx.beginPath();
    cctx.moveTo(chartX(t), chartY(chartBox.hi));
    cctx.lineTo(chartX(t), chartY(chartBox.lo));
    cctx.stroke();
    cctx.beginPath();
    cctx.arc(chartX(t), chartY(f), 3 * dpr, 0, 2 * Math.PI);
    cctx.fillStyle = "#0b5fa5";
    cctx.fill();
  }

  // ------------------------------------------------------------ panels
  const $ = (id) => document.getElementById(id);
  function show(id, value, text) {
    const el = $(id);
    el.dataset.value = String(value);
    el.textContent = text;
  }
  const countCells = [];
  {
    const table = $("counts");
    STATES.forEach((s, c) => {
      const tr = document.createElement("tr");
      const th = document.createElement("th");
      const sw = document.createElement("span");
      sw.className = "swatch";
      sw.style.background = STATE_COLOR[c];
      th.appendChild(sw);
      th.appendChild(document.createTextNode(s));
      const td = document.createElement("td");
      td.className = "n";
      td.dataset.state = s;
      tr.appendChild(th);
      tr.appendChild(td);
      table.appendChild(tr);
      countCells.push(td);
    });
  }
  if (!M_T) $("theta-row").style.display = "none";

  function fmtSpeed(v) {
    return (v < 10 ? v.toFixed(1) : v.toFixed(0)) + "x";
  }
  function fmtTheta(v) {
    return v === null || v === undefined ? "\u2013" : v.toFixed(4);
  }
  function eventText(j) {
    const kind = EV.kinds[EK[j]];
    let s = ET[j].toFixed(3) + " s  " + kind;
    if (ER[j] >= 0) s += " robot " + ER[j];
    if (EO[j] >= 0) s += kind === "avoid" ? " (avoided " + EO[j] + ")" : " item " + EO[j];
    return s;
  }

  function updatePanel(t, f) {
    show("t", t, t.toFixed(3));
    show("F", f, f.toFixed(4));
    const avoids = upperBound(AVOID_T, t);
    show("mv", avoids / N, (avoids / N).toFixed(3));
    const delivered = upperBound(DEPOSIT_T, t);
    show("delivered", delivered, String(delivered));
    for (let c = 0; c < STATES.length; c++) {
      countCells[c].dataset.value = String(COUNTS[c]);
      countCells[c].textContent = String(COUNTS[c]);
    }
    if (M_T) {
      const theta = (N - COUNTS[WAIT]) / L + rtsmM(t) / N;
      show("theta", theta, theta.toFixed(4) + "  (N_w " + COUNTS[WAIT] + ", m " + rtsmM(t) + ")");
    }
    // The last events applied, those at this very instant in bold.
    const last = upperBound(ET, t + SAME_INSTANT);
    const log = $("log");
    log.textContent = "";
    for (let j = Math.max(0, last - 8); j < last; j++) {
      const li = document.createElement("li");
      li.textContent = eventText(j);
      if (Math.abs(ET[j] - t) <= SAME_INSTANT) li.className = "now";
      log.appendChild(li);
    }
    updateRobot(t);
  }

  function updateRobot(t) {
    const i = state.selected;
    if (i < 0) return;
    show("robot-id", i, String(i));
    show("robot-state", STATES[PS[i]], STATES[PS[i]]);
    if (EXPONENT) show("robot-n", EXPONENT[i], String(EXPONENT[i]));
    else show("robot-n", "", "not in a version-1 trace");
    if (M_T) {
      const theta = (N - COUNTS[WAIT]) / L + rtsmM(t) / N;
      show("robot-theta", theta, fmtTheta(theta) + " (the swarm's, eq. 5)");
    } else {
      const theta = ownTheta(i, t);
      show("robot-theta", theta === null ? "" : theta, theta === null ? "not in the trace" : fmtTheta(theta));
    }
    const g = AVOIDS_BY_ROBOT;
    const mine = upperBound(g.t, t, g.start[i], g.start[i + 1]) - g.start[i];
    show("robot-avoid", mine, String(mine));
    // State history: every change of state up to now.
    const list = $("robot-history");
    list.textContent = "";
    const changes = [];
    for (let k = OFF[i]; k <= PK[i]; k++) {
      if (k === OFF[i] || RS[k] !== RS[k - 1]) changes.push(k);
    }
    const from = Math.max(0, changes.length - 40);
    if (from > 0) {
      const li = document.createElement("li");
      li.textContent = "\u2026 " + from + " earlier changes";
      list.appendChild(li);
    }
    for (let c = from; c < changes.length; c++) {
      const k = changes[c];
      const li = document.createElement("li");
      li.textContent = RT[k].toFixed(3) + " s  " + STATES[RS[k]];
      if (c === changes.length - 1) li.className = "now";
      list.appendChild(li);
    }
    list.scrollTop = list.scrollHeight;
  }

  // -------------------------------------------------------- the loop
  function render() {
    const start = performance.now();
    resizeArena();
    const t = state.t;
    computeAt(t);
    const f = foodAt(t);
    const placed = performance.now();
    drawArena(t);
    const drawn = performance.now();
    drawChart(t, f);
    updatePanel(t, f);
    timeSlider.value = String(t);
    state.dirty = false;
    state.frames++;
    const end = performance.now();
    state.drawMs = end - start;
    state.timings = { place: placed - start, arena: drawn - placed, panels: end - drawn };
  }

  let lastStamp = null;
  function loop(stamp) {
    if (state.playing) {
      if (lastStamp !== null) {
        state.t = Math.min(T_END, state.t + ((stamp - lastStamp) / 1000) * state.speed);
        if (state.t >= T_END) setPlaying(false);
      }
      lastStamp = stamp;
      state.dirty = true;
    }
    if (state.dirty) render();
    requestAnimationFrame(loop);
  }

  function setTime(t) {
    const v = Number(t);
    if (!Number.isFinite(v)) return;
    state.t = Math.min(T_END, Math.max(0, v));
    state.dirty = true;
  }
  function setPlaying(on) {
    if (on && state.t >= T_END) state.t = 0;
    state.playing = on;
    lastStamp = null;
    playButton.innerHTML = on ? "&#9646;&#9646; pause" : "&#9654; play";
    state.dirty = true;
  }
  function setSpeed(v) {
    state.speed = Math.min(200, Math.max(1, Number(v) || 1));
    speedSlider.value = String(Math.log(state.speed) / Math.log(200));
    $("speed-value").textContent = fmtSpeed(state.speed);
    state.dirty = true;
  }
  function nextEvent() {
    const j = upperBound(INSTANTS, state.t + SAME_INSTANT);
    if (j < INSTANTS.length) setTime(INSTANTS[j]);
  }
  function prevEvent() {
    const j = upperBound(INSTANTS, state.t - SAME_INSTANT) - 1;
    if (j >= 0) setTime(INSTANTS[j]);
  }

  // ------------------------------------------------------- controls
  const playButton = $("play");
  const speedSlider = $("speed");
  const timeSlider = $("time");
  timeSlider.max = String(T_END);
  playButton.addEventListener("click", () => setPlaying(!state.playing));
  $("next").addEventListener("click", nextEvent);
  $("prev").addEventListener("click", prevEvent);
  speedSlider.addEventListener("input", () => setSpeed(Math.pow(200, Number(speedSlider.value))));
  timeSlider.addEventListener("input", () => setTime(timeSlider.value));
  const gotoInput = $("goto");
  $("go").addEventListener("click", () => setTime(gotoInput.value));
  gotoInput.addEventListener("keydown", (e) => {
    if (e.key === "Enter") setTime(gotoInput.value);
  });
  $("trails").addEventListener("change", (e) => {
    state.trails = e.target.checked;
    state.dirty = true;
  });
  $("trail-length").addEventListener("change", (e) => {
    state.trailLength = Number(e.target.value);
    state.dirty = true;
  });
  // A clicked button or box gives the focus back, so that space and the
  // arrows keep meaning play and step rather than "press it again".
  for (const el of document.querySelectorAll("button, input[type=checkbox]")) {
    el.addEventListener("click", () => el.blur());
  }
  document.addEventListener("keydown", (e) => {
    if (e.target === gotoInput || e.target.tagName === "SELECT") return;
    if (e.key === " " || e.code === "Space") setPlaying(!state.playing);
    else if (e.key === "ArrowRight") e.shiftKey ? setTime(state.t + 10) : nextEvent();
    else if (e.key === "ArrowLeft") e.shiftKey ? setTime(state.t - 10) : prevEvent();
    else if (e.key === "ArrowUp") setSpeed(state.speed * 2);
    else if (e.key === "ArrowDown") setSpeed(state.speed / 2);
    else return;
    e.preventDefault();
  });

  // Selecting, zooming and panning on the arena.
  function worldOf(e) {
    const rect = arena.getBoundingClientRect();
    const px = (e.clientX - rect.left) * dpr;
    const py = (e.clientY - rect.top) * dpr;
    return { px, py, x: (px - view.ox) / view.scale, y: (view.oy - py) / view.scale };
  }
  function select(i) {
    state.selected = i >= 0 && i < N ? i : -1;
    $("robot").classList.toggle("none", state.selected < 0);
    if (state.selected < 0) {
      for (const id of ["robot-id", "robot-state", "robot-n", "robot-theta", "robot-avoid"]) {
        show(id, "", "\u2013");
      }
      $("robot-history").textContent = "";
    }
    state.dirty = true;
  }
  let drag = null;
  arena.addEventListener("mousedown", (e) => {
    drag = { x: e.clientX, y: e.clientY, ox: view.ox, oy: view.oy, moved: false };
  });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x;
    const dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
    if (drag.moved) {
      view.ox = drag.ox + dx * dpr;
      view.oy = drag.oy + dy * dpr;
      state.dirty = true;
    }
  });
  window.addEventListener("mouseup", (e) => {
    if (drag && !drag.moved && e.target === arena) {
      const w = worldOf(e);
      let best = -1;
      let bestD = Math.max(R, (8 * dpr) / view.scale);
      for (let i = 0; i < N; i++) {
        const d = Math.hypot(PX[i] - w.x, PY[i] - w.y);
        if (d <= bestD) {
          best = i;
          bestD = d;
        }
      }
      select(best);
    }
    drag = null;
  });
  arena.addEventListener(
    "wheel",
    (e) => {
      e.preventDefault();
      const w = worldOf(e);
      view.scale *= Math.exp(-e.deltaY * 0.0015);
      view.ox = w.px - w.x * view.scale;
      view.oy = w.py + w.y * view.scale;
      state.dirty = true;
    },
    { passive: false }
  );
  arena.addEventListener("dblclick", fit);
  window.addEventListener("resize", () => {
    chartBackground = null;
    state.dirty = true;
  });

  // ----------------------------------------------------- the header
  {
    $("title").textContent = document.title;
    const s = D.summary;
    const notes = [
      "trace version " + D.trace_version,
      N + " robots, arena " + L + " m, " + T_END + " s, " + H.policy.toUpperCase() + " seed " + H.seed,
      "V_f " + s.V_f.toFixed(3) + ", E_e " + (100 * s.E_e).toFixed(2) + " %, m_v " + s.m_v.toFixed(2),
    ];
    const el = $("notes");
    el.textContent = notes.join(" \u00b7 ") + " \u00b7 ";
    const ledger = document.createElement("span");
    ledger.id = "ledger-source";
    ledger.textContent = "ledger: " + D.ledger_source;
    if (D.ledger_source !== "trace header") ledger.className = "warn";
    el.appendChild(ledger);
    const headings = document.createElement("span");
    headings.id = "headings-source";
    headings.textContent =
      D.headings === "trace"
        ? " \u00b7 headings from the trace"
        : " \u00b7 headings from the velocity (version-1 trace), held while standing";
    if (D.headings !== "trace") headings.className = "warn";
    el.appendChild(headings);
  }

  // ------------------------------------------------ for tests and you
  setSpeed(10);
  select(-1);
  window.replay = {
    ready: true,
    duration: T_END,
    robots: N,
    seek(t) {
      setTime(t);
      render();
      return state.t;
    },
    time: () => state.t,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    playing: () => state.playing,
    setSpeed,
    speed: () => state.speed,
    nextEvent() {
      nextEvent();
      render();
      return state.t;
    },
    prevEvent() {
      prevEvent();
      render();
      return state.t;
    },
    select(i) {
      select(i);
      render();
    },
    selected: () => state.selected,
    setTrails(on) {
      state.trails = !!on;
      $("trails").checked = state.trails;
      render();
    },
    // What the last frame drew: time, every robot's position, heading, state.
    shown: () => ({
      t: shownT,
      x: Array.from(PX),
      y: Array.from(PY),
      heading: Array.from(PH),
      state: Array.from(PS, (c) => STATES[c]),
    }),
    // Where a point of the arena is on the page, in CSS pixels.
    toPage(x, y) {
      const rect = arena.getBoundingClientRect();
      return { x: rect.left + sx(x) / dpr, y: rect.top + sy(y) / dpr };
    },
    fit,
    frames: () => state.frames,
    drawMs: () => state.drawMs,
    // The last frame's cost in ms: placing robots, drawing the arena, the rest.
    timings: () => state.timings,
  };
  // A link may name a moment and a robot: run.html#t=300&robot=4&trails.
  {
    const args = new URLSearchParams(window.location.hash.slice(1));
    if (args.has("t")) setTime(args.get("t"));
    if (args.has("robot")) select(Number(args.get("robot")));
    if (args.has("trails")) window.replay.setTrails(true);
  }
  render();
  requestAnimationFrame(loop);
})();
