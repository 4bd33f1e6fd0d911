// The Move Tool (thesis chapter 6): lists the devices and objects, edits a request with completion
// of commands, device ids, object ids and parameters (§6.2.2), shows the engine's caret error
// under the input, submits, and lists the accepted moves with their live status and Continue /
// Pause / Abort (§6.2.3), next to the Object Viewer (§6.2.4).
//
// The editor validates nothing itself: the engine parses the request and says what is wrong and
// where, exactly as the command line does, so the tool and the engine never disagree on the
// language.

import { call, esc, num } from "/assets/api.js";
import { startViewer } from "/assets/viewer.js";

const $ = (id) => document.getElementById(id);
const input = $("request");
const popup = $("suggest");
const errorBox = $("error");
const table = $("moves");

let scene = null;
const moves = new Map(); // id -> move as the API shows it

// ---- completion (§6.2.2) -----------------------------------------------------------------

const UNITS = { length: ["mm", "cm", "um", "m"], speed: ["mm/s"], accel: ["mm/s^2"] };

/// Suggestions for the token being typed at the end of `before` (the text up to the caret):
/// {start, items: [{text, note}]}, where `start` is where the token begins.
function suggestionsFor(before) {
  const stmtStart = before.lastIndexOf(";") + 1;
  const stmt = before.slice(stmtStart);
  const m = /\S*$/.exec(stmt);
  const partial = m[0];
  const start = stmtStart + m.index;
  const done = stmt.slice(0, m.index).trim().split(/\s+/).filter(Boolean);
  const lang = scene.language;
  const bodies = scene.bodies;
  const objects = scene.objects;
  const byId = new Map(bodies.map((b) => [b.id, b]));
  const objectIds = new Set(objects.map((o) => o.id));
  let items = [];
  if (done.length === 0) {
    items = lang.commands.map((c) => ({ text: `${c} `, note: { move: "a device to a target, or a plate to a site", take: "grip an object", free: "let go" }[c] || "" }));
  } else {
    const cmd = done[0];
    const target = done[1] ? done[1].replace(/,$/, "") : null;
    if (done.length === 1) {
      if (cmd === "move") {
        items = bodies.map((b) => ({ text: `${b.id} `, note: `device · ${b.movable.join(", ")}` }))
          .concat(objects.filter((o) => o.movable).map((o) => ({ text: `${o.id}, `, note: "plate → a site" })));
      } else if (cmd === "take" || cmd === "free") {
        items = bodies.filter((b) => b.gripper).map((b) => ({ text: `${b.id} `, note: "gripper" }));
      }
    } else if (cmd === "move" && byId.has(target)) {
      items = parameterSuggestions(byId.get(target), done.slice(2), partial, lang);
    } else if (cmd === "move" && objectIds.has(target) && done.length === 2) {
      items = objects.filter((o) => !o.movable && o.id !== target)
        .map((o) => ({ text: `${o.id} `, note: "destination" }));
    } else if ((cmd === "take" || cmd === "free") && byId.has(target) && done.length === 2) {
      items = objects.filter((o) => o.movable).map((o) => ({ text: `${o.id} `, note: "object" }));
    }
  }
  const p = partial.toLowerCase();
  items = items.filter((s) => s.text.toLowerCase().startsWith(p) && s.text.trim() !== partial);
  return { start, items: items.slice(0, 40) };
}

/// Parameters of a `move DEVICE …` statement: each axis the device can be moved on (absolute and
/// relative), speed, accel and priority, not those given already; after a number, its units.
function parameterSuggestions(body, given, partial, lang) {
  const used = new Set(given.map((g) => g.split(/[+-]?=/)[0]));
  const eq = /^([a-z_]+)([+-]?=)(-?[0-9.]+)$/i.exec(partial);
  if (eq) {
    const [, name, op, value] = eq;
    const units = name === "speed" ? UNITS.speed : name === "accel" ? UNITS.accel : name === "priority" ? [] : UNITS.length;
    return units.map((u) => ({ text: `${name}${op}${value}${u} `, note: "unit" }));
  }
  const out = [];
  for (const a of body.movable) {
    if (used.has(a)) continue;
    const reach = body.reach[a];
    const note = reach ? `reach ${num(reach[0], 1)}..${num(reach[1], 1)} mm` : "";
    out.push({ text: `${a}=`, note }, { text: `${a}+=`, note: "relative" }, { text: `${a}-=`, note: "relative" });
  }
  for (const k of lang.keywords) if (!used.has(k)) out.push({ text: `${k}=`, note: { speed: "mm/s", accel: "mm/s^2", priority: "whole number" }[k] });
  return out;
}

let current = { start: 0, items: [] };
let active = -1;

function showSuggestions() {
  if (!scene) return;
  const caret = input.selectionStart ?? input.value.length;
  current = suggestionsFor(input.value.slice(0, caret));
  active = -1;
  if (!current.items.length || document.activeElement !== input) {
    popup.classList.add("hidden");
    return;
  }
  popup.innerHTML = current.items
    .map((s, i) => `<li role="option" data-index="${i}">${esc(s.text.trim())}<small>${esc(s.note || "")}</small></li>`)
    .join("");
  popup.classList.remove("hidden");
}

function highlight(i) {
  active = i;
  popup.querySelectorAll("li").forEach((li, k) => li.classList.toggle("active", k === i));
  const li = popup.querySelector("li.active");
  if (li) li.scrollIntoView({ block: "nearest" });
}

function accept(i) {
  const s = current.items[i];
  if (!s) return;
  const caret = input.selectionStart ?? input.value.length;
  const value = input.value.slice(0, current.start) + s.text + input.value.slice(caret);
  input.value = value;
  const at = current.start + s.text.length;
  input.setSelectionRange(at, at);
  input.focus();
  showSuggestions();
}

input.addEventListener("input", () => { hideError(); showSuggestions(); });
input.addEventListener("focus", showSuggestions);
input.addEventListener("click", showSuggestions);
input.addEventListener("blur", () => setTimeout(() => popup.classList.add("hidden"), 150));
input.addEventListener("keydown", (e) => {
  const open = !popup.classList.contains("hidden") && current.items.length > 0;
  if (e.key === "ArrowDown" && open) {
    e.preventDefault();
    highlight((active + 1) % current.items.length);
  } else if (e.key === "ArrowUp" && open) {
    e.preventDefault();
    highlight((active - 1 + current.items.length) % current.items.length);
  } else if (e.key === "Tab" && open) {
    e.preventDefault();
    accept(active >= 0 ? active : 0);
  } else if (e.key === "Enter") {
    e.preventDefault();
    if (open && active >= 0) accept(active);
    else submit();
  } else if (e.key === "Escape") {
    popup.classList.add("hidden");
  }
});
popup.addEventListener("mousedown", (e) => {
  const li = e.target.closest("li");
  if (li) {
    e.preventDefault();
    accept(Number(li.dataset.index));
  }
});

// ---- errors ---------------------------------------------------------------------------------

function hideError() { errorBox.classList.add("hidden"); }

/// Shows a refusal; a request-language error with the request line and a caret under the token.
function showError(err) {
  errorBox.querySelector(".message").textContent = err.message;
  const view = errorBox.querySelector(".caret-view");
  if (err.caret) {
    const lines = err.caret.request.split("\n");
    const line = lines[err.caret.line - 1] || "";
    view.textContent = `${line}\n${" ".repeat(err.caret.column)}${"^".repeat(err.caret.width)}`;
    view.classList.remove("hidden");
  } else {
    view.textContent = "";
    view.classList.add("hidden");
  }
  errorBox.classList.remove("hidden");
}

// ---- submitting and controlling (§6.2.3) ----------------------------------------------------

async function submit() {
  const request = input.value.trim();
  popup.classList.add("hidden");
  const res = await call("POST", "/api/moves", { request });
  if (!res.ok) {
    showError(res.data.error);
    return;
  }
  hideError();
  input.value = "";
  for (const m of res.data.moves) moves.set(m.id, m);
  render();
}
$("submit").addEventListener("click", submit);

async function control(id, act) {
  const res = await call("POST", `/api/moves/${id}/${act}`);
  if (!res.ok) {
    showError(res.data.error);
    return;
  }
  moves.set(res.data.id, res.data);
  render();
}

const ENDED = new Set(["done", "aborted", "failed"]);

function timeCell(m) {
  if (m.result) {
    if (!m.result.position) return num(m.result.time, 2);
    const p = m.result.position.map((v) => num(v, 1)).join(", ");
    return `${num(m.result.time, 2)} · at (${p})`;
  }
  if (m.window) return `${num(m.window[0], 2)} – ${num(m.window[1], 2)}`;
  return "";
}

/// Shows every move, newest first. Rows are updated in place (never rebuilt), so a button under
/// the mouse stays the same element while the status changes around it and no click is lost.
function render() {
  const rows = [...moves.values()].sort((a, b) => b.id - a.id);
  if (!rows.length) return;
  const empty = table.querySelector("tr.empty");
  if (empty) empty.remove();
  let before = table.firstElementChild;
  for (const m of rows) {
    let tr = table.querySelector(`tr[data-id="${m.id}"]`);
    if (!tr) {
      tr = document.createElement("tr");
      tr.dataset.id = String(m.id);
      tr.innerHTML = `<td>${m.id}</td><td class="req">${esc(m.request)}</td><td class="st"></td><td class="time"></td>
        <td class="ctl"><button data-act="resume" data-id="${m.id}">Continue</button>
        <button data-act="pause" data-id="${m.id}">Pause</button>
        <button data-act="abort" data-id="${m.id}">Abort</button></td>`;
    }
    if (tr !== before) table.insertBefore(tr, before);
    before = tr.nextElementSibling;
    const ended = ENDED.has(m.state);
    tr.dataset.state = m.state;
    const st = `<span class="state state-${m.state}">${m.state}</span>${m.reason ? `<div class="reason">${esc(m.reason)}</div>` : ""}`;
    const cell = tr.querySelector("td.st");
    if (cell.innerHTML !== st) cell.innerHTML = st;
    tr.querySelector("td.time").textContent = timeCell(m);
    tr.querySelector('button[data-act="resume"]').disabled = m.state !== "paused";
    tr.querySelector('button[data-act="pause"]').disabled = ended || m.state === "paused";
    tr.querySelector('button[data-act="abort"]').disabled = ended;
  }
}
table.addEventListener("click", (e) => {
  const b = e.target.closest("button[data-act]");
  if (b && !b.disabled) control(Number(b.dataset.id), b.dataset.act);
});

// ---- devices and objects ------------------------------------------------------------------

function insertWord(word) {
  const v = input.value;
  if (!v.trim()) input.value = `move ${word} `;
  else input.value = v + (v.endsWith(" ") ? "" : " ") + `${word} `;
  input.focus();
  input.setSelectionRange(input.value.length, input.value.length);
  showSuggestions();
}

function listScene(view) {
  $("devices").innerHTML = scene.bodies
    .map((b) => {
      const rgb = view ? view.colours.get(b.id) : [90, 90, 90];
      const axes = b.movable.join(", ");
      return `<li data-id="${esc(b.id)}" title="moves on ${axes}"><span class="dot" style="background:rgb(${rgb.join(",")})"></span>${esc(b.id)}${b.gripper ? " <small>(gripper)</small>" : ""}</li>`;
    })
    .join("");
  $("objects").innerHTML = scene.objects
    .map((o) => `<li data-id="${esc(o.id)}">${esc(o.id)}${o.movable ? " <small>(movable)</small>" : ""}</li>`)
    .join("");
  for (const ul of [$("devices"), $("objects")]) {
    ul.addEventListener("click", (e) => {
      const li = e.target.closest("li");
      if (li) insertWord(li.dataset.id);
    });
  }
}

async function main() {
  const res = await call("GET", "/api/scene");
  if (!res.ok) {
    showError(res.data.error);
    return;
  }
  scene = res.data;
  const status = $("status");
  const view = await startViewer($("viewer"), (t) => { status.textContent = t; }, {
    hello: (h) => { moves.clear(); for (const m of h.moves) moves.set(m.id, m); render(); },
    moves: (changed) => { for (const m of changed) moves.set(m.id, m); render(); },
  });
  listScene(view);
  document.body.dataset.ready = "true";
}
main();
