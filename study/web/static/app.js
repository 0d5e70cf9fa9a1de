// The participant's page: one websocket to the study server, one section per page.
// Everything shown is set with textContent or DOM nodes, never innerHTML. Frames are binary
// messages: 4-byte header length, JSON header, then a JPEG (or nothing: the page draws the state).
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const SVG = "http://www.w3.org/2000/svg";
  const FINAL = new Set(["thanks", "stopped", "replaced"]);
  const SYMBOL = { ArrowUp: "\u2191", ArrowDown: "\u2193", ArrowLeft: "\u2190", ArrowRight: "\u2192" };
  const WORD = { ArrowUp: "Up", ArrowDown: "Down", ArrowLeft: "Left", ArrowRight: "Right" };

  let ws = null;
  let retry = 500;
  let page = null;          // the current page message
  let keyId = 0;            // key events, numbered; the server echoes the one whose effect a frame shows
  const held = new Set();
  let watched = new Set();  // the keys this condition uses
  const pending = new Map(); // key event id -> performance.now() when it happened
  let latest = null;        // the newest decoded frame, drawn at the next animation frame
  let drawScheduled = false;
  let lastT = -1;
  let confirmSeq = null;
  let sentTlx = null;       // the NASA-TLX answers sent and not yet acknowledged: {seq, message}
  let arrival = null;       // {t, at} of the last frame received, and the intervals not yet reported
  let intervals = [];

  // ------------------------------------------------------------------ helpers

  function el(tag, props, ...children) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(props || {})) {
      if (k === "text") node.textContent = v;
      else if (k === "class") node.className = v;
      else node.setAttribute(k, v);
    }
    for (const child of children) node.append(child);
    return node;
  }

  function svg(tag, attrs) {
    const node = document.createElementNS(SVG, tag);
    for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, String(v));
    return node;
  }

  function paragraphs(container, texts) {
    container.replaceChildren(...(texts || []).map((t) => el("p", { text: t })));
  }

  function norm(key) { return key.length === 1 ? key.toLowerCase() : key; }

  function symbol(key) { return SYMBOL[key] || (key === " " ? "Space" : key.length === 1 ? key.toUpperCase() : key); }

  function send(message) {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(message));
  }

  function act(action) {
    if (!page) return;
    for (const b of document.querySelectorAll(`#${page.page} button`)) b.disabled = true;
    send({ type: "action", seq: page.seq, action });
  }

  // ------------------------------------------------------------------ the connection

  function connect() {
    const token = new URLSearchParams(location.search).get("token");
    const scheme = location.protocol === "https:" ? "wss://" : "ws://";
    ws = new WebSocket(scheme + location.host + "/ws" + (token ? "?token=" + encodeURIComponent(token) : ""));
    ws.binaryType = "arraybuffer";
    ws.onopen = () => { retry = 500; $("offline").hidden = true; sendKeys(); };
    ws.onmessage = (event) => {
      if (typeof event.data === "string") onText(event.data);
      else onFrame(event.data);
    };
    ws.onclose = () => {
      ws = null;
      if (page && FINAL.has(page.page)) return;
      $("offline").hidden = false;
      setTimeout(connect, retry);
      retry = Math.min(retry * 2, 4000);
    };
  }

  function onText(text) {
    let msg;
    try { msg = JSON.parse(text); } catch (e) { return; }
    if (msg.type === "page") showPage(msg);
    else if (msg.type === "tlx_refused" && page && page.page === "tlx" && msg.seq === page.seq) {
      sentTlx = null;
      showTlxErrors(msg.problems);
    } else if (msg.type === "tlx_saved" && page && page.page === "tlx" && msg.seq === page.seq) {
      sentTlx = null;
      tlxSaved();
    }
    else if (msg.type === "replaced") showPage({ type: "page", page: "replaced", seq: -1 });
  }

  // ------------------------------------------------------------------ pages

  function showPage(msg) {
    const same = page && page.seq === msg.seq && page.page === msg.page;
    page = msg;
    const body = document.body.dataset;
    body.page = msg.page;
    body.seq = String(msg.seq);
    body.condition = msg.condition ? msg.condition.id : "";
    body.round = msg.round ? String(msg.round) : "";
    body.ready = msg.ready ? "true" : "false";
    if ($("confirm").open) $("confirm").close();
    watched = new Set(msg.condition ? msg.condition.layout.filter((k) => k.used).map((k) => k.key) : []);
    // The same questionnaire again means the connection was lost meanwhile; answers sent and not
    // acknowledged may have been lost with it, so they go again (the server takes the first copy).
    if (sentTlx && (msg.page !== "tlx" || sentTlx.seq !== msg.seq)) sentTlx = null;
    if (sentTlx && same) send(sentTlx.message);
    if (msg.page !== "tlx" || !same) {
      const render = { welcome: renderWelcome, start: renderStart, episode: renderEpisode, summary: renderSummary,
                       tlx: renderTlx, thanks: renderThanks, stopped: renderStopped }[msg.page];
      if (render) render(msg);
    }
    for (const section of document.querySelectorAll("main > section")) section.hidden = section.id !== msg.page;
    if (FINAL.has(msg.page) && ws) ws.onclose = null;
  }

  function partText(c) { return c.practice ? "Getting started" : `Part ${c.part} of ${c.parts}`; }

  function doneLabel(c) { return c.learns ? "I\u2019m done teaching" : "I\u2019m done with this part"; }

  function showGoal(node, c) {
    node.textContent = c.goal ? `Goal: ${c.goal}` : "";
    node.hidden = !c.goal;
  }

  function setDoneLabels(c) {
    for (const b of document.querySelectorAll(".done-label")) b.textContent = doneLabel(c);
    $("confirm-text").textContent = "You will not be able to come back to it. " + (c.learns
      ? "Finish when the agent no longer improves." : "Finish when you have shown all you can.");
  }

  function renderWelcome(msg) {
    paragraphs($("welcome-text"), msg.paragraphs);
    $("continue").disabled = false;
  }

  function renderStart(msg) {
    const c = msg.condition;
    $("start-part").textContent = partText(c);
    $("start-label").textContent = c.label;
    showGoal($("start-goal"), c);
    setDoneLabels(c);
    $("restart-note").hidden = !msg.note;
    $("restart-note").textContent = msg.note || "";
    paragraphs($("start-instructions"), c.paragraphs);
    keyPicture($("start-keys"), c.layout, 64);
    keyHelp($("start-key-help"), c.key_help);
    $("start-rounds").textContent = c.practice
      ? `Practice round ${msg.round} of ${c.max_rounds}.`
      : `Round ${msg.round} of at most ${c.max_rounds}. When ${c.learns ? "the agent no longer improves" :
          "you have shown all you can"}, press \u201c${doneLabel(c)}\u201d (from round 2 on).`;
    const button = $("start-button");
    button.disabled = !msg.ready;
    button.textContent = msg.ready ? `Start round ${msg.round}` + (spaceFree() ? " (Space)" : "") : "Start";
    $("preparing").hidden = !!msg.ready;
  }

  function renderEpisode(msg) {
    const c = msg.condition;
    lastT = -1;
    latest = null;
    arrival = null;
    intervals = [];
    pending.clear();
    $("episode-part").textContent = `${partText(c)}: ${c.label}`;
    $("episode-round").textContent = c.practice ? `Practice round ${msg.round} of ${c.max_rounds}`
      : `Round ${msg.round} of at most ${c.max_rounds}`;
    $("side-title").textContent = c.learns ? "Your feedback now" : "Your keys now";
    showGoal($("episode-goal"), c);
    setDoneLabels(c);
    keyPicture($("episode-keys"), c.layout, 44);
    keyHelp($("episode-key-help"), c.key_help);
    $("done-box").hidden = c.practice || !msg.can_end;
    $("done").disabled = false;
    $("time-fill").style.width = "0%";
    showFeedback([]);
    const canvas = $("view");
    canvas.getContext("2d").clearRect(0, 0, canvas.width, canvas.height);
  }

  function renderSummary(msg) {
    const c = msg.condition;
    $("summary-part").textContent = `${partText(c)}: ${c.label}`;
    $("summary-title").textContent = (c.practice ? "Practice round " : "Round ") + `${msg.round} finished`;
    $("score").textContent = Number(msg.score).toFixed(1);
    $("summary-cause").textContent = msg.cause || "";
    setDoneLabels(c);
    const [lo, hi] = msg.score_range;
    const share = Math.max(0, Math.min(1, (Number(msg.score) - lo) / (hi - lo)));
    $("score-fill").style.width = `${(100 * share).toFixed(1)}%`;
    $("score-range").textContent = `Scores run from about ${lo} (worst) to ${hi} (best).`;
    const left = msg.rounds_left;
    $("rounds-left").textContent = msg.last ? `That was the last ${c.practice ? "practice round" : "round of this part"}.`
      : `${left} more round${left === 1 ? "" : "s"} at most.`;
    $("next").disabled = false;
    $("next").textContent = (msg.last ? "Continue" : "Next round") + (spaceFree() ? " (Space)" : "");
    $("summary-done").hidden = !msg.can_stop;
    $("summary-done").disabled = false;
  }

  function renderThanks(msg) { paragraphs($("thanks-text"), msg.paragraphs); }

  function renderStopped(msg) { $("stopped-text").textContent = msg.text || ""; }

  function keyHelp(list, lines) { list.replaceChildren(...lines.map((t) => el("li", { text: t }))); }

  function keyPicture(container, layout, unit) {
    const pad = 6;
    const width = Math.max(1, ...layout.map((k) => k.x + k.w)) * unit + 2 * pad;
    const height = Math.max(1, ...layout.map((k) => k.y + 1)) * unit + 2 * pad;
    const picture = svg("svg", { viewBox: `0 0 ${width} ${height}`, width, height, role: "img" });
    for (const k of layout) {
      const g = svg("g", { "data-key": k.key, class: k.used ? "key used" : "key unused" });
      const x = pad + k.x * unit, y = pad + k.y * unit, w = k.w * unit - 6, h = unit - 6;
      g.append(svg("rect", { x, y, width: w, height: h, rx: unit / 8 }));
      const label = svg("text", { x: x + w / 2, y: y + h / 2, "dominant-baseline": "central", "text-anchor": "middle",
                                  "font-size": unit * (k.label.length > 2 ? 0.3 : 0.45) });
      label.textContent = k.label;
      g.append(label);
      picture.append(g);
    }
    container.replaceChildren(picture);
  }

  function showFeedback(keys) {
    const on = new Set(keys);
    for (const g of document.querySelectorAll("#episode-keys g")) g.classList.toggle("held", on.has(g.dataset.key));
    const text = $("feedback-text");
    const learns = page && page.condition && page.condition.learns;
    text.textContent = keys.length ? (learns ? "Giving feedback: " : "Keys held: ")
        + keys.map((k) => `${symbol(k)} ${WORD[k] || ""}`.trim()).join(" + ")
      : (learns ? "No key held: no feedback" : "No key held");
    text.className = keys.length ? "feedback on" : "feedback none";
    document.querySelector("#episode .view-box").classList.toggle("giving", keys.length > 0);
  }

  // ------------------------------------------------------------------ frames

  function onFrame(buffer) {
    if (!page || page.page !== "episode") return;
    const view = new DataView(buffer);
    const n = view.getUint32(0);
    let header;
    try { header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, n))); } catch (e) { return; }
    if (header.run !== page.run) return;
    const now = performance.now();
    if (arrival && header.t === arrival.t + 1) intervals.push(now - arrival.at);
    arrival = { t: header.t, at: now };
    if (intervals.length >= 10) { send({ type: "frames", run: page.run, samples: intervals }); intervals = []; }
    if (buffer.byteLength > 4 + n) {
      createImageBitmap(new Blob([new Uint8Array(buffer, 4 + n)], { type: "image/jpeg" }))
        .then((bitmap) => queueFrame({ header, bitmap }))
        .catch(() => {});
    } else {
      queueFrame({ header, bitmap: null });
    }
  }

  function queueFrame(frame) {
    if (latest && latest.bitmap && latest.header.t < frame.header.t) latest.bitmap.close();
    if (!latest || latest.header.t < frame.header.t) latest = frame;
    if (!drawScheduled) { drawScheduled = true; requestAnimationFrame(draw); }
  }

  function draw() {
    drawScheduled = false;
    const frame = latest;
    latest = null;
    if (!frame || frame.header.t <= lastT || !page || page.page !== "episode" || frame.header.run !== page.run) return;
    lastT = frame.header.t;
    const canvas = $("view");
    const ctx = canvas.getContext("2d");
    if (frame.bitmap) {
      if (canvas.width !== frame.bitmap.width || canvas.height !== frame.bitmap.height) {
        canvas.width = frame.bitmap.width;
        canvas.height = frame.bitmap.height;
      }
      ctx.drawImage(frame.bitmap, 0, 0);
      frame.bitmap.close();
    } else if (page.draw === "reacher") {
      drawReacher(canvas, ctx, frame.header.obs);
    } else if (page.draw === "fishing") {
      window.drawFishing(canvas, ctx, frame.header.obs);
    }
    showFeedback(frame.header.keys || []);
    $("time-fill").style.width = `${Math.min(100, (100 * (frame.header.t + 1)) / page.max_steps)}%`;
    const now = performance.now();
    const samples = [];
    for (const [id, t] of pending) {
      if (id <= frame.header.ack) { samples.push(now - t); pending.delete(id); }
    }
    if (samples.length) send({ type: "latency", run: page.run, samples });
  }

  function drawReacher(canvas, ctx, obs) {
    // Top-down: x to the right, y up (the directions the arrow keys name); the arena's walls are at +-0.3 m.
    if (canvas.width !== 480 || canvas.height !== 480) { canvas.width = 480; canvas.height = 480; }
    const s = 480 / 0.7, c = 240;
    const X = (x) => c + x * s, Y = (y) => c - y * s;
    ctx.fillStyle = "#f4f4f0";
    ctx.fillRect(0, 0, 480, 480);
    ctx.strokeStyle = "#e4e4dc";
    ctx.lineWidth = 1;
    for (let g = -0.3; g <= 0.301; g += 0.05) {
      ctx.beginPath(); ctx.moveTo(X(g), Y(-0.3)); ctx.lineTo(X(g), Y(0.3)); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(X(-0.3), Y(g)); ctx.lineTo(X(0.3), Y(g)); ctx.stroke();
    }
    ctx.strokeStyle = "#d9669a";
    ctx.lineWidth = 0.02 * s;
    ctx.strokeRect(X(-0.3), Y(0.3), 0.6 * s, 0.6 * s);
    const q0 = Math.atan2(obs[2], obs[0]), q1 = Math.atan2(obs[3], obs[1]);
    const ex = 0.1 * Math.cos(q0), ey = 0.1 * Math.sin(q0);
    const tx = ex + 0.11 * Math.cos(q0 + q1), ty = ey + 0.11 * Math.sin(q0 + q1);
    const dot = (x, y, r, color) => { ctx.fillStyle = color; ctx.beginPath(); ctx.arc(X(x), Y(y), r, 0, 2 * Math.PI); ctx.fill(); };
    dot(obs[4], obs[5], 0.016 * s, "#d62828");
    ctx.strokeStyle = "#1d5f8a";
    ctx.lineCap = "round";
    ctx.lineWidth = 0.02 * s;
    ctx.beginPath(); ctx.moveTo(X(0), Y(0)); ctx.lineTo(X(ex), Y(ey)); ctx.lineTo(X(tx), Y(ty)); ctx.stroke();
    dot(0, 0, 0.015 * s, "#d9669a");
    dot(ex, ey, 0.008 * s, "#0f3d5c");
    dot(tx, ty, 0.013 * s, "#10a37f");
  }

  // ------------------------------------------------------------------ keys

  function spaceFree() { return !watched.has(" "); }

  function sendKeys() { if (keyId > 0) send({ type: "keys", id: keyId, keys: [...held] }); }

  function keyEvent() {
    keyId += 1;
    if (page && page.page === "episode") pending.set(keyId, performance.now());
    sendKeys();
  }

  function shortcut() {
    if (!page) return;
    if (page.page === "start" && page.ready && !$("start-button").disabled) act("start");
    else if (page.page === "summary" && !$("next").disabled) act("next");
    else if (page.page === "welcome" && !$("continue").disabled) act("continue");
  }

  // A focused control (a button, a radio) owns Space and Enter: the page-wide shortcut must not act too.
  function controlFocused() {
    const f = document.activeElement;
    return !!f && f !== document.body && f.matches("button, input, select, textarea, a[href], [tabindex]");
  }

  document.addEventListener("keydown", (event) => {
    if (!page || page.page === "tlx" || $("confirm").open) return;  // forms and dialogs keep their keys
    const key = norm(event.key);
    if (key === " " && spaceFree() && controlFocused()) return;
    if (key === " " && spaceFree()) {
      event.preventDefault();
      if (!event.repeat) shortcut();
      return;
    }
    if (!watched.has(key)) return;
    event.preventDefault();
    if (event.repeat || held.has(key)) return;
    held.add(key);
    keyEvent();
  });

  document.addEventListener("keyup", (event) => {
    const key = norm(event.key);
    if (held.delete(key)) keyEvent();
  });

  function releaseAll() { if (held.size) { held.clear(); keyEvent(); } }
  window.addEventListener("blur", releaseAll);
  document.addEventListener("visibilitychange", () => { if (document.hidden) releaseAll(); });

  // ------------------------------------------------------------------ NASA-TLX

  function renderTlx(msg) {
    $("tlx-label").textContent = "About: " + msg.label;
    const scale = msg.scale;
    const values = [];
    for (let v = scale.min; v <= scale.max; v += scale.step) values.push(v);
    const numbered = values.length <= 11;
    const items = msg.subscales.map((s) => {
      const ticks = values.map((v) => el("label", { class: "tick", title: String(v) },
        el("input", { type: "radio", name: s.id, value: String(v), "aria-label": `${s.title}: ${v}` }),
        el("span", { text: numbered ? String(v) : "" })));
      const box = el("fieldset", { class: "tlx-item", "data-item": s.id },
        el("legend", { text: s.title }),
        el("p", { class: "question", text: s.question }));
      if (s.note) box.append(el("p", { class: "direction", text: s.note }));
      box.append(el("div", { class: "scale" + (numbered ? "" : " fine") },
        el("span", { class: "end low", text: s.low }), el("div", { class: "ticks" }, ...ticks),
        el("span", { class: "end high", text: s.high })));
      box.append(el("p", { class: "item-error", hidden: "" }));
      return box;
    });
    $("tlx-items").replaceChildren(...items);
    const pairsBox = $("tlx-pairs-box");
    pairsBox.hidden = !msg.pairs;
    if (msg.pairs) {
      $("tlx-pair-instruction").textContent = msg.pair_instruction;
      $("tlx-pairs").replaceChildren(...msg.pairs.map((p, i) => el("fieldset", { class: "pair", "data-item": p.key },
        el("legend", { text: `${i + 1} of ${msg.pairs.length}` }),
        ...[p.left, p.right].map((id) => el("label", { class: "choice" },
          el("input", { type: "radio", name: p.key, value: id }), el("span", { text: msg.titles[id] }))),
        el("p", { class: "item-error", hidden: "" }))));
    }
    $("tlx-errors").hidden = true;
    lockTlx(false, "");
  }

  // After Submit the answers cannot change (a late change would be silently dropped); a refusal unlocks them.
  function lockTlx(locked, status) {
    for (const input of $("tlx-form").querySelectorAll("input")) input.disabled = locked;
    $("tlx-submit").disabled = locked;
    $("tlx-submit").textContent = "Submit answers";
    $("tlx-status").textContent = status;
    $("tlx-status").hidden = !status;
  }

  function tlxSaved() { lockTlx(true, "Saved \u2013 preparing the next part\u2026"); }

  function tlxValue(name) {
    for (const input of $("tlx-form").querySelectorAll("input[type=radio]")) {
      if (input.name === name && input.checked) return input.value;
    }
    return null;
  }

  function submitTlx(event) {
    event.preventDefault();
    if (!page || page.page !== "tlx") return;
    const ratings = {};
    const missing = {};
    for (const s of page.subscales) {
      const v = tlxValue(s.id);
      if (v === null) missing[s.id] = "Please choose a box on this scale.";
      else ratings[s.id] = Number(v);
    }
    let choices = null;
    if (page.pairs) {
      choices = {};
      for (const p of page.pairs) {
        const v = tlxValue(p.key);
        if (v === null) missing[p.key] = "Please choose one of the two.";
        else choices[p.key] = v;
      }
    }
    if (Object.keys(missing).length) { showTlxErrors(missing); return; }
    lockTlx(true, "Sending\u2026");
    sentTlx = { seq: page.seq, message: { type: "tlx", seq: page.seq, answers: { ratings, weights_choices: choices } } };
    send(sentTlx.message);
  }

  function showTlxErrors(problems) {
    for (const box of document.querySelectorAll("#tlx [data-item]")) {
      box.classList.remove("error");
      box.querySelector(".item-error").hidden = true;
    }
    const titles = page.titles || {};
    const lines = [];
    for (const [item, text] of Object.entries(problems || {})) {
      const box = [...document.querySelectorAll("#tlx [data-item]")].find((b) => b.dataset.item === item);
      const name = titles[item] || item.split("|").map((id) => titles[id] || id).join(" or ");
      if (box) {
        box.classList.add("error");
        const p = box.querySelector(".item-error");
        p.textContent = String(text);
        p.hidden = false;
      }
      lines.push(el("li", { text: `${name}: ${text}` }));
    }
    const errors = $("tlx-errors");
    errors.replaceChildren(el("p", { text: "Your answers were not accepted yet. Please check:" }), el("ul", {}, ...lines));
    errors.hidden = false;
    lockTlx(false, "");
    const first = document.querySelector("#tlx .error") || errors;
    first.scrollIntoView({ block: "center" });
  }

  // ------------------------------------------------------------------ buttons

  $("continue").addEventListener("click", () => act("continue"));
  $("start-button").addEventListener("click", () => act("start"));
  $("next").addEventListener("click", () => act("next"));
  $("tlx-form").addEventListener("submit", submitTlx);
  // The confirmation is a modal <dialog>: Escape closes it, focus stays inside, and returns to its opener.
  let opener = null;
  for (const id of ["done", "summary-done"]) {
    $(id).addEventListener("click", () => {
      confirmSeq = page.seq;
      opener = $(id);
      $("confirm").showModal();
      $("confirm-no").focus();
    });
  }
  $("confirm").addEventListener("close", () => {
    if (opener && !opener.closest("[hidden]")) opener.focus();
    opener = null;
  });
  $("confirm").addEventListener("keydown", (event) => {  // Tab cycles through the dialog's buttons only
    if (event.key !== "Tab") return;
    const items = [...$("confirm").querySelectorAll("button")];
    const i = items.indexOf(document.activeElement);
    event.preventDefault();
    items[(i + (event.shiftKey ? -1 : 1) + items.length) % items.length].focus();
  });
  $("confirm-no").addEventListener("click", () => { $("confirm").close(); });
  $("confirm-yes").addEventListener("click", () => {
    const seq = confirmSeq;
    $("confirm").close();
    if (page && page.seq === seq) act("done");
  });

  connect();
})();
