// Every call to the daemon goes through api(): it sends the session's bearer token, shows
// the login page on a 401 and tells the app whether the server could be reached.
import { isFinal } from './dom.js';

const TOKEN_KEY = 'magalign.token';

export const token = {
  get: () => sessionStorage.getItem(TOKEN_KEY),
  set: (t) => sessionStorage.setItem(TOKEN_KEY, t),
  clear: () => sessionStorage.removeItem(TOKEN_KEY),
};

// An answer with status >= 400 (its JSON error body, docs/api.md) or no answer (status 0).
class ApiError extends Error {
  constructor(status, body, message) {
    super(message || body?.error || `HTTP ${status}`);
    this.status = status;
    this.details = body?.details || [];
  }
}

const hooks = { unauthorized: () => {}, reachable: () => {} };
export function onApi(h) { Object.assign(hooks, h); }

export async function api(path, options = {}) {
  const headers = new Headers(options.headers);
  const t = token.get();
  if (t) headers.set('Authorization', `Bearer ${t}`);
  let res;
  try {
    res = await fetch(path, { ...options, headers });
  } catch (e) {
    if (options.signal?.aborted) throw e;
    hooks.reachable(false);
    throw new ApiError(0, null, 'the server cannot be reached');
  }
  hooks.reachable(true);
  if (res.status === 401) {
    hooks.unauthorized();
    throw new ApiError(401, await res.json().catch(() => null));
  }
  if (!res.ok) throw new ApiError(res.status, await res.json().catch(() => null));
  return res;
}

export async function apiJson(path, options) {
  return (await api(path, options)).json();
}

export function postJson(path, body) {
  return apiJson(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
}

// A picture still being drawn answers 202 with Retry-After (docs/api.md): it is asked for
// again after that many seconds, at most PICTURE_TRIES times in all.
const PICTURE_TRIES = 30;

function pause(seconds, signal) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(resolve, seconds * 1000);
    signal?.addEventListener('abort', () => {
      clearTimeout(timer);
      reject(signal.reason);
    }, { once: true });
  });
}

// A blob: URL for an image or download behind the token (an <img src> cannot send it).
export async function blobUrl(path, signal) {
  for (let tries = 1; ; tries++) {
    const res = await api(path, { signal });
    if (res.status !== 202) return URL.createObjectURL(await res.blob());
    if (tries === PICTURE_TRIES) throw new ApiError(202, null, 'the picture is still being drawn; try again later');
    await pause(Number(res.headers.get('Retry-After')) || 1, signal);
  }
}

export async function download(path, filename) {
  const url = await blobUrl(path);
  const a = Object.assign(document.createElement('a'), { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

// Server-sent events read through fetch (EventSource cannot send a token): calls
// onEvent(name, data) per event until the server ends the stream or signal aborts.
export async function streamEvents(path, onEvent, signal) {
  const res = await api(path, { signal, headers: { Accept: 'text/event-stream' } });
  const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
  let buf = '';
  try {
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buf += value;
      let end;
      while ((end = buf.indexOf('\n\n')) >= 0) {
        const block = buf.slice(0, end);
        buf = buf.slice(end + 2);
        let name = 'message';
        let data = '';
        for (const line of block.split('\n')) {
          if (line.startsWith('event:')) name = line.slice(6).trim();
          else if (line.startsWith('data:')) data += line.slice(5).trim();
        }
        if (data) onEvent(name, JSON.parse(data));
      }
    }
  } catch (e) {
    if (signal?.aborted) return;
    hooks.reachable(false);
    throw new ApiError(0, null, 'the event stream broke off');
  }
}

const MAX_STREAMS = 4;  // a browser opens at most 6 connections to one host

// Job event streams, at most MAX_STREAMS open at once: follow(id) opens the stream of job id
// unless it is open or the limit is reached; onEvent(id, name, data) gets every event. A
// job's stream counts as closed from its final state event on, so onEvent can follow the
// next job at once.
export function jobStreams(signal, onEvent) {
  const open = new Set();
  return function follow(id) {
    if (open.has(id) || open.size >= MAX_STREAMS) return;
    open.add(id);
    streamEvents(`/api/v1/jobs/${id}/events`, (name, data) => {
      if (name === 'state' && isFinal(data.state)) open.delete(id);
      onEvent(id, name, data);
    }, signal).catch(() => {}).finally(() => open.delete(id));
  };
}

// f() run one at a time: a call while it runs runs it once more afterwards (so the last
// answer read is never older than the last call).
export function serially(f) {
  let running = null;
  let again = false;
  const run = () => {
    if (running) {
      again = true;
      return running;
    }
    running = f().finally(() => {
      running = null;
      if (again) {
        again = false;
        run().catch(() => {});
      }
    });
    return running;
  };
  return run;
}
