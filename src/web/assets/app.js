// lvmagp web: the live page. Reads the server's Server-Sent Events (/api/events: one `snapshot`,
// then `telescope`, `log` and `server` updates; docs/web.md has the JSON) and redraws only what an
// update changed. No framework and no build step; uPlot (vendored, global `uPlot`) draws the plots.
// Every field may be missing or null: the page shows "—" and carries on. Text from the server goes
// into the DOM through textContent only. Times are shown in UTC.
"use strict";

(() => {
  const TELESCOPE_ORDER = ["sci", "skye", "skyw", "spec"];
  const CAMERA_ORDER = ["east", "west"];
  const DEVICE_ORDER = ["mount", "kmirror", "focuser", "fibsel"];
  const GUIDE_WINDOW_S = 15 * 60;  // the guide graph shows the last 15 minutes of points
  const MAX_LOG_ROWS = 200;
  const RECONNECT_MS = 5000;  // only when the browser gave up on the stream (EventSource CLOSED)
  const GUIDE_PLOT_HEIGHT = 230;
  const FOCUS_PLOT_HEIGHT = 230;
  const COLOURS = {ra: "#4fc3f7", dec: "#ffb74d", pa: "#ce93d8", curve: "#e0e0e0", minimum: "#ef5350"};
  const SWEEP_COLOURS = ["#4fc3f7", "#81c784", "#ffb74d", "#ce93d8", "#f06292"];
  // Reply codes (CLU) to the class of a log row.
  const CODE_CLASS = {"i": "info", "w": "warn", "e": "error", "f": "fail", ":": "done", ">": "running"};

  // Test hooks (docs/web.md): counters, mirrored into <body data-...> by publishStats().
  const stats = {snapshots: 0, telescopeUpdates: 0, logEvents: 0, guidePoints: {}, framesLoaded: 0,
                 frameLatenciesMs: [],
                 plotsDrawn: 0};
  window.lvmagpStats = stats;
  let connected = false;

  const cards = new Map();  // telescope name -> card (DOM references and plots)
  let events = [];          // the log, oldest first, at most MAX_LOG_ROWS

  // ---- small helpers -------------------------------------------------------------------------

  const isNum = (v) => typeof v === "number" && Number.isFinite(v);
  const numOrNull = (v) => (isNum(v) ? v : null);
  const arr = (v) => (Array.isArray(v) ? v : []);
  const obj = (v) => (v !== null && typeof v === "object" && !Array.isArray(v) ? v : {});
  const str = (v) => (v === null || v === undefined ? "" : String(v));

  function fmt(v, digits = 2, unit = "") {
    return isNum(v) ? v.toFixed(digits) + unit : "—";
  }
  function fmtSigned(v, digits = 2, unit = "") {
    return isNum(v) ? (v >= 0 ? "+" : "") + v.toFixed(digits) + unit : "—";
  }
  function fmtTime(t, withTenths = false) {
    if (!isNum(t)) return "—";
    const iso = new Date(t * 1000).toISOString();  // UTC
    return withTenths ? iso.slice(11, 21) : iso.slice(11, 19);
  }
  // Sexagesimal for hours (RA) and degrees (Dec): "12:34:56.7", "-05:06:07".
  function fmtSexagesimal(v, secDigits, signed) {
    if (!isNum(v)) return "—";
    const sign = v < 0 ? "-" : signed ? "+" : "";
    let s = Math.abs(v) * 3600;
    const scale = 10 ** secDigits;
    s = Math.round(s * scale) / scale;
    const h = Math.floor(s / 3600);
    const m = Math.floor((s - h * 3600) / 60);
    const sec = s - h * 3600 - m * 60;
    const pad = (n, w) => String(n).padStart(w, "0");
    const secText = sec.toFixed(secDigits).padStart(secDigits ? 3 + secDigits : 2, "0");
    return `${sign}${pad(h, 2)}:${pad(m, 2)}:${secText}`;
  }
  function fmtValue(key, v) {
    if (key === "ra_h") return fmtSexagesimal(v, 1, false);
    if (key === "dec_deg") return fmtSexagesimal(v, 0, true);
    if (isNum(v)) return Number.isInteger(v) ? String(v) : v.toFixed(Math.abs(v) >= 100 ? 2 : 4);
    if (typeof v === "boolean") return v ? "true" : "false";
    if (v === null || v === undefined) return "—";
    if (typeof v === "object") return JSON.stringify(v);
    return String(v);
  }

  // An element with text set through textContent (never innerHTML).
  function el(tag, className, text) {
    const e = document.createElement(tag);
    if (className) e.className = className;
    if (text !== undefined && text !== null) e.textContent = String(text);
    return e;
  }
  function keyValue(key, value) {
    const span = el("span", "kv");
    span.append(el("span", "k", key), el("span", "v num", value));
    return span;
  }
  // Only same-origin paths ("/api/frame/..."), never another host or a javascript: URL.
  function safePath(v) {
    return typeof v === "string" && v.startsWith("/") && !v.startsWith("//") ? v : null;
  }
  // The order of TELESCOPE_ORDER (or CAMERA_ORDER...), then the others alphabetically.
  function byPreferredOrder(order) {
    return (a, b) => {
      const ia = order.indexOf(a), ib = order.indexOf(b);
      if (ia !== ib) return (ia < 0 ? order.length : ia) - (ib < 0 ? order.length : ib);
      return a < b ? -1 : a > b ? 1 : 0;
    };
  }

  function publishStats() {
    const d = document.body.dataset;
    d.snapshots = String(stats.snapshots);
    d.telescopeUpdates = String(stats.telescopeUpdates);
    d.logEvents = String(stats.logEvents);
    d.guidePoints = String(Object.values(stats.guidePoints).reduce((a, b) => a + b, 0));
    d.framesLoaded = String(stats.framesLoaded);
    d.plotsDrawn = String(stats.plotsDrawn);
    const lat = [...stats.frameLatenciesMs].sort((a, b) => a - b);
    d.frameLatencyMedianMs = lat.length ? lat[Math.floor(lat.length / 2)].toFixed(1) : "";
    d.frameLatencyMaxMs = lat.length ? lat[lat.length - 1].toFixed(1) : "";
    d.connected = connected ? "1" : "0";
  }

  // ---- header --------------------------------------------------------------------------------

  function renderConnection(text) {
    const badge = document.getElementById("connection");
    badge.textContent = text;
    badge.className = "badge " + (connected ? "on" : "off");
    publishStats();
  }

  function renderServer(server) {
    const s = obj(server);
    const dropped = document.getElementById("dropped");
    dropped.textContent = "dropped updates: " + (isNum(s.dropped_updates) ? s.dropped_updates : "—");
    dropped.classList.toggle("nonzero", isNum(s.dropped_updates) && s.dropped_updates > 0);
    document.getElementById("clients").textContent = isNum(s.clients) ? `clients: ${s.clients}` : "";
  }

  // ---- plots ---------------------------------------------------------------------------------

  const utc = (ts) => uPlot.tzDate(new Date(ts * 1000), "Etc/UTC");
  const countDraw = () => { stats.plotsDrawn += 1; publishStats(); };

  // 24-hour UTC tick labels (uPlot's own are 12-hour, in local time unless tzDate).
  const utcTicks = (u, splits) => {
    const whole = splits.every((v) => v % 60 === 0);
    return splits.map((v) => (whole ? fmtTime(v).slice(0, 5) : fmtTime(v)));
  };

  // A series drawn as points only (the corrections, the focus measurements, the minimum).
  function pointSeries(label, stroke, scale, size, fill) {
    return {label, stroke, scale, width: 1, paths: () => null,
            points: {show: true, size, stroke, fill: fill || stroke, width: 1.5}};
  }
  function lineSeries(label, stroke, scale) {
    return {label, stroke, scale, width: 1.5, points: {show: true, size: 4, fill: stroke}};
  }
  const axisStyle = {stroke: "#8a949f", grid: {stroke: "#2c333c", width: 1}, ticks: {stroke: "#2c333c"}};

  // Guide points (chronological) of the last GUIDE_WINDOW_S before the newest one, as uPlot's
  // columns: t, RA, Dec, PA error, then the RA, Dec, PA corrections. An unmeasured frame has no
  // error to show.
  function guideColumns(points) {
    const pts = arr(points).filter((p) => p && isNum(p.t)).sort((a, b) => a.t - b.t);
    if (!pts.length) return null;
    const newest = pts[pts.length - 1].t;
    const win = pts.filter((p) => p.t >= newest - GUIDE_WINDOW_S);
    const measured = (p, key) => (p.measured === false ? null : numOrNull(p[key]));
    return [
      win.map((p) => p.t),
      win.map((p) => measured(p, "ra")),
      win.map((p) => measured(p, "dec")),
      win.map((p) => measured(p, "pa")),
      win.map((p) => numOrNull(p.corr_ra)),
      win.map((p) => numOrNull(p.corr_dec)),
      win.map((p) => numOrNull(p.corr_pa)),
    ];
  }

  function makeGuidePlot(container, data) {
    const opts = {
      width: plotWidth(container), height: GUIDE_PLOT_HEIGHT,
      tzDate: utc,
      scales: {x: {time: true, range: padSinglePoint(60)}, arcsec: {auto: true}, deg: {auto: true}},
      series: [
        {label: "UTC", value: (u, v) => fmtTime(v)},
        lineSeries("RA err ″", COLOURS.ra, "arcsec"),
        lineSeries("Dec err ″", COLOURS.dec, "arcsec"),
        lineSeries("PA err °", COLOURS.pa, "deg"),
        pointSeries("RA corr ″", COLOURS.ra, "arcsec", 8, "transparent"),
        pointSeries("Dec corr ″", COLOURS.dec, "arcsec", 8, "transparent"),
        pointSeries("PA corr °", COLOURS.pa, "deg", 8, "transparent"),
      ],
      axes: [
        {...axisStyle, values: utcTicks},
        {...axisStyle, scale: "arcsec", label: "RA, Dec error (arcsec)", labelSize: 18},
        {...axisStyle, scale: "deg", side: 1, label: "PA error (deg)", labelSize: 18, grid: {show: false}},
      ],
      legend: {live: true},
      cursor: {drag: {x: false, y: false}},
      hooks: {draw: [countDraw]},
    };
    return new uPlot(opts, data, container);
  }

  // uPlot wants one x column shared by every series: the union of the x values, with null where
  // a series has no point (a later duplicate x within one series wins).
  function alignTables(tables) {
    const xs = [...new Set(tables.flatMap((t) => t.map((row) => row[0])))].sort((a, b) => a - b);
    const index = new Map(xs.map((x, i) => [x, i]));
    const columns = tables.map((t) => {
      const c = new Array(xs.length).fill(null);
      for (const [x, y] of t) c[index.get(x)] = y;
      return c;
    });
    return [xs, ...columns];
  }

  // The focus sweep as uPlot columns: one point series per sweep, the fitted curve, the minimum;
  // plus each sweep's FWHM errors on the same x column, for the error bars.
  function focusColumns(focus) {
    const f = obj(focus);
    const points = arr(f.points).filter((p) => p && isNum(p.focus));
    const fit = f.fit && typeof f.fit === "object" ? f.fit : null;
    const curve = fit ? arr(fit.curve).filter((c) => Array.isArray(c) && isNum(c[0]) && isNum(c[1])) : [];
    if (!points.length && !curve.length) return null;
    const sweepOf = (p) => (isNum(p.sweep) ? p.sweep : 1);
    const sweeps = [...new Set(points.map(sweepOf))].sort((a, b) => a - b);
    const perSweep = sweeps.map((s) => points.filter((p) => sweepOf(p) === s));
    const minimum = fit && isNum(fit.focus) && isNum(fit.fwhm) ? [[fit.focus, fit.fwhm]] : [];
    const data = alignTables([
      ...perSweep.map((ps) => ps.map((p) => [p.focus, numOrNull(p.fwhm)])),
      curve.map((c) => [c[0], c[1]]),
      minimum,
    ]);
    const xIndex = new Map(data[0].map((x, i) => [x, i]));
    const errors = perSweep.map((ps) => {
      const column = new Array(data[0].length).fill(null);
      for (const p of ps) column[xIndex.get(p.focus)] = numOrNull(p.fwhm_error);
      return column;
    });
    return {sweeps, data, errors};
  }

  // Vertical FWHM error bars for the sweep series (uPlot has none of its own).
  function drawErrorBars(u, holder) {
    const ctx = u.ctx;
    ctx.save();
    ctx.lineWidth = 1 * devicePixelRatio;
    holder.errors.forEach((col, s) => {
      const ys = u.data[s + 1];
      ctx.strokeStyle = SWEEP_COLOURS[s % SWEEP_COLOURS.length];
      ctx.beginPath();
      col.forEach((err, i) => {
        const y = ys[i];
        if (!isNum(err) || !isNum(y) || err <= 0) return;
        const x = u.valToPos(u.data[0][i], "x", true);
        ctx.moveTo(x, u.valToPos(y - err, "y", true));
        ctx.lineTo(x, u.valToPos(y + err, "y", true));
      });
      ctx.stroke();
    });
    ctx.restore();
  }

  function makeFocusPlot(container, columns, holder) {
    const series = [{label: "DT", value: (u, v) => fmt(v, 1)}];
    columns.sweeps.forEach((s, i) => {
      series.push(pointSeries(columns.sweeps.length > 1 ? `FWHM ″ (sweep ${s})` : "FWHM ″",
                              SWEEP_COLOURS[i % SWEEP_COLOURS.length], "y", 7));
    });
    series.push({label: "fit", stroke: COLOURS.curve, width: 1.5, spanGaps: true, points: {show: false}});
    series.push(pointSeries("best", COLOURS.minimum, "y", 12, "transparent"));
    const opts = {
      width: plotWidth(container), height: FOCUS_PLOT_HEIGHT,
      scales: {x: {time: false, range: padSinglePoint(500)}, y: {auto: true}},
      series,
      axes: [
        {...axisStyle, label: "focus (DT)", labelSize: 18},
        {...axisStyle, label: "FWHM (arcsec)", labelSize: 18},
      ],
      cursor: {drag: {x: false, y: false}},
      hooks: {draw: [(u) => { drawErrorBars(u, holder); countDraw(); }]},
    };
    return new uPlot(opts, columns.data, container);
  }

  // uPlot spreads a lone x value over 1000 days (a time scale in seconds) or 0..2x; centre it in
  // +-pad instead (uPlot has already widened min and max, so look at the data).
  function padSinglePoint(pad) {
    return (u, min, max) => {
      const xs = u.data[0];
      const only = xs.length > 0 && xs[0] === xs[xs.length - 1] ? xs[0] : null;
      return isNum(only) ? [only - pad, only + pad] : [min, max];
    };
  }

  function plotWidth(container) {
    return Math.max(200, Math.floor(container.clientWidth || 400));
  }

  // ---- cards ---------------------------------------------------------------------------------

  function createCard(name) {
    const root = el("section", "tel");
    root.id = "tel-" + name;
    root.dataset.telescope = name;

    const head = el("header", "tel-head");
    const title = el("h2", "name", name);
    const activity = el("span", "activity");
    const labels = el("span", "labels");
    const revision = el("span", "revision muted num");
    head.append(title, activity, labels, revision);

    const guide = el("div", "panel guide");
    const guidePlot = el("div", "guide-plot");
    const guideEmpty = el("div", "empty", "no guide frames yet");
    const guideLatest = el("div", "latest");
    const guideSummary = el("div", "result guide-summary");
    guide.append(el("h3", null, "Guide errors (last 15 min)"), guidePlot, guideEmpty, guideLatest, guideSummary);

    const focus = el("div", "panel focus");
    const focusPlot = el("div", "focus-plot");
    const focusEmpty = el("div", "empty", "no focus sweep yet");
    const focusFit = el("div", "fit-text");
    focus.append(el("h3", null, "Focus"), focusPlot, focusEmpty, focusFit);

    const frames = el("div", "frames");

    const devices = el("div", "panel devices");
    const devicesTable = el("table", "devices-table");
    devices.append(el("h3", null, "Devices"), devicesTable);

    const acquisition = el("div", "panel acquisition");
    const acqList = el("ol", "acq-list");
    const acqEmpty = el("div", "empty", "no acquisition yet");
    const acqResult = el("div", "result acquisition-result");
    acquisition.append(el("h3", null, "Acquisition"), acqList, acqEmpty, acqResult);

    const side = el("div", "side");
    side.append(devices, acquisition);
    const body = el("div", "tel-body");
    body.append(guide, focus, frames, side);
    root.append(head, body);

    const card = {name, root, activity, labels, revision, guidePlot, guideEmpty, guideLatest,
                  guideSummary, focusPlot, focusEmpty, focusFit, frames, devicesTable, acqList,
                  acqEmpty, acqResult, guideUplot: null, focusUplot: null, focusKey: "",
                  focusHolder: {errors: []}, frameViews: new Map()};
    resizeObserver.observe(guidePlot);
    resizeObserver.observe(focusPlot);
    return card;
  }

  // Places the card of `name` in TELESCOPE_ORDER among the others.
  function insertCard(card) {
    const main = document.getElementById("telescopes");
    const names = [...cards.keys(), card.name].sort(byPreferredOrder(TELESCOPE_ORDER));
    const next = names[names.indexOf(card.name) + 1];
    main.insertBefore(card.root, next !== undefined && cards.has(next) ? cards.get(next).root : null);
    cards.set(card.name, card);
    document.getElementById("no-telescopes").hidden = true;
  }

  function removeCard(name) {
    const card = cards.get(name);
    if (!card) return;
    if (card.guideUplot) card.guideUplot.destroy();
    if (card.focusUplot) card.focusUplot.destroy();
    resizeObserver.unobserve(card.guidePlot);
    resizeObserver.unobserve(card.focusPlot);
    for (const view of card.frameViews.values()) resizeObserver.unobserve(view.box);
    card.root.remove();
    cards.delete(name);
    delete stats.guidePoints[name];
    document.getElementById("no-telescopes").hidden = cards.size > 0;
  }

  function renderTelescope(name, t) {
    let card = cards.get(name);
    if (!card) {
      card = createCard(name);
      insertCard(card);
    }
    card.root.dataset.revision = str(t.revision);
    stats.guidePoints[name] = arr(t.guide).length;
    renderHead(card, t);
    renderGuide(card, t);
    renderFocus(card, t);
    renderFrames(card, obj(t.frames));
    renderDevices(card, obj(t.devices));
    renderAcquisition(card, t);
    publishStats();
  }

  function labelClass(label) {
    if (/FAIL|ERROR|FAULT/i.test(label)) return "label fault";
    if (/^IDLE$/i.test(label)) return "label idle";
    return "label active";
  }

  function renderHead(card, t) {
    card.activity.textContent = str(t.activity) || "idle";
    card.labels.replaceChildren(...arr(t.status).map((s) => el("span", labelClass(str(s)), str(s))));
    card.revision.textContent = isNum(t.revision) ? `rev ${t.revision}` : "";
  }

  // Scalar fields of a result keyword (guide_summary, acquisition_result) as key: value.
  function renderResult(container, title, value) {
    container.replaceChildren();
    if (!value || typeof value !== "object") return;
    container.append(el("span", "k muted", title + ": "));
    for (const [k, v] of Object.entries(value)) container.append(keyValue(k, fmtValue(k, v)));
  }

  function renderGuide(card, t) {
    const columns = guideColumns(t.guide);
    card.guideEmpty.hidden = columns !== null;
    card.guidePlot.hidden = columns === null;
    if (columns && typeof uPlot !== "undefined") {
      if (card.guideUplot) card.guideUplot.setData(columns);
      else card.guideUplot = makeGuidePlot(card.guidePlot, columns);
    }
    const last = arr(t.guide).filter((p) => p && typeof p === "object").at(-1);
    card.guideLatest.replaceChildren();
    if (last) {
      card.guideLatest.append(
        keyValue("frame", `#${str(last.frameno)} ${str(last.mode)}`),
        keyValue("UTC", fmtTime(last.t)),
        keyValue("RA", fmtSigned(last.measured === false ? null : last.ra, 2, "″")),
        keyValue("Dec", fmtSigned(last.measured === false ? null : last.dec, 2, "″")),
        keyValue("PA", fmtSigned(last.measured === false ? null : last.pa, 3, "°")),
        keyValue("corr", `${fmtSigned(last.corr_ra, 2, "″")} ${fmtSigned(last.corr_dec, 2, "″")} ` +
                         fmtSigned(last.corr_pa, 3, "°")),
        keyValue("sources", isNum(last.n_sources) ? String(last.n_sources) : "—"),
        keyValue("FWHM", fmt(last.fwhm, 2, "″")));
    }
    renderResult(card.guideSummary, "summary", t.guide_summary);
  }

  function renderFocus(card, t) {
    const columns = focusColumns(t.focus);
    card.focusEmpty.hidden = columns !== null;
    card.focusPlot.hidden = columns === null;
    if (columns && typeof uPlot !== "undefined") {
      card.focusHolder.errors = columns.errors;
      // The series follow the number of sweeps: a new sweep means a new plot.
      const key = columns.sweeps.join(",");
      if (card.focusUplot && card.focusKey === key) {
        card.focusUplot.setData(columns.data);
      } else {
        if (card.focusUplot) card.focusUplot.destroy();
        card.focusUplot = makeFocusPlot(card.focusPlot, columns, card.focusHolder);
        card.focusKey = key;
      }
    }
    const fit = obj(obj(t.focus).fit);
    card.focusFit.replaceChildren();
    if (isNum(fit.focus)) {
      card.focusFit.append(
        keyValue("best", `${fmt(fit.focus, 3)} ± ${fmt(fit.focus_error, 3)} DT`),
        keyValue("FWHM", fmt(fit.fwhm, 2, "″")),
        keyValue("R²", fmt(fit.r2, 3)),
        keyValue("method", str(fit.method) || "—"));
    }
  }

  // ---- frames --------------------------------------------------------------------------------

  function createFrameView(card, camera) {
    const figure = el("figure", "frame");
    figure.dataset.camera = camera;
    const box = el("div", "frame-box");
    const img = el("img");
    img.alt = camera + " camera frame";
    img.decoding = "async";
    const canvas = el("canvas", "overlay");
    box.append(img, canvas);
    const caption = el("figcaption");
    figure.append(box, caption);
    // The overlay shown is that of the frame whose image is on screen (pending until it loads).
    const view = {camera, figure, box, img, canvas, caption, url: null, shown: null, pending: null,
                  requestedAt: null};
    img.addEventListener("load", () => {
      stats.framesLoaded += 1;
      if (view.requestedAt !== null) {
        // From the update that named the frame to its image decoded on the page.
        stats.frameLatenciesMs.push(performance.now() - view.requestedAt);
        if (stats.frameLatenciesMs.length > 100) stats.frameLatenciesMs.shift();
        view.requestedAt = null;
      }
      img.classList.remove("missing");
      if (view.pending) view.shown = view.pending;
      view.pending = null;
      fitBox(view);
      drawOverlay(view);
      publishStats();
    });
    img.addEventListener("error", () => {
      img.classList.add("missing");
      if (view.pending) view.shown = view.pending;
      view.pending = null;
      drawOverlay(view);
    });
    resizeObserver.observe(box);
    card.frameViews.set(camera, view);
    return view;
  }

  // The box takes the frame's aspect ratio, so the image and the overlay share one scale.
  function fitBox(view) {
    const f = obj(view.shown);
    let w = numOrNull(f.width), h = numOrNull(f.height);
    if (!(w > 0 && h > 0)) { w = view.img.naturalWidth; h = view.img.naturalHeight; }
    if (w > 0 && h > 0) view.box.style.aspectRatio = `${w} / ${h}`;
  }

  function renderFrames(card, frames) {
    const cameras = Object.keys(frames).sort(byPreferredOrder(CAMERA_ORDER));
    for (const [camera, view] of card.frameViews) {
      if (!cameras.includes(camera)) {
        resizeObserver.unobserve(view.box);
        view.figure.remove();
        card.frameViews.delete(camera);
      }
    }
    cameras.forEach((camera) => {
      const frame = obj(frames[camera]);
      const view = card.frameViews.get(camera) || createFrameView(card, camera);
      card.frames.append(view.figure);  // (re)appending keeps the camera order
      view.caption.replaceChildren(
        keyValue(camera, isNum(frame.frameno) ? `#${frame.frameno}` : "—"),
        keyValue("UTC", fmtTime(frame.t)),
        keyValue("sources", String(arr(frame.sources).length)),
        el("span", "muted filename", str(frame.filename)));
      const url = safePath(frame.image);
      if (url === null) {
        view.img.removeAttribute("src");
        view.img.classList.add("missing");
        view.url = null;
        view.shown = frame;
        view.pending = null;
      } else if (url !== view.url) {
        view.url = url;
        view.pending = frame;
        view.requestedAt = performance.now();
        view.img.src = url;
        return;  // drawn when the image has loaded
      } else {
        view.shown = frame;  // same image, newer sources
      }
      fitBox(view);
      drawOverlay(view);
    });
  }

  // Sources as circles (thin: detected; thick green: used in the fit) and the IFU as a red cross,
  // from the frame's 0-based pixel coordinates ((0,0) the first pixel's centre) to the box's.
  function drawOverlay(view) {
    const {box, canvas} = view;
    const w = box.clientWidth, h = box.clientHeight;
    const dpr = window.devicePixelRatio || 1;
    canvas.width = Math.max(1, Math.round(w * dpr));
    canvas.height = Math.max(1, Math.round(h * dpr));
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    const f = obj(view.shown);
    let fw = numOrNull(f.width), fh = numOrNull(f.height);
    if (!(fw > 0 && fh > 0)) { fw = view.img.naturalWidth; fh = view.img.naturalHeight; }
    if (view.img.classList.contains("missing") && w > 0) {
      ctx.fillStyle = "#8a949f";
      ctx.font = "13px system-ui, sans-serif";
      ctx.textAlign = "center";
      ctx.fillText("no image", w / 2, h / 2);
    }
    if (!(fw > 0 && fh > 0) || !(w > 0 && h > 0)) return;
    const sx = w / fw, sy = h / fh;
    const px = (x) => (x + 0.5) * sx, py = (y) => (y + 0.5) * sy;
    const sources = arr(f.sources).filter((s) => Array.isArray(s) && isNum(s[0]) && isNum(s[1]));
    const circles = (list, r, width, colour) => {
      ctx.beginPath();
      for (const s of list) {
        ctx.moveTo(px(s[0]) + r, py(s[1]));
        ctx.arc(px(s[0]), py(s[1]), r, 0, 2 * Math.PI);
      }
      ctx.lineWidth = width;
      ctx.strokeStyle = colour;
      ctx.stroke();
    };
    const used = (s) => s[3] === 1 || s[3] === true;
    circles(sources.filter((s) => !used(s)), 4, 1, "rgba(255, 235, 59, 0.75)");
    circles(sources.filter(used), 7, 2.5, "#66ff66");
    const ifu = arr(f.ifu);
    if (isNum(ifu[0]) && isNum(ifu[1])) drawTarget(ctx, ifu, fw, fh, px, py, w, h);
  }

  // The IFU (or fibre) as a red cross where it falls on the frame; off the frame (LVM's IFU lies
  // between its cameras) as an arrow on the edge pointing to it, with its distance in pixels.
  function drawTarget(ctx, ifu, fw, fh, px, py, w, h) {
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#ff3030";
    ctx.fillStyle = "#ff3030";
    const [ix, iy] = ifu;
    if (ix >= -0.5 && ix <= fw - 0.5 && iy >= -0.5 && iy <= fh - 0.5) {
      const x = px(ix), y = py(iy), r = 10;
      ctx.beginPath();
      ctx.moveTo(x - r, y); ctx.lineTo(x + r, y);
      ctx.moveTo(x, y - r); ctx.lineTo(x, y + r);
      ctx.stroke();
      return;
    }
    const cx = (fw - 1) / 2, cy = (fh - 1) / 2, dx = ix - cx, dy = iy - cy;
    const t = Math.min(Math.abs(cx / (dx || 1e-9)), Math.abs(cy / (dy || 1e-9)));
    const ex = px(cx + dx * t), ey = py(cy + dy * t);
    const a = Math.atan2(py(iy) - py(cy), px(ix) - px(cx)), len = 18;
    const bx = ex - len * Math.cos(a), by = ey - len * Math.sin(a);
    ctx.beginPath();
    ctx.moveTo(bx, by); ctx.lineTo(ex, ey);
    ctx.moveTo(ex, ey);
    ctx.lineTo(ex - 8 * Math.cos(a - 0.5), ey - 8 * Math.sin(a - 0.5));
    ctx.moveTo(ex, ey);
    ctx.lineTo(ex - 8 * Math.cos(a + 0.5), ey - 8 * Math.sin(a + 0.5));
    ctx.stroke();
    const off = Math.hypot(Math.max(0, Math.abs(dx) - cx), Math.max(0, Math.abs(dy) - cy));
    ctx.font = "12px system-ui, sans-serif";
    ctx.textAlign = bx < w / 2 ? "left" : "right";
    ctx.fillText("IFU " + Math.round(off) + " px", Math.min(Math.max(bx, 4), w - 4),
                 Math.min(Math.max(by - 6, 12), h - 4));
  }

  // ---- devices and acquisition ---------------------------------------------------------------

  function renderDevices(card, devices) {
    const names = Object.keys(devices).sort(byPreferredOrder(DEVICE_ORDER));
    const rows = names.map((name) => {
      const d = obj(devices[name]);
      const tr = el("tr");
      tr.dataset.device = name;
      const values = el("td");
      for (const [k, v] of Object.entries(obj(d.values))) values.append(keyValue(k, fmtValue(k, v)));
      for (const [k, v] of Object.entries(obj(d.labels))) values.append(keyValue(k, str(v)));
      tr.append(el("td", null, name), values, el("td", "muted num", fmtTime(d.t)));
      return tr;
    });
    if (!rows.length) {
      const tr = el("tr");
      tr.append(el("td", "empty", "no device has reported"));
      rows.push(tr);
    }
    card.devicesTable.replaceChildren(...rows);
  }

  function renderAcquisition(card, t) {
    const steps = arr(t.acquisition).filter((s) => s && typeof s === "object");
    card.acqEmpty.hidden = steps.length > 0;
    card.acqList.replaceChildren(...steps.map((s) => {
      const li = el("li", s.solved === false ? "unsolved" : "solved");
      li.textContent = `#${str(s.iteration)} ${fmtTime(s.t)} ` +
        (s.solved === false ? "not solved" : `error ${fmt(s.error, 2, "″")}, PA error ${fmt(s.pa_error, 3, "°")}`);
      return li;
    }));
    renderResult(card.acqResult, "result", t.acquisition_result);
  }

  // ---- event log -----------------------------------------------------------------------------

  function logRow(e) {
    const code = str(e.code);
    const tr = el("tr", "code-" + (CODE_CLASS[code] || "info"));
    tr.append(el("td", null, fmtTime(e.t, true)), el("td", null, str(e.actor)), el("td", null, code),
              el("td", null, str(e.text)));
    return tr;
  }

  function renderLog() {
    const body = document.getElementById("log-body");
    body.replaceChildren(...events.slice().reverse().map(logRow));
  }

  function addLog(e) {
    events.push(e);
    const body = document.getElementById("log-body");
    body.prepend(logRow(e));
    while (events.length > MAX_LOG_ROWS) {
      events.shift();
      body.lastElementChild.remove();
    }
  }

  // ---- stream --------------------------------------------------------------------------------

  function applySnapshot(state) {
    const s = obj(state);
    const telescopes = obj(s.telescopes);
    for (const name of [...cards.keys()]) if (!(name in telescopes)) removeCard(name);
    for (const name of Object.keys(telescopes).sort(byPreferredOrder(TELESCOPE_ORDER))) {
      renderTelescope(name, obj(telescopes[name]));
    }
    // Oldest first (a stable sort by time keeps the server's order for equal times).
    events = arr(s.events).filter((e) => e && typeof e === "object")
      .sort((a, b) => (numOrNull(a.t) ?? 0) - (numOrNull(b.t) ?? 0)).slice(-MAX_LOG_ROWS);
    renderLog();
    renderServer(s.server);
    document.getElementById("ignored").textContent =
      isNum(s.ignored_keywords) ? `ignored keywords: ${s.ignored_keywords}` : "";
    document.getElementById("revision").textContent = isNum(s.revision) ? `rev ${s.revision}` : "";
    stats.snapshots += 1;
    publishStats();
  }

  function parse(event) {
    try {
      return JSON.parse(event.data);
    } catch (err) {
      console.warn("lvmagp: ignoring an unreadable", event.type, "event:", err);
      return null;
    }
  }

  function connect() {
    const source = new EventSource("/api/events");
    source.addEventListener("open", () => { connected = true; renderConnection("live"); });
    source.addEventListener("error", () => {
      connected = false;
      if (source.readyState === EventSource.CLOSED) {
        // The browser retries by itself unless the server answered with an error status.
        renderConnection("disconnected, retrying…");
        setTimeout(connect, RECONNECT_MS);
      } else {
        renderConnection("reconnecting…");
      }
    });
    source.addEventListener("snapshot", (e) => {
      const state = parse(e);
      if (state) applySnapshot(state);
    });
    source.addEventListener("telescope", (e) => {
      const t = obj(parse(e));
      if (typeof t.name !== "string" || !t.name) return;
      renderTelescope(t.name, t);
      stats.telescopeUpdates += 1;
      publishStats();
    });
    source.addEventListener("log", (e) => {
      const entry = parse(e);
      if (!entry || typeof entry !== "object") return;
      addLog(entry);
      stats.logEvents += 1;
      publishStats();
    });
    source.addEventListener("server", (e) => renderServer(parse(e)));
  }

  // Plots and overlays follow their container's width (a window resize, a scrollbar appearing).
  const resizeObserver = new ResizeObserver((entries) => {
    for (const entry of entries) {
      const target = entry.target;
      const card = cards.get(target.closest(".tel")?.dataset.telescope);
      if (!card) continue;
      if (target === card.guidePlot && card.guideUplot) resizePlot(card.guideUplot, target, GUIDE_PLOT_HEIGHT);
      else if (target === card.focusPlot && card.focusUplot) resizePlot(card.focusUplot, target, FOCUS_PLOT_HEIGHT);
      else {
        const view = card.frameViews.get(target.closest(".frame")?.dataset.camera);
        if (view && view.box === target) drawOverlay(view);
      }
    }
  });
  function resizePlot(u, container, height) {
    const width = plotWidth(container);
    if (Math.abs(u.width - width) >= 1) u.setSize({width, height});
  }

  document.body.dataset.connected = "0";
  publishStats();
  if (typeof uPlot === "undefined") console.error("lvmagp: uPlot did not load; the plots stay empty");
  connect();
})();
