// The few HTTP calls the viewer makes, against the server that serves it (or ?api=URL).

export class ApiError extends Error {
  constructor(code, message, status) {
    super(message);
    this.code = code;
    this.status = status;
  }
}

/** The API root: ?api=... if given, else the folder above /viewer/. */
export function apiRoot(location) {
  const given = new URLSearchParams(location.search).get("api");
  if (given) return given.replace(/\/+$/, "");
  return new URL("..", location.href).href.replace(/\/+$/, "");
}

async function check(response) {
  if (response.ok) return response;
  let code = `http_${response.status}`;
  let message = response.statusText;
  try {
    const body = await response.json();
    if (body && body.error) ({ code, message } = body.error);
  } catch {
    // not our error shape; keep the HTTP status
  }
  throw new ApiError(code, message, response.status);
}

const KEY_STORAGE = "graphwrit3r.apiKey";
const POLL_MS = 700;

/** Export formats of GET /v1/scene-graphs/{id}?format=..., with the file suffix each downloads as. */
export const EXPORTS = [
  ["json", ".json"],
  ["glb", ".glb"],
  ["graphml", ".graphml"],
  ["3dssg", ".3dssg.json"],
  ["spark-dsg", ".sparkdsg.json"],
];

export class Api {
  constructor(root, storage = window.sessionStorage) {
    this.root = root;
    this.storage = storage;
  }

  url(path) {
    return `${this.root}${path}`;
  }

  /** The API key lives in sessionStorage: gone when the tab closes, never in the URL. */
  get apiKey() {
    return this.storage.getItem(KEY_STORAGE) || "";
  }

  set apiKey(value) {
    if (value) this.storage.setItem(KEY_STORAGE, value);
    else this.storage.removeItem(KEY_STORAGE);
  }

  _fetch(path, init = {}) {
    const headers = { ...(init.headers || {}) };
    if (this.apiKey) headers["X-API-Key"] = this.apiKey;
    return fetch(this.url(path), { ...init, headers });
  }

  /** Upload one scan; resolves to the JobAccepted body. */
  async submit(field, file, options) {
    const form = new FormData();
    form.append(field, file, file.name);
    if (options) form.append("options", JSON.stringify(options));
    const response = await check(await this._fetch("/v1/scene-graphs", { method: "POST", body: form }));
    return response.json();
  }

  /** Follow a job's server-sent events; handlers: {object, relationship, graph, error, stage, progress, status}.
   *  EventSource cannot send an API key, so with a key the job is polled instead (stages, then the graph). */
  follow(eventsUrl, handlers, jobId) {
    if (this.apiKey && jobId) return this._poll(jobId, handlers);
    const url = /^https?:/.test(eventsUrl) ? eventsUrl : this.url(eventsUrl);
    const source = new EventSource(url);
    let finished = false;
    const on = (type) => (message) => {
      const data = JSON.parse(message.data || "{}");
      if (type === "graph" || type === "error") {
        finished = true;
        source.close();
      }
      if (handlers[type]) handlers[type](data);
    };
    for (const type of ["status", "stage", "progress", "object", "relationship", "graph", "error"]) {
      source.addEventListener(type, on(type));
    }
    source.onerror = () => {
      // EventSource reconnects by itself (with Last-Event-ID); give up only once the job is over.
      if (finished) source.close();
      else if (handlers.connection) handlers.connection(source.readyState);
    };
    return () => source.close();
  }

  _poll(jobId, handlers) {
    let stopped = false;
    let stage = null;
    const tick = async () => {
      if (stopped) return;
      try {
        const job = await this.getJob(jobId);
        if (job.stage && job.stage !== stage && handlers.stage) handlers.stage({ stage: (stage = job.stage) });
        if (job.status === "succeeded" && job.graph_id) return handlers.graph({ graph: await this.getGraph(job.graph_id) });
        if (["failed", "cancelled"].includes(job.status)) {
          return handlers.error({ error: job.error || { code: `job_${job.status}`, message: `the job ended ${job.status}` } });
        }
      } catch (err) {
        return handlers.error({ error: { code: err.code || "error", message: err.message } });
      }
      setTimeout(tick, POLL_MS);
    };
    tick();
    return () => (stopped = true);
  }

  async getGraph(id) {
    const response = await check(await this._fetch(`/v1/scene-graphs/${encodeURIComponent(id)}`));
    return response.json();
  }

  /** The server's decimated points of the graph's scan (an ArrayBuffer), or null when it keeps none. */
  async getPreview(id) {
    const response = await this._fetch(`/v1/scene-graphs/${encodeURIComponent(id)}/preview`);
    if (response.status === 404) return null;
    return (await check(response)).arrayBuffer();
  }

  /** Fetch an export (with the key, which a plain link could not send) and hand it to the browser as a download. */
  async download(id, format, suffix) {
    const path = `/v1/scene-graphs/${encodeURIComponent(id)}?format=${encodeURIComponent(format)}`;
    const blob = await (await check(await this._fetch(path))).blob();
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = `${id}${suffix}`;
    document.body.appendChild(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(link.href), 10000);
  }

  async getJob(id) {
    const response = await check(await this._fetch(`/v1/jobs/${encodeURIComponent(id)}`));
    return response.json();
  }

  async query(graphId, text) {
    const response = await check(
      await this._fetch(`/v1/scene-graphs/${encodeURIComponent(graphId)}/query`, {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ text }),
      }),
    );
    return response.json();
  }
}
