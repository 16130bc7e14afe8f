// The semvs operator console: a foxglove.websocket.v1 client of semvs-console.
// Everything it shows comes from channels; every command is a service call
// (needs the access token from the page URL, ?token=...).
"use strict";
(() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const DEG = 180 / Math.PI;
  const WANT = ["/semvs/console/services", "/semvs/stage/state", "/semvs/supervisor/status", "/semvs/imaging/frame/compressed",
    "/semvs/servo/error_image/compressed", "/semvs/servo/output", "/semvs/dfd/estimate", "/semvs/autofocus/progress",
    "/semvs/console/replies", "/semvs/imaging/state"];
  // What the tests and the operator can read back.
  const state = window.semvsState = { connected: false, mayCommand: false, channels: {}, services: {}, health: {},
    stage: null, supervisor: null, replies: [], framesPainted: 0, latencies_ms: [], statusErrors: [] };

  let ws = null, nextSub = 1, nextCall = 1;
  const subTopic = {}, pending = {};
  const t0 = performance.now() / 1000;
  const now_s = () => performance.now() / 1000 - t0;

  // ---- plots ----
  const plots = {
    poseT: new StripPlot($("plot-pose-t"), "pose error µm", [{ name: "x", color: "#e5484d" }, { name: "y", color: "#2fb36b" }, { name: "z", color: "#3d8bfd" }]),
    poseR: new StripPlot($("plot-pose-r"), "pose error °", [{ name: "rx", color: "#e5484d" }, { name: "ry", color: "#2fb36b" }, { name: "rz", color: "#3d8bfd" }]),
    i: new StripPlot($("plot-i"), "intensity error", [{ name: "|I−I*| per px", color: "#e0a030" }]),
    g: new StripPlot($("plot-g"), "gradient feature", [{ name: "G (dfd)", color: "#b07cf0" }]),
    vel: new StripPlot($("plot-vel"), "velocity µm/s", [{ name: "vx", color: "#e5484d" }, { name: "vy", color: "#2fb36b" },
      { name: "vz", color: "#3d8bfd" }, { name: "wz °/s", color: "#e0a030" }]),
  };
  window.semvsPlots = plots;
  const redraw = () => { Object.values(plots).forEach((p) => p.draw()); requestAnimationFrame(redraw); };
  requestAnimationFrame(redraw);

  // ---- log ----
  function log(text, cls = "") {
    const li = document.createElement("li");
    li.textContent = new Date().toLocaleTimeString() + "  " + text;
    if (cls) li.className = cls;
    const ol = $("reply-log"); ol.prepend(li);
    while (ol.children.length > 200) ol.lastChild.remove();
  }

  // ---- connection ----
  function connect() {
    const url = "ws://" + location.host + "/" + (token ? "?token=" + encodeURIComponent(token) : "");
    ws = new WebSocket(url, ["foxglove.websocket.v1"]);
    ws.binaryType = "arraybuffer";
    $("conn").textContent = "connecting…"; $("conn").dataset.state = "connecting";
    ws.onopen = () => { state.connected = true; $("conn").textContent = "connected"; $("conn").dataset.state = "open"; };
    ws.onclose = () => {
      state.connected = false; $("conn").textContent = "disconnected — retrying"; $("conn").dataset.state = "closed";
      for (const k of Object.keys(pending)) { pending[k].reject(new Error("connection closed")); delete pending[k]; }
      setTimeout(connect, 2000);
    };
    ws.onmessage = (ev) => (typeof ev.data === "string" ? onText(JSON.parse(ev.data)) : onBinary(ev.data));
  }

  function onText(m) {
    if (m.op === "serverInfo") {
      state.mayCommand = (m.metadata || {}).access === "command";
      $("access").textContent = state.mayCommand ? "commands enabled" : "view only (no token)";
      document.querySelectorAll("button.cmd").forEach((b) => (b.disabled = !state.mayCommand));
    } else if (m.op === "advertise") {
      const subs = [];
      for (const c of m.channels) {
        state.channels[c.topic] = c;
        if (WANT.includes(c.topic)) { const id = nextSub++; subTopic[id] = c.topic; subs.push({ id, channelId: c.id }); }
      }
      if (subs.length) ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
    } else if (m.op === "advertiseServices") {
      for (const s of m.services) state.services[s.name] = s;
    } else if (m.op === "status") {
      if (m.level >= 2) state.statusErrors.push(m.message);
      log("gateway: " + m.message, m.level >= 2 ? "err" : "");
    } else if (m.op === "serviceCallFailure") {
      const p = pending[m.callId];
      if (p) { delete pending[m.callId]; p.reject(new Error(m.message)); }
    }
  }

  const decoder = new TextDecoder();
  function onBinary(buf) {
    const v = new DataView(buf);
    const op = v.getUint8(0);
    if (op === 1) {
      const sub = v.getUint32(1, true);
      const topic = subTopic[sub];
      if (topic) onMessage(topic, JSON.parse(decoder.decode(new Uint8Array(buf, 13))));
    } else if (op === 3) {
      const callId = v.getUint32(5, true), encLen = v.getUint32(9, true);
      const p = pending[callId];
      if (p) { delete pending[callId]; p.resolve(JSON.parse(decoder.decode(new Uint8Array(buf, 13 + encLen)))); }
    }
  }

  function call(name, request) {
    const s = state.services[name];
    if (!s || !ws || ws.readyState !== 1) return Promise.reject(new Error("service " + name + " not available"));
    const callId = nextCall++;
    const enc = new TextEncoder();
    const e = enc.encode("json"), body = enc.encode(JSON.stringify(request));
    const buf = new Uint8Array(13 + e.length + body.length), v = new DataView(buf.buffer);
    v.setUint8(0, 2); v.setUint32(1, s.id, true); v.setUint32(5, callId, true); v.setUint32(9, e.length, true);
    buf.set(e, 13); buf.set(body, 13 + e.length);
    return new Promise((resolve, reject) => { pending[callId] = { resolve, reject }; ws.send(buf); });
  }

  // ---- channels ----
  const fmt = (x, d = 2) => (Number.isFinite(x) ? x.toFixed(d) : "—");
  function fillPose(row, p, lin = "_um", ang = "_rad") {
    const cells = row.querySelectorAll("td");
    const keys = ["x", "y", "z"], rkeys = ["rx", "ry", "rz"];
    const get = (k) => p[k + lin] ?? p["v" + k + "_um_s"];
    keys.forEach((k, i) => (cells[i].textContent = fmt(get(k), 2)));
    rkeys.forEach((k, i) => (cells[3 + i].textContent = fmt((p[k + ang] ?? p["w" + k.slice(1) + "_rad_s"]) * DEG, 3)));
  }

  // DOM updates at most once per animation frame (the stage state comes at 100 Hz).
  const scheduled = new Set();
  function later(key, fn) {
    if (scheduled.has(key)) return;
    scheduled.add(key);
    requestAnimationFrame(() => { scheduled.delete(key); fn(); });
  }
  function renderStage() {
    const m = state.stage;
    fillPose($("stage-pose"), m.pose);
    fillPose($("stage-vel"), m.velocity);
    $("stage-motion").textContent = m.motion.replace("MOTION_", "").toLowerCase();
    $("stage-motion").dataset.motion = m.motion;
    $("stage-fault").textContent = m.fault;
  }
  function renderSupervisor() {
    const m = state.supervisor;
    $("sup-phase").textContent = m.phase; $("sup-phase-pill").textContent = "phase: " + m.phase;
    $("sup-iteration").textContent = m.iteration; $("sup-norm").textContent = fmt(m.error_mean_abs, 3);
    fillPose($("sup-error").querySelector("tbody tr"), m.error);
    $("sup-message").textContent = m.message;
  }

  const handlers = {
    "/semvs/console/services": (m) => {
      const tb = $("health-table").querySelector("tbody");
      tb.textContent = "";
      state.health = {};
      for (const s of m.services) {
        state.health[s.service] = s;
        const tr = document.createElement("tr");
        tr.dataset.service = s.service;
        tr.dataset.level = s.alive ? s.level : "GONE";
        const cells = [s.service, s.lifecycle.replace("LIFECYCLE_", "").toLowerCase(),
          s.alive ? s.level.replace("HEALTH_", "").toLowerCase() : "gone", String(s.pid), s.message];
        cells.forEach((c, i) => { const td = document.createElement("td"); td.textContent = c; tr.appendChild(td); });
        tr.children[2].className = s.alive ? "lvl-" + s.level : "gone";
        tb.appendChild(tr);
      }
    },
    "/semvs/stage/state": (m) => { state.stage = m; later("stage", renderStage); },
    "/semvs/supervisor/status": (m) => {
      state.supervisor = m;
      const e = m.error, t = now_s();
      plots.poseT.push(t, [e.x_um, e.y_um, e.z_um]);
      plots.poseR.push(t, [e.rx_rad * DEG, e.ry_rad * DEG, e.rz_rad * DEG]);
      later("supervisor", renderSupervisor);
    },

    "/semvs/servo/output": (m) => {
      const t = now_s(), w = m.twist;
      plots.i.push(t, [m.error_mean_abs]);
      plots.vel.push(t, [w.vx_um_s, w.vy_um_s, w.vz_um_s, w.wz_rad_s * DEG]);
    },
    "/semvs/dfd/estimate": (m) => plots.g.push(now_s(), [m.gradient_g]),
    "/semvs/autofocus/progress": (m) => {
      $("af-wd").textContent = fmt(m.working_distance_mm, 4); $("af-images").textContent = m.images;
      $("af-g").textContent = fmt(m.g, 3); $("af-eps").textContent = fmt(m.epsilon, 4);
      $("af-progress").value = m.images;
    },
    "/semvs/imaging/state": (m) => { $("frame-info").textContent = `${m.width}×${m.height}, ×${fmt(m.magnification, 0)}, WD ${fmt(m.working_distance_mm, 3)} mm`; },
    "/semvs/console/replies": (m) => {
      state.replies.push(m);
      const r = m.reply, st = r.status;
      let text = `${m.service}: ${st.code.replace("REPLY_", "")} ${st.message}`;
      if ("converged" in r && m.final) {
        text += ` — converged ${r.converged}, ${r.iterations} iterations, final error x ${fmt(r.final_error.x_um)} y ${fmt(r.final_error.y_um)} z ${fmt(r.final_error.z_um)} µm`;
        $("sup-result").textContent = r.converged ? `converged (${r.iterations} it.)` : "not converged";
        $("sup-result").dataset.converged = String(r.converged);
        loadReports();
      }
      log(text, st.code === "REPLY_OK" ? "ok" : st.code === "REPLY_ACCEPTED" ? "" : "err");
    },
    "/semvs/imaging/frame/compressed": (m) => paint($("frame"), m, true),
    "/semvs/servo/error_image/compressed": (m) => { paint($("error-image"), m, false); $("err-info").textContent = "seq " + m.seq; },
  };
  function onMessage(topic, m) { const h = handlers[topic]; if (h) h(m); }

  // Latest-only painting: a frame arriving while one decodes replaces the waiting one.
  const painting = new Map();
  function paint(canvas, m, measure) {
    const slot = painting.get(canvas) || { busy: false, next: null };
    painting.set(canvas, slot);
    if (slot.busy) { slot.next = m; return; }
    slot.busy = true;
    const bin = atob(m.data), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
    createImageBitmap(new Blob([bytes], { type: "image/" + m.format })).then((bmp) => {
      if (canvas.width !== bmp.width || canvas.height !== bmp.height) { canvas.width = bmp.width; canvas.height = bmp.height; }
      canvas.getContext("2d").drawImage(bmp, 0, 0);
      requestAnimationFrame(() => {
        canvas.dataset.frames = String(Number(canvas.dataset.frames) + 1);
        if (measure) {
          state.framesPainted += 1;
          const stamp_ms = m.timestamp.sec * 1e3 + m.timestamp.nsec / 1e6;
          state.latencies_ms.push(Date.now() - stamp_ms);
          if (state.latencies_ms.length > 1000) state.latencies_ms.shift();
        }
      });
    }).catch((e) => log("frame decode: " + e.message, "err")).finally(() => {
      slot.busy = false;
      if (slot.next) { const n = slot.next; slot.next = null; paint(canvas, n, measure); }
    });
  }

  // ---- commands ----
  function confirmMove(title, text) {
    return new Promise((resolve) => {
      $("confirm-title").textContent = title; $("confirm-text").textContent = text; $("confirm").hidden = false;
      const done = (ok) => { $("confirm").hidden = true; $("confirm-ok").onclick = $("confirm-cancel").onclick = null; resolve(ok); };
      $("confirm-ok").onclick = () => done(true); $("confirm-cancel").onclick = () => done(false);
      $("confirm-ok").focus();
    });
  }
  function run(name, request, what) {
    log(`${what} …`);
    return call(name, request).then((rep) => {
      const st = rep.status || { code: "REPLY_OK", message: "" };
      log(`${what}: ${String(st.code).replace("REPLY_", "")} ${st.message || ""}`, st.code === "REPLY_REFUSED" || st.code === "REPLY_ERROR" ? "err" : "");
      return rep;
    }).catch((e) => log(`${what}: refused — ${e.message}`, "err"));
  }
  const num = (id) => { const v = parseFloat($(id).value); return Number.isFinite(v) ? v : 0; };

  $("btn-autofocus").onclick = () => run("/semvs/supervisor", { kind: "SUP_AUTOFOCUS" }, "AUTOFOCUS");
  $("btn-teach").onclick = async () => {
    if (await confirmMove("TEACH the goal", "The current pose becomes the goal. Teaching samples G at ±0.15 and ±0.3 DoF about it: the stage moves and comes back. Go on?"))
      run("/semvs/supervisor", { kind: "SUP_TEACH" }, "TEACH");
  };
  $("btn-position").onclick = async () => {
    const off = { x_um: num("off-x"), y_um: num("off-y"), z_um: num("off-z"),
      rx_rad: num("off-rx") / DEG, ry_rad: num("off-ry") / DEG, rz_rad: num("off-rz") / DEG };
    const mode = $("pos-mode").value, law = $("pos-law").value;
    const modeText = $("pos-mode").selectedOptions[0].textContent, lawText = $("pos-law").selectedOptions[0].textContent;
    const text = `The stage moves to the start offset (x ${off.x_um}, y ${off.y_um}, z ${off.z_um} µm; rx ${num("off-rx")}, ry ${num("off-ry")}, rz ${num("off-rz")}°) from the goal, then servos back in ${modeText} mode with the ${lawText} law. Go on?`;
    if (await confirmMove("POSITION", text))
      run("/semvs/supervisor", { kind: "SUP_POSITION", move_to_start: true, start_offset: off, mode, law,
        coarse: $("pos-coarse").checked, max_iterations: Math.max(0, Math.round(num("pos-max"))) }, "POSITION");
  };
  $("btn-grab").onclick = () => run("/semvs/imaging/grab", { count: 1 }, "GRAB");
  $("btn-abort").onclick = () => run("/semvs/supervisor", { kind: "SUP_ABORT" }, "ABORT");
  $("btn-stop").onclick = () => run("/semvs/stage/stop", { reason: "STAGE STOP button" }, "STAGE STOP");
  $("btn-move").onclick = async () => {
    const t = { x_um: num("mv-x"), y_um: num("mv-y"), z_um: num("mv-z"), rx_rad: 0, ry_rad: 0, rz_rad: num("mv-rz") / DEG };
    if (await confirmMove("Relative stage move", `The stage moves by x ${t.x_um}, y ${t.y_um}, z ${t.z_um} µm, rz ${num("mv-rz")}°. Go on?`))
      run("/semvs/stage/command", { kind: "STAGE_MOVE_RELATIVE", target: t }, "MOVE");
  };

  // ---- reports ----
  function loadReports() {
    fetch("/api/reports?token=" + encodeURIComponent(token)).then((r) => (r.ok ? r.json() : Promise.reject(new Error(r.status + " " + r.statusText))))
      .then((j) => {
        const ul = $("reports-list"); ul.textContent = "";
        if (!j.runs.length) { ul.innerHTML = '<li class="dim">no reports yet</li>'; return; }
        for (const run of j.runs) {
          const li = document.createElement("li"), a = document.createElement("a");
          a.textContent = run.name; a.target = "_blank";
          a.href = (run.report || "/reports/" + run.name + "/" + (run.files[0] || "")) + "?token=" + encodeURIComponent(token);
          li.appendChild(a);
          const small = document.createElement("span"); small.className = "dim"; small.textContent = `  ${run.files.length} files`;
          li.appendChild(small); ul.appendChild(li);
        }
      }).catch((e) => { $("reports-list").innerHTML = ""; const li = document.createElement("li"); li.className = "dim"; li.textContent = "reports: " + e.message; $("reports-list").appendChild(li); });
  }
  $("btn-reports").onclick = loadReports;

  connect();
  loadReports();
})();
