// rehabkit console: shared helpers (no framework, no CDN)
"use strict";

const rk = {};

rk.nav = function (active) {
  const pages = [["/", "Home"], ["/patients", "Patients"], ["/therapy", "Ankle therapy"], ["/design", "Ankle design"],
                 ["/assessment", "Assessment"], ["/biped", "Biped"], ["/shoulder", "Shoulder"], ["/studies", "Studies"]];
  const header = document.createElement("header");
  header.innerHTML = '<span class="brand">rehabkit</span>' + pages.map(([href, label]) =>
    `<a href="${href}" class="${href === active ? "active" : ""}">${label}</a>`).join("");
  document.body.prepend(header);
  rk.auth = rk.refreshAuth(header);
};

// who is signed in (GET /api/auth/state), asked only when the readable cookie says someone is; the header shows it
rk.refreshAuth = async function (header) {
  header = header || document.querySelector("header");
  if (!document.cookie.split("; ").some((c) => c.startsWith("rehabkit_user="))) { rk.csrf = null; return null; }
  let state = null;
  try { state = await rk.get("/api/auth/state"); } catch (e) { return null; }
  rk.csrf = state.csrf;
  let who = header.querySelector(".who");
  if (!who) { who = document.createElement("span"); who.className = "who"; header.append(who); }
  who.textContent = state.signed_in ? `${state.signed_in.display_name || state.signed_in.username} (${state.signed_in.role})` : "";
  return state;
};

// a fresh idempotency key (crypto.getRandomValues: also on a plain-http page, where randomUUID is missing)
rk.newKey = function () {
  return Array.from(crypto.getRandomValues(new Uint8Array(16)), (b) => b.toString(16).padStart(2, "0")).join("");
};

// the signed-in session's CSRF token (GET /api/auth/state): sent with every request that changes something
rk.csrf = null;

// a JSON request; key: an idempotency key (one per press of Run, the same for the retries below: the server starts
// one job)
rk.send = async function (method, url, body, key) {
  let res;
  const headers = { "Content-Type": "application/json" };
  if (key) { headers["Idempotency-Key"] = key; }
  if (rk.csrf) { headers["X-CSRF-Token"] = rk.csrf; }
  const init = { method, headers };
  if (body !== undefined) { init.body = JSON.stringify(body); }
  // 429: the console is computing as much as it admits; wait as long as it says (Retry-After), a few times
  for (let attempt = 0; ; attempt++) {
    res = await fetch(url, init);
    if (res.status !== 429 || attempt >= 5 || url === "/api/auth/login") { break; }
    const wait = Math.min(10, Number(res.headers.get("Retry-After")) || 1);
    await new Promise((r) => setTimeout(r, 1000 * wait));
  }
  const data = await res.json().catch(() => ({ detail: res.statusText }));
  if (!res.ok) { const e = new Error(data.detail || res.statusText); e.status = res.status; throw e; }
  return data;
};

// POST JSON (see rk.send)
rk.post = (url, body, key) => rk.send("POST", url, body === undefined ? {} : body, key);

rk.get = async function (url) {
  const res = await fetch(url);
  const data = await res.json();
  if (!res.ok) { const e = new Error(data.detail || res.statusText); e.status = res.status; throw e; }
  return data;
};

// poll a job until it is done; onProgress(progress 0..1, message)
rk.waitJob = async function (job, onProgress) {
  for (;;) {
    const s = await rk.get(`/api/jobs/${job.id}`);
    onProgress(s.progress, s.message);
    if (s.status === "done") { return s; }
    if (s.status === "failed") { throw new Error(s.error || "the job failed"); }
    await new Promise((r) => setTimeout(r, 250));
  }
};

// One job at a time from a button: it is disabled from the press until the job has ended (refused, failed or
// finished), whatever else would enable it meanwhile (a validation answering); ready() says whether the page allows a
// run at all (the therapy page: its last validation passed). run(task) calls task(key) with a fresh idempotency key.
rk.runner = function (button, ready = () => true) {
  let busy = false;
  const runner = {
    get busy() { return busy; },
    refresh() { button.disabled = busy || !ready(); },
    async run(task) {
      if (busy) { return undefined; }  // a second press (or Enter) while a job is being submitted or runs
      busy = true;
      button.disabled = true;
      try { return await task(rk.newKey()); } finally { busy = false; runner.refresh(); }
    },
  };
  return runner;
};

rk.progress = function (root) {
  const bar = root.querySelector(".progress"), fill = bar.firstElementChild, label = root.querySelector(".progress-label");
  return {
    show() { bar.style.display = "block"; bar.classList.remove("warn"); fill.style.width = "0"; label.textContent = ""; },
    set(p, msg) { fill.style.width = `${Math.round(100 * p)}%`; label.textContent = `${Math.round(100 * p)} % ${msg}`; },
    warn() { bar.classList.add("warn"); },  // the job ended, but not as planned (a safety stop)
  };
};

// a message: ok (green), bad (red: refused, failed) or "warn" (amber: it ran, but stopped)
rk.message = function (el, text, ok) {
  el.textContent = text;
  el.className = "msg " + (ok === "warn" ? "warn" : ok ? "ok" : "bad");
  el.classList.remove("hidden");
};

// the headline of a session: completed in green; a safety stop as an amber warning, with why, its category and when;
// returns whether it stopped. extra: a further line (a live session's cause: "the E-STOP was pressed")
rk.outcome = function (el, o, extra) {
  const more = () => { if (extra) { const m = document.createElement("span"); m.className = "cause"; m.textContent = extra; el.append(" ", m); } };
  if (!o.stopped) { rk.message(el, o.text, true); more(); return false; }
  rk.message(el, "", "warn");
  const head = document.createElement("strong"), detail = document.createElement("span");
  head.textContent = `Stopped: ${o.reason}, ${o.category}, at t = ${o.time_s.toFixed(3)} s`;
  detail.textContent = o.text;
  el.append(head, detail);
  more();
  return true;
};

rk.formData = function (form) {
  const out = {};
  for (const el of form.elements) {
    if (!el.name) { continue; }
    if (el.type === "checkbox") { out[el.name] = el.checked; }
    else if (el.value === "") { continue; }
    else if (el.type === "number") { out[el.name] = Number(el.value); }
    else { out[el.name] = el.value; }
  }
  return out;
};

rk.metricsTable = function (el, metrics) {
  const rows = Object.entries(metrics).filter(([, v]) => typeof v !== "object" || v === null).map(([k, v]) =>
    `<tr><td>${k}</td><td>${typeof v === "number" ? Number(v.toPrecision(5)) : String(v)}</td></tr>`);
  el.innerHTML = `<table class="metrics">${rows.join("")}</table>`;
};

rk.column = (rows, j) => rows.map((r) => r[j]);

rk.lines = function (el, title, x, series, ytitle) {
  Plotly.newPlot(el, series.map((s) => ({ x, y: s.y, name: s.name, mode: "lines", line: s.line || {} })), {
    title: { text: title, font: { size: 14 } }, margin: { t: 40, l: 55, r: 10, b: 40 },
    xaxis: { title: { text: "time (s)" } }, yaxis: { title: { text: ytitle } }, legend: { orientation: "h", y: -0.2 },
  }, { responsive: true, displaylogo: false });
};

// a frame-by-frame animation driven by a slider and a play button under the plot; a new animation of the same
// plot (a re-run) replaces the controls of the last one and stops its timer
rk.animate = function (el, count, draw, times, label_of) {
  if (el.rkAnimation) { el.rkAnimation.stop(); el.rkAnimation.ctl.remove(); }
  const ctl = document.createElement("div");
  ctl.className = "animation";
  ctl.innerHTML = `<button class="secondary" type="button">Play</button> <input type="range" min="0" max="${count - 1}" value="0" style="width:60%"> <span></span>`;
  el.after(ctl);
  const [btn, slider, label] = [ctl.querySelector("button"), ctl.querySelector("input"), ctl.querySelector("span")];
  let timer = null;
  el.rkAnimation = { ctl, stop() { if (timer) { clearInterval(timer); timer = null; } } };
  const show = (k) => { draw(k); slider.value = k; label.textContent = label_of ? label_of(k) : `t = ${times[k].toFixed(2)} s`; };
  slider.oninput = () => show(Number(slider.value));
  btn.onclick = () => {
    if (timer) { clearInterval(timer); timer = null; btn.textContent = "Play"; return; }
    btn.textContent = "Pause";
    timer = setInterval(() => { const k = (Number(slider.value) + 1) % count; show(k); }, 80);
  };
  show(0);
};
