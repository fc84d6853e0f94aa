// Wires the viewer together: drop or pick a scan -> preview its points -> upload -> stream boxes.

import { Api, EXPORTS, apiRoot } from "./api.js";
import { modalityOf, previewOf } from "./formats.js";
import { Panel } from "./panel.js";
import { decodePreview } from "./preview.js";
import { SceneView } from "./scene3d.js";

const MAX_PREVIEW_POINTS = 200000;

const state = { phase: "idle", jobId: null, graphId: null, graph: null, error: null, events: 0 };
const api = new Api(apiRoot(window.location));
let stopFollowing = null;

const view = new SceneView(document.getElementById("view"), document.getElementById("labels"), {
  onPick: (id) => select(id),
});
const panel = new Panel(document.getElementById("panel"), {
  onSelect: (id) => select(id),
  onHover: (id) => view.hover(id),
});
const TIDY_LABELS_ABOVE = 12; // more objects than this: overlapping labels hide unless "all labels" is ticked

function select(id) {
  view.select(id);
  panel.select(id);
}

function setPhase(phase, text, kind) {
  state.phase = phase;
  document.body.dataset.phase = phase;
  panel.status(text, kind);
}

function fail(err) {
  state.error = { code: err.code || "error", message: err.message || String(err) };
  setPhase("error", `${state.error.code}: ${state.error.message}`, "error");
}

function showGraph(graph, { withPreview = false } = {}) {
  state.graph = graph;
  state.graphId = graph.id;
  view.setGraph(graph);
  panel.setGraph(graph);
  const labelsAll = document.getElementById("labels-all");
  if (!labelsAll.dataset.touched) labelsAll.checked = graph.objects.length <= TIDY_LABELS_ABOVE;
  view.setLabelMode(labelsAll.checked ? "all" : "tidy");
  document.getElementById("exports").hidden = false;
  if (withPreview) loadPreview(graph.id);
  document.getElementById("query-text").disabled = false;
  history.replaceState(null, "", `#graph=${encodeURIComponent(graph.id)}`);
  setPhase("done", `graph ${graph.id}: ${graph.objects.length} objects, ${graph.relationships.length} relationships`, "ok");
}

async function handleFile(file) {
  if (stopFollowing) stopFollowing();
  view.clear();
  panel.clear();
  state.graph = null;
  state.error = null;
  setPhase("reading", `reading ${file.name}...`);
  const buffer = await file.arrayBuffer();
  const field = modalityOf(file.name, buffer);
  const { cloud, reason } = previewOf(file.name, buffer, MAX_PREVIEW_POINTS);
  view.setCloud(cloud);
  document.getElementById("preview-note").textContent = cloud
    ? `${cloud.count.toLocaleString()} ${field === "gaussians" ? "splats" : "points"} (${(cloud.positions.length / 3).toLocaleString()} shown)`
    : reason;
  setPhase("uploading", `uploading ${file.name} as ${field}...`);
  const accepted = await api.submit(field, file, uploadOptions());
  state.jobId = accepted.job_id;
  setPhase("streaming", `job ${accepted.job_id}: queued`);
  stopFollowing = api.follow(accepted.events_url, {
    status: (d) => setPhase("streaming", `job ${state.jobId}: ${d.status}`),
    stage: (d) => setPhase("streaming", `job ${state.jobId}: ${d.stage}`),
    progress: (d) => setPhase("streaming", `job ${state.jobId}: decoding, ${d.tokens} tokens`),
    object: (d) => {
      state.events++;
      view.addObject(d.object);
      panel.addObject(d.object);
    },
    relationship: (d) => {
      state.events++;
      view.addRelationship(d.relationship);
      panel.addRelationship(d.relationship);
    },
    graph: (d) => showGraph(d.graph, { withPreview: !cloud }),
    error: (d) => fail(d.error || { code: "job_failed", message: "the job failed" }),
    connection: (readyState) => {
      if (readyState === EventSource.CLOSED) recoverFromJob(accepted.job_id).catch(fail);
    },
  }, accepted.job_id);
}

/** The server's copy of the scan's points: what a shared link shows, and the preview of formats the browser cannot read. */
async function loadPreview(graphId) {
  try {
    const buffer = await api.getPreview(graphId);
    if (!buffer || state.graphId !== graphId) return;
    const cloud = decodePreview(buffer);
    view.setCloud(cloud);
    state.previewPoints = cloud.count;
    document.getElementById("preview-note").textContent = `${cloud.count.toLocaleString()} points of the scan (server preview)`;
  } catch (err) {
    document.getElementById("preview-note").textContent = `no scan preview: ${err.message}`;
  }
}

/** The event stream was refused for good: ask the job itself how it ended. */
async function recoverFromJob(jobId) {
  const job = await api.getJob(jobId);
  if (job.status === "succeeded" && job.graph_id) showGraph(await api.getGraph(job.graph_id), { withPreview: true });
  else if (job.error) fail(job.error);
  else setPhase("streaming", `job ${jobId}: ${job.status} (event stream closed; reload to follow it)`);
}

/** GenerateOptions for the upload: ?options={json} from the URL, then the max-objects box. */
function uploadOptions() {
  let options = {};
  const given = new URLSearchParams(window.location.search).get("options");
  if (given) {
    try {
      options = JSON.parse(given);
    } catch {
      throw Object.assign(new Error("?options= is not valid JSON"), { code: "invalid_options" });
    }
  }
  const maxObjects = Number(document.getElementById("max-objects").value);
  if (maxObjects > 0) options.max_objects = maxObjects;
  return Object.keys(options).length ? options : null;
}

async function runQuery(text) {
  if (!state.graphId || !text.trim()) {
    view.highlight(null);
    return;
  }
  try {
    const result = await api.query(state.graphId, text);
    view.highlight(panel.showQuery(result));
  } catch (err) {
    fail(err);
  }
}

function bindInputs() {
  const input = document.getElementById("file");
  input.addEventListener("change", () => input.files[0] && handleFile(input.files[0]).catch(fail));
  const drop = document.getElementById("drop");
  for (const name of ["dragenter", "dragover"]) {
    window.addEventListener(name, (e) => {
      e.preventDefault();
      drop.classList.add("active");
    });
  }
  window.addEventListener("dragleave", (e) => {
    if (e.target === document.documentElement || e.target === drop) drop.classList.remove("active");
  });
  window.addEventListener("drop", (e) => {
    e.preventDefault();
    drop.classList.remove("active");
    const file = e.dataTransfer && e.dataTransfer.files[0];
    if (file) handleFile(file).catch(fail);
  });
  const key = document.getElementById("api-key");
  key.value = api.apiKey;
  key.addEventListener("change", () => (api.apiKey = key.value.trim()));
  const labelsAll = document.getElementById("labels-all");
  labelsAll.addEventListener("change", () => {
    labelsAll.dataset.touched = "1";
    view.setLabelMode(labelsAll.checked ? "all" : "tidy");
  });
  const exports = document.getElementById("exports");
  for (const [format, suffix] of EXPORTS) {
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = format === "json" ? "JSON" : format.toUpperCase();
    button.dataset.format = format;
    button.addEventListener("click", () => state.graphId && api.download(state.graphId, format, suffix).catch(fail));
    exports.appendChild(button);
  }
  document.getElementById("query").addEventListener("submit", (e) => {
    e.preventDefault();
    runQuery(document.getElementById("query-text").value);
  });
}

async function loadFromHash() {
  const match = /graph=([^&]+)/.exec(window.location.hash);
  if (!match) return;
  try {
    setPhase("loading", "loading graph...");
    showGraph(await api.getGraph(decodeURIComponent(match[1])), { withPreview: true });
  } catch (err) {
    fail(err);
  }
}

bindInputs();
setPhase("idle", "Drop a scan (.ply, .splat, .spz) anywhere, or pick one.");
loadFromHash();
window.graphwrit3rViewer = { state, view, panel, api };
