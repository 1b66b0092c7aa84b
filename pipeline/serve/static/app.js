// The frame debugger's page: every number comes from the server's JSON (pipeline.debug), nothing is computed here
// but the picture's pixel under the mouse.
"use strict";

const TOKEN = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
const state = { scene: null, object: 0, stage: null, offset: 0, limit: 50, pixel: null, width: 0, height: 0 };

function url(path, params = {}) {
  const q = new URLSearchParams({ ...params, token: TOKEN });
  return `${path}?${q}`;
}

async function api(path, params = {}, method = "GET") {
  const response = await fetch(url(path, params), { method });
  const json = (response.headers.get("content-type") || "").startsWith("application/json");
  const data = json ? await response.json() : { error: `${response.status}: ${await response.text()}` };
  if (!response.ok) {
    $("error").textContent = data.error;
    throw new Error(data.error);
  }
  $("error").textContent = "";
  return data;
}

function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== "") e.textContent = text;
  return e;
}

function fmt(v) {
  if (Array.isArray(v)) return "(" + v.map(fmt).join(", ") + ")";
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : String(Number(v.toPrecision(6)));
  if (v && typeof v === "object") return "{" + Object.entries(v).map(([k, x]) => `${k}: ${fmt(x)}`).join(", ") + "}";
  return String(v);
}

// --- the scene, its objects and the stage strip -----------------------------------------------------------
async function loadScene() {
  state.scene = await api("/api/scene");
  state.width = state.scene.width;
  state.height = state.scene.height;
  $("scene-file").textContent = `${state.scene.file.split("/").pop()} (${state.width} x ${state.height})`;
  $("scene-file").title = state.scene.file;
  if (state.width > 400) $("zoom").value = "1";          // a big frame at its own size
  const select = $("objects");
  state.scene.objects.forEach((o) => select.append(el("option", { value: o.index }, `${o.index}: ${o.name}`)));
  select.addEventListener("change", () => chooseObject(Number(select.value)));
  await chooseObject(0);
}

async function chooseObject(index) {
  state.object = index;
  const o = state.scene.objects[index];
  $("counts").textContent = Object.entries(o.counts).map(([k, v]) => `${k} ${v}`).join(", ");
  const strip = $("stages");
  strip.replaceChildren(...o.stages.map((s) => {
    const b = el("button", { "data-stage": s }, s);
    b.addEventListener("click", () => chooseStage(s));
    return b;
  }));
  await chooseStage(o.stages[o.stages.length - 1]);
  await spaces.load(index, state.scene.objects.length);
}

async function chooseStage(stage) {
  state.stage = stage;
  state.offset = 0;
  $("chunk").value = 0;
  for (const b of $("stages").children) b.classList.toggle("current", b.dataset.stage === stage);
  await Promise.all([showFramebuffer(), showRecord()]);
}

// --- the framebuffer --------------------------------------------------------------------------------------
function buffer() {
  return document.querySelector("input[name=buffer]:checked").value;
}

async function showFramebuffer() {
  const path = `/api/objects/${state.object}/framebuffer`;
  const info = await api(path, { stage: state.stage });
  const range = info.depth_range ? `; depth picture from ${fmt(info.depth_range[0])} (dark) to ${fmt(info.depth_range[1])}` : "";
  $("fb-when").textContent = (info.written ? "after the draw" : "as the draw found it") +
    (info.covered ? ", the draw's fragments in magenta" : "") + range;
  const img = $("fb");
  img.src = url(`${path}.png`, { stage: state.stage, buffer: buffer() });
  img.style.width = `${state.width * Number($("zoom").value)}px`;
  img.dataset.stage = state.stage;
}

function pixelUnder(event) {
  const img = $("fb");
  const box = img.getBoundingClientRect();            // the picture inside its border
  const x = Math.floor((event.clientX - box.left - img.clientLeft) / img.clientWidth * state.width);
  const row = Math.floor((event.clientY - box.top - img.clientTop) / img.clientHeight * state.height);
  return [Math.min(Math.max(x, 0), state.width - 1), state.height - 1 - Math.min(Math.max(row, 0), state.height - 1)];
}

let hoverPending = null;
async function hover(event) {
  const [x, y] = pixelUnder(event);
  if (hoverPending) return;                         // one request at a time while the mouse moves
  hoverPending = [x, y];
  try {
    const v = await api(`/api/objects/${state.object}/value`, { stage: state.stage, x, y });
    $("hover").textContent = `pixel (${v.x}, ${v.y}) (y up)  colour ${fmt(v.color)}  depth ${fmt(v.depth)}`;
  } finally {
    hoverPending = null;
  }
}

async function clickPixel(event) {
  const [x, y] = pixelUnder(event);
  state.pixel = [x, y];
  const h = await api("/api/pixel", { x, y });
  const out = $("pixel-history");
  out.replaceChildren(el("p", {}, `pixel (${h.x}, ${h.y}), window coordinates, row 0 at the bottom`));
  out.dataset.x = h.x;
  out.dataset.y = h.y;
  for (const o of h.objects) {
    out.append(el("h3", {}, `object ${o.object} (${o.name}), depth test ${o.depth_test ?? "none"}`));
    const table = el("table", { class: "history", "data-object": o.object });
    const head = el("tr");
    ["primitive", "depth", "against", "depth test", "shader colour", "blend from", "written"].forEach((t) => head.append(el("th", {}, t)));
    table.append(head);
    const before = el("tr");
    before.append(el("td", {}, "before"), el("td"), el("td"), el("td"), el("td"), el("td"), el("td", {}, fmt(o.before)));
    table.append(before);
    for (const f of o.fragments) {
      const tr = el("tr", { class: f.depth_passed ? "passed" : "failed" });
      tr.append(el("td", {}, f.primitive), el("td", {}, fmt(f.depth)), el("td", {}, fmt(f.depth_before)),
        el("td", {}, f.discarded ? "discarded" : (f.depth_passed ? "passed" : "FAILED")),
        el("td", {}, f.color ? fmt(f.color) : ""), el("td", {}, f.blended_from ? fmt(f.blended_from) : ""),
        el("td", {}, f.result ? fmt(f.result) : ""));
      table.append(tr);
    }
    out.append(table, el("pre", { class: "history-text" }, o.text));
  }
  out.append(el("p", { id: "pixel-final" }, `framebuffer colour ${fmt(h.color)}, depth ${fmt(h.depth)}`));
}

// --- the stage's record as a paged table ---------------------------------------------------------------------
async function showRecord() {
  const t = await api(`/api/objects/${state.object}/stages/${encodeURIComponent(state.stage)}`,
    { offset: state.offset, limit: state.limit, chunk: $("chunk").value });
  $("record-summary").textContent = `${state.stage}: ${t.summary}`;
  const table = $("record");
  const head = el("tr");
  head.append(el("th", {}, "row"));
  t.columns.forEach((c) => head.append(el("th", { title: `${c.dtype} ${JSON.stringify(c.shape)}` }, c.name)));
  table.replaceChildren(head);
  t.data.forEach((row, i) => {
    const tr = el("tr");
    tr.append(el("td", {}, t.offset + i));
    row.forEach((v) => tr.append(el("td", {}, fmt(v))));
    table.append(tr);
  });
  const last = t.offset + t.data.length;
  $("page-info").textContent = `rows ${t.data.length ? t.offset : 0} to ${last ? last - 1 : 0} of ${t.rows}` +
    (t.chunks !== null ? `, chunk ${t.chunk} of ${t.chunks}` : "");
  $("page-info").dataset.rows = t.rows;
  $("record-fields").replaceChildren(...t.fields.map((f) =>
    el("div", {}, `${f.name}: ${f.dtype}${f.shape ? " " + JSON.stringify(f.shape) : ""}${"value" in f ? " = " + fmt(f.value) : ""}`)));
}

// --- a vertex's or a primitive's journey -----------------------------------------------------------------------
async function showVertex(i) {
  $("vertex-id").value = i;
  const v = await api(`/api/objects/${state.object}/vertices/${i}`);
  $("journey").textContent = v.text;
  $("journey").dataset.vertex = i;
  spaces.select({ vertex: i });
}

async function showPrimitive(k) {
  $("primitive-id").value = k;
  const p = await api(`/api/objects/${state.object}/primitives/${k}`);
  $("journey").textContent = p.text;
  $("journey").dataset.primitive = k;
  spaces.select({ primitive: k });
}

// --- the shader stepper ------------------------------------------------------------------------------------------
function showShader(s) {
  $("shader-target").textContent = `${s.file.split("/").pop()}, ${s.target}: ${s.length} lines run`;
  const source = $("shader-source");
  source.replaceChildren(...s.source.map((text, i) => {
    const line = i + 1;
    const li = el("li", { "data-line": line }, text || " ");
    if (line === s.line) li.classList.add("current");
    if (String(line) in s.breakpoints) {
      li.classList.add("breakpoint");
      if (s.breakpoints[line]) li.title = `if ${s.breakpoints[line]}`;
    }
    li.addEventListener("click", () => toggleBreakpoint(line, String(line) in s.breakpoints));
    return li;
  }));
  source.dataset.line = s.line ?? "";
  const where = s.line ? `line ${s.line}` : (s.position < 0 ? "before the first line" : "finished");
  $("shader-where").textContent = where + (s.at_breakpoint ? " (at a breakpoint)" : "") + (s.finished ? " (the last line)" : "");
  $("shader-stack").textContent = s.stack.join(" > ");
  const row = (k, v) => { const tr = el("tr"); tr.append(el("td", {}, k), el("td", {}, fmt(v))); return tr; };
  $("shader-variables").replaceChildren(...Object.entries(s.variables).map(([k, v]) => row(k, v)));
  $("shader-watches").replaceChildren(...Object.entries(s.watches).map(([k, v]) => row(k, v === null ? "not live here" : v)));
  const current = source.querySelector(".current");        // scroll the source, not the page
  if (current) source.scrollTop = current.offsetTop - source.offsetTop - source.clientHeight / 3;
}

async function toggleBreakpoint(line, set) {
  const path = `/api/shader/breakpoints/${line}`;
  showShader(await api(path, set ? {} : { condition: $("condition").value }, set ? "DELETE" : "PUT"));
}

// --- frame views ------------------------------------------------------------------------------------------------
async function frameView(event) {
  event.preventDefault();
  const v = await api(`/api/objects/${state.object}/view`, { expression: $("view-expression").value, line: $("view-line").value });
  const legend = v.legend ? `from ${fmt(v.legend[0])} (dark blue) to ${fmt(v.legend[1])} (yellow)` : "";
  $("view-result").replaceChildren(el("p", { id: "view-count" }, `${v.expression} at line ${v.line}: ${v.count} fragments reached it ${legend}`),
    picture(v.image));
}

function picture(src) {
  const img = el("img", { src, class: "view" });
  img.style.width = `${state.width * Number($("zoom").value)}px`;
  return img;
}

async function heatMap() {
  const h = await api(`/api/objects/${state.object}/heat`);
  $("view-result").replaceChildren(picture(h.image), el("pre", {}, h.table));
}

async function check() {
  const c = await api(`/api/objects/${state.object}/check`);
  const list = el("ul");
  c.findings.forEach((f) => {
    const li = el("li", { class: "finding" }, f.text);
    li.addEventListener("click", () => {
      const source = $("shader-source"), line = source.querySelector(`li[data-line="${f.line}"]`);
      if (line) { line.classList.add("finding-line"); source.scrollTop = line.offsetTop - source.offsetTop; }
    });
    list.append(li);
  });
  $("view-result").replaceChildren(el("p", {}, `${c.findings.length} findings`), list);
}

async function diff() {
  const d = await api(`/api/objects/${state.object}/diff`, { stage: state.stage });
  const rows = d.rows.map((r) => el("div", { class: r.marked ? "diff-row marked" : "diff-row" }, r.text));
  $("view-result").replaceChildren(el("p", { id: "diff-title" }, `${d.title} (the stage's rows marked)`), el("pre", {}, ""));
  $("view-result").lastChild.replaceChildren(...rows);
}

// --- wiring ---------------------------------------------------------------------------------------------------------
function wire() {
  $("fb").addEventListener("mousemove", hover);
  $("fb").addEventListener("click", clickPixel);
  document.querySelectorAll("input[name=buffer]").forEach((r) => r.addEventListener("change", showFramebuffer));
  $("zoom").addEventListener("change", showFramebuffer);
  $("page-prev").addEventListener("click", () => { state.offset = Math.max(0, state.offset - state.limit); showRecord(); });
  $("page-next").addEventListener("click", () => {
    if (state.offset + state.limit < Number($("page-info").dataset.rows)) { state.offset += state.limit; showRecord(); }
  });
  $("chunk").addEventListener("change", () => { state.offset = 0; showRecord(); });
  $("show-vertex").addEventListener("click", () => showVertex(Number($("vertex-id").value)));
  $("show-primitive").addEventListener("click", () => showPrimitive(Number($("primitive-id").value)));
  $("shader-vertex").addEventListener("click", async () =>
    showShader(await api("/api/shader/start", { object: state.object, vertex: $("vertex-id").value }, "POST")));
  $("shader-pixel").addEventListener("click", async () => {
    if (!state.pixel) { $("error").textContent = "click a pixel of the framebuffer first"; return; }
    showShader(await api("/api/shader/start", { x: state.pixel[0], y: state.pixel[1] }, "POST"));
  });
  document.querySelectorAll("#shader-moves button").forEach((b) => b.addEventListener("click", async () =>
    showShader(await api(`/api/shader/move/${b.dataset.move}`, {}, "POST"))));
  $("watch-form").addEventListener("submit", async (event) => {
    event.preventDefault();
    showShader(await api("/api/shader/watches", { expression: $("watch-input").value }, "POST"));
  });
  $("view-form").addEventListener("submit", frameView);
  $("heat").addEventListener("click", heatMap);
  $("check").addEventListener("click", check);
  $("diff").addEventListener("click", diff);
}

const spaces = new SpaceView($("spaces"), $("space"), api, (i) => showVertex(i), (k) => showPrimitive(k));
wire();
loadScene().then(() => document.body.dataset.ready = "yes");
