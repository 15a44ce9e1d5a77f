// The HTTP API client: JSON in and out, and the server's error object
// {"error": {"code", "message", "path"}} surfaced as an ApiError with those fields.

export class ApiError extends Error {
  constructor(status, code, message, path) {
    super(message);
    this.name = 'ApiError';
    this.status = status;
    this.code = code;
    this.path = path ?? '';
  }

  // "path: message" as shown next to a form.
  describe() {
    if (!this.path || this.message.startsWith(this.path)) return this.message;
    return `${this.path}: ${this.message}`;
  }
}

// An ApiError from a non-2xx response's status and body text.
export function errorFromResponse(status, text) {
  try {
    const body = JSON.parse(text);
    if (body && body.error) {
      const e = body.error;
      return new ApiError(status, e.code ?? 'error', e.message ?? `HTTP ${status}`, e.path);
    }
  } catch {
    // not JSON: fall through to the status line
  }
  return new ApiError(status, 'http_error', `HTTP ${status}${text ? `: ${text.slice(0, 200)}` : ''}`, '');
}

// Every request gives up after `timeoutMs`: a server that accepted the connection but
// never answers (shutting down, overloaded) must not hang a view or the reconnect loop.
export async function request(method, url, body, timeoutMs = 10000) {
  const init = { method, headers: {}, signal: AbortSignal.timeout(timeoutMs) };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(url, init);
  } catch (e) {
    const reason = e.name === 'TimeoutError' ? `no answer within ${timeoutMs / 1000} s` : e.message;
    throw new ApiError(0, 'network', `server unreachable (${reason})`, '');
  }
  const text = await response.text();
  if (!response.ok) throw errorFromResponse(response.status, text);
  if (!text) return null;
  try {
    return JSON.parse(text);
  } catch {
    return text;
  }
}

const session = (id) => `/api/sessions/${encodeURIComponent(id)}`;
const study = (id) => `/api/studies/${encodeURIComponent(id)}`;

export const api = {
  presets: () => request('GET', '/api/presets'),
  controllers: () => request('GET', '/api/controllers'),
  sessions: () => request('GET', '/api/sessions'),
  // One page of the list: params {limit, cursor?, offset?, order?, state?, controller?, archived?, q?}.
  sessionsPage: (params) => request('GET', `/api/sessions?${new URLSearchParams(params)}`),
  session: (id, timeoutMs) => request('GET', session(id), undefined, timeoutMs),
  createSession: (body) => request('POST', '/api/sessions', body),
  deleteSession: (id) => request('DELETE', session(id)),
  control: (id, action) => request('POST', `${session(id)}/${action}`),
  patchGains: (id, gains) => request('PATCH', `${session(id)}/gains`, gains),
  patchDisturbance: (id, terms) => request('PATCH', `${session(id)}/disturbance`, terms),
  samples: (id, params) => request('GET', `${session(id)}/samples?${new URLSearchParams(params)}`),
  samplesUrl: (id, params) => `${session(id)}/samples?${new URLSearchParams(params)}`,
  commands: (id) => request('GET', `${session(id)}/commands`),
  // Reruns a run's scenario and command log as a new session; body {mode?, rate?}.
  replay: (id, body) => request('POST', `${session(id)}/replay`, body ?? {}),
  exportUrl: (id, format) => `${session(id)}/export${format ? `?format=${format}` : ''}`,
  studies: () => request('GET', '/api/studies'),
  study: (id) => request('GET', study(id)),
  createStudy: (spec) => request('POST', '/api/studies', spec),
  cancelStudy: (id) => request('POST', `${study(id)}/cancel`),
  deleteStudy: (id) => request('DELETE', study(id)),
  studyResults: (id) => request('GET', `${study(id)}/results?format=json`, undefined, 30000),
  studyCsvUrl: (id) => `${study(id)}/results?format=csv`,
  // Run i of a study as a new session (body {mode?, speed?}; default real time).
  openStudyRun: (id, index, body) => request('POST', `${study(id)}/runs/${index}/session`, body ?? { mode: 'realtime' }),
  controlSocketUrl: () => `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/api/ws`,
  streamUrl: (id, hz) => {
    const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
    return `${scheme}://${location.host}${session(id)}/stream?hz=${hz}`;
  },
};
