openapi: 3.0.3
info:
  title: amsim server API
  version: 0.1.0
  description: |
    Concurrent aerial-manipulator simulation sessions over HTTP JSON and WebSocket
    (`amsim serve`). docs/api.md is the narrative reference; the WebSocket message shapes are
    described there (OpenAPI 3 cannot describe them) and summarized under the two stream paths.
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
  - tokenQuery: []
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: Required on every /api request when the server runs with --token.
    tokenQuery:
      type: apiKey
      in: query
      name: token
  parameters:
    SessionId:
      name: id
      in: path
      required: true
      schema: {type: string}
    StudyId:
      name: id
      in: path
      required: true
      schema: {type: string}
  responses:
    Error:
      description: Client error ({"error":{"code","message","path"}})
      content:
        application/json:
          schema: {$ref: '#/components/schemas/Error'}
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message, path]
          properties:
            code: {type: string, example: out_of_range}
            message: {type: string}
            path: {type: string, description: 'dotted path of the offending field; empty for the whole request'}
    StudyState:
      type: string
      enum: [running, finished, cancelled, failed]
    StudySpec:
      type: object
      description: The spec of `amsim study` (docs/studies.md, docs/study.schema.json). A string base must be a preset name.
      properties:
        base: {description: 'a scenario object or a preset name', oneOf: [{type: object}, {type: string}]}
        controllers: {type: array, items: {type: string}}
        grid: {type: object, additionalProperties: {type: array}}
        random: {type: object, additionalProperties: {type: object}}
        samples: {type: integer, minimum: 1}
        seed: {type: integer}
        convergence: {type: boolean}
    StudyBrief:
      type: object
      required: [id, state, created, runs_done, runs_total, spec_hash, controllers, parameters]
      properties:
        id: {type: string}
        state: {$ref: '#/components/schemas/StudyState'}
        created: {type: number, description: unix seconds}
        runs_done: {type: integer}
        runs_total: {type: integer}
        spec_hash: {type: string, description: 16 hex digits of the canonical spec}
        controllers: {type: array, items: {type: string}}
        parameters: {type: array, items: {type: string}, description: 'the varied paths, grid axes first'}
    Study:
      allOf:
        - {$ref: '#/components/schemas/StudyBrief'}
        - type: object
          properties:
            reason: {type: string, description: 'why it was cancelled or failed'}
            finished: {type: number, description: 'unix seconds; once ended'}
            spec: {type: object, description: 'the canonical spec (base resolved, defaults filled in)'}
            grid:
              type: array
              items: {type: object, properties: {path: {type: string}, values: {type: array, items: {}}}}
            random:
              type: array
              items: {type: object, description: '{path, dist, low, high} or {path, dist, mean, std}'}
            samples: {type: integer}
            runs_failed: {type: integer, description: 'rows of status invalid'}
            rate: {type: number, description: 'runs per second over the last 5 s'}
            eta: {type: number, nullable: true, description: 's; null when unknown, 0 once ended'}
            summary: {type: object, description: 'summary.json of the rows so far'}
    StudyResults:
      type: object
      properties:
        spec_hash: {type: string}
        columns: {type: array, items: {type: string}, description: 'as in the CSV header'}
        rows:
          type: array
          items: {type: array, items: {nullable: true}, description: 'numbers as numbers, controller/status strings, null for an empty cell'}
    PerCoordinate:
      type: object
      description: One value per generalized coordinate; null where undefined (NaN).
      properties:
        x: {type: number, nullable: true}
        y: {type: number, nullable: true}
        z: {type: number, nullable: true}
        phi: {type: number, nullable: true}
        theta: {type: number, nullable: true}
        psi: {type: number, nullable: true}
        q1: {type: number, nullable: true}
        q2: {type: number, nullable: true}
    Metrics:
      type: object
      description: Exactly the metric fields of `amsim run --json`.
      properties:
        rms: {$ref: '#/components/schemas/PerCoordinate'}
        max_abs: {$ref: '#/components/schemas/PerCoordinate'}
        final: {$ref: '#/components/schemas/PerCoordinate'}
        settling_time: {$ref: '#/components/schemas/PerCoordinate'}
        chattering: {$ref: '#/components/schemas/PerCoordinate'}
        peak_u: {$ref: '#/components/schemas/PerCoordinate'}
        integral_u_sq: {$ref: '#/components/schemas/PerCoordinate'}
        saturated_fraction: {$ref: '#/components/schemas/PerCoordinate'}
    ConvergenceEntry:
      type: object
      properties:
        relative_change: {type: number, nullable: true, description: '|m(dt/2) - m(dt)| / |m(dt/2)|'}
        order: {type: number, nullable: true, description: observed order log2(|m(dt) - m(dt/2)| / |m(dt/2) - m(dt/4)|)}
        error_estimate: {type: number, nullable: true, description: Richardson estimate of the dt-run's discretization error (null outside the asymptotic range)}
        converged: {type: boolean, description: error_estimate within 1% of the value}
    Convergence:
      type: object
      nullable: true
      description: The discretization check (dt, dt/2, dt/4) of `amsim run --convergence --json`; null until it is done.
      additionalProperties:
        type: object
        description: one metric (rms, max_abs, final, peak_u, integral_u_sq), keyed by coordinate
        additionalProperties: {$ref: '#/components/schemas/ConvergenceEntry'}
    Lateness:
      type: object
      nullable: true
      description: Real-time sessions only (null in fast mode); seconds.
      properties:
        last: {type: number}
        p50: {type: number}
        p99: {type: number}
        max: {type: number}
        batches: {type: integer}
    SessionState:
      type: string
      enum: [running, paused, finished, stopped, diverged, failed, interrupted]
    SessionSpec:
      type: object
      required: [scenario]
      additionalProperties: false
      properties:
        scenario:
          type: object
          description: 'A scenario document (GET /api/schema), e.g. {"preset":"paper","controller":{"type":"smc"},"duration":2,"dt":0.001}; "duration": null runs until stopped.'
        mode: {type: string, enum: [realtime, fast], default: realtime}
        rate: {type: number, default: 1.0, exclusiveMinimum: true, minimum: 0, maximum: 1000}
        stream_hz: {type: number, default: 30, exclusiveMinimum: true, minimum: 0, maximum: 100000}
        dds_hz: {type: number, default: 100, minimum: 0, description: '0 = every step'}
        history_hz: {type: number, default: 100, exclusiveMinimum: true, minimum: 0}
        archive_hz: {type: number, default: 100, minimum: 0, description: '0 = every step'}
        replay:
          type: array
          description: Command log entries (GET .../commands) applied at their recorded steps; a stop entry stops the replay at its step.
          items: {$ref: '#/components/schemas/Command'}
        replay_of: {type: string, description: id of the run this one replays}
        convergence: {type: boolean, default: false, description: 'fast sessions only, not with a replay: also run the discretization check (dt, dt/2, dt/4)'}
    SessionBrief:
      type: object
      required: [id, state, t, steps]
      properties:
        id: {type: string}
        state: {$ref: '#/components/schemas/SessionState'}
        reason: {type: string}
        controller: {type: string, enum: [anftsmc, nftsmc, smc]}
        scenario_name: {type: string}
        mode: {type: string, enum: [realtime, fast]}
        rate: {type: number}
        t: {type: number, description: sim time (s)}
        steps: {type: integer}
        duration: {type: number, nullable: true}
        lateness: {$ref: '#/components/schemas/Lateness'}
        created_at: {type: number, description: Unix time (s)}
        archived: {type: boolean, description: served from the run archive (not in this process's memory)}
        replay_of: {type: string}
        study:
          type: object
          description: 'the study run it was started from (POST /api/studies/{id}/runs/{run}/session)'
          properties: {id: {type: string}, run: {type: integer}}
    ArchiveStatus:
      type: object
      nullable: true
      properties:
        state: {type: string, enum: [recording, complete, interrupted, failed]}
        samples_stored: {type: integer}
        samples_dropped: {type: integer}
        every_steps: {type: integer}
        error: {type: string}
    Session:
      allOf:
        - $ref: '#/components/schemas/SessionBrief'
        - type: object
          required: [metrics]
          properties:
            stream_hz: {type: number}
            dds_hz: {type: number}
            history_hz: {type: number}
            archive_hz: {type: number}
            archive: {$ref: '#/components/schemas/ArchiveStatus'}
            dt: {type: number}
            total_steps: {type: integer, nullable: true}
            metrics: {$ref: '#/components/schemas/Metrics'}
            convergence: {$ref: '#/components/schemas/Convergence'}
            gains: {type: object, additionalProperties: true}
            disturbance: {type: array, items: {type: object}}
            scenario: {type: object, description: the complete effective scenario}
            subscribers: {type: integer}
            commands: {type: integer}
            history:
              type: object
              properties:
                retained: {type: integer}
                capacity: {type: integer}
                every_steps: {type: integer}
                recorded: {type: integer}
            dds:
              type: object
              nullable: true
              properties:
                state: {type: integer}
                torque: {type: integer}
                events: {type: integer}
                dropped: {type: integer}
    Command:
      type: object
      required: [seq, kind, status, t, step]
      properties:
        seq: {type: integer}
        kind: {type: string, enum: [gains, disturbance, pause, resume, stop]}
        status: {type: string, enum: [queued, applied, discarded]}
        requested_t: {type: number}
        t: {type: number, description: sim time at which it takes (took) effect}
        step: {type: integer}
        patch: {type: object, description: 'gains only: the request'}
        gains: {type: object, description: 'gains only: the complete resulting gains'}
        disturbance: {type: array, items: {type: object}, description: 'disturbance only'}
    CommandReply:
      type: object
      properties:
        id: {type: string}
        state: {$ref: '#/components/schemas/SessionState'}
        command: {$ref: '#/components/schemas/Command'}
    Sample:
      type: object
      description: A telemetry frame / recorded sample. Arrays in coordinate order x, y, z, phi, theta, psi, q1, q2.
      properties:
        type: {type: string, enum: [sample]}
        session: {type: string}
        step: {type: integer}
        t: {type: number}
        wall: {type: number}
        xi: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        xi_dot: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        xi_ref: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        e: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        u: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        f_hat: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        f: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        s: {type: array, items: {type: number}, minItems: 8, maxItems: 8}
        c_hat: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
paths:
  /api/health:
    get:
      summary: Liveness
      responses:
        '200':
          description: ok
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string, enum: [ok]}
                  version: {type: string}
                  uptime: {type: number}
                  sessions: {type: integer}
  /api/presets:
    get:
      summary: Built-in scenarios
      responses:
        '200':
          description: presets
          content:
            application/json:
              schema:
                type: object
                properties:
                  presets:
                    type: array
                    items:
                      type: object
                      properties:
                        name: {type: string}
                        description: {type: string}
                        scenario: {type: object}
  /api/schema:
    get:
      summary: The scenario JSON Schema (draft 2020-12)
      responses:
        '200': {description: schema, content: {application/json: {schema: {type: object}}}}
  /api/controllers:
    get:
      summary: Every controller's gain table (for forms)
      responses:
        '200': {description: gain tables, content: {application/json: {schema: {type: object}}}}
  /api/stats:
    get:
      summary: Server-wide statistics
      responses:
        '200':
          description: stats
          content:
            application/json:
              schema:
                type: object
                properties:
                  sessions:
                    type: object
                    properties:
                      total: {type: integer}
                      by_state: {type: object, additionalProperties: {type: integer}}
                  workers: {type: integer}
                  steps_total: {type: integer}
                  steps_per_second: {type: number}
                  lateness:
                    type: object
                    properties:
                      batches: {type: integer}
                      p50: {type: number}
                      p90: {type: number}
                      p99: {type: number}
                      max: {type: number}
                  clients: {type: integer}
                  subscriptions: {type: integer}
                  frames_sent: {type: integer}
                  frames_dropped: {type: integer}
                  events_sent: {type: integer}
  /api/sessions:
    get:
      summary: Sessions and archived runs; every one oldest first, or one page (limit) newest first
      parameters:
        - {name: limit, in: query, description: 'page size; without it every matching session is listed', schema: {type: integer, minimum: 1, maximum: 1000}}
        - {name: cursor, in: query, description: next_cursor of the previous page (keyset by created_at, id), schema: {type: string}}
        - {name: offset, in: query, description: sessions to skip (after cursor), schema: {type: integer, minimum: 0}}
        - {name: order, in: query, description: 'newest is the default with limit or cursor, oldest without', schema: {type: string, enum: [newest, oldest]}}
        - name: state
          in: query
          description: one state or a comma list of them
          schema: {type: string, example: 'finished,stopped'}
        - {name: controller, in: query, schema: {type: string, minLength: 1}}
        - {name: scenario, in: query, description: exact scenario_name, schema: {type: string, minLength: 1}}
        - {name: archived, in: query, description: 'true: only archived runs; false: only live sessions', schema: {type: boolean}}
        - {name: q, in: query, description: case-insensitive substring of id or scenario_name, schema: {type: string}}
      responses:
        '200':
          description: sessions
          content:
            application/json:
              schema:
                type: object
                required: [sessions, total, next_cursor]
                properties:
                  sessions: {type: array, items: {$ref: '#/components/schemas/SessionBrief'}}
                  total: {type: integer, description: sessions matching the filters in all}
                  next_cursor: {type: string, nullable: true, description: cursor of the next page; null on the last or unpaged}
        '400': {$ref: '#/components/responses/Error'}
    post:
      summary: Start a session
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/SessionSpec'}
      responses:
        '201':
          description: created (Location header names it)
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Session'}
        '400': {$ref: '#/components/responses/Error'}
        '413': {$ref: '#/components/responses/Error'}
        '429': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    get:
      summary: One session with its metrics so far
      responses:
        '200': {description: session, content: {application/json: {schema: {$ref: '#/components/schemas/Session'}}}}
        '404': {$ref: '#/components/responses/Error'}
    delete:
      summary: Stop (if needed) and forget a session
      responses:
        '200':
          description: deleted
          content:
            application/json:
              schema:
                type: object
                properties:
                  id: {type: string}
                  deleted: {type: boolean}
        '404': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/pause:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    post:
      summary: Pause between two steps
      responses:
        '200': {description: paused, content: {application/json: {schema: {$ref: '#/components/schemas/CommandReply'}}}}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/resume:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    post:
      summary: Resume a paused session
      responses:
        '200': {description: running, content: {application/json: {schema: {$ref: '#/components/schemas/CommandReply'}}}}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/stop:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    post:
      summary: Stop (end) a session
      responses:
        '200': {description: stopped, content: {application/json: {schema: {$ref: '#/components/schemas/CommandReply'}}}}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/gains:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    patch:
      summary: Change gains live (queued, applied at the returned command.t)
      requestBody:
        required: true
        content:
          application/json:
            schema: {type: object, additionalProperties: true, example: {c: 15}}
      responses:
        '200': {description: queued, content: {application/json: {schema: {$ref: '#/components/schemas/CommandReply'}}}}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/disturbance:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    patch:
      summary: Replace the disturbance live (queued, applied at the returned command.t)
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - type: array
                  items: {type: object}
                - type: object
                  properties:
                    disturbance: {type: array, items: {type: object}}
      responses:
        '200': {description: queued, content: {application/json: {schema: {$ref: '#/components/schemas/CommandReply'}}}}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/commands:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    get:
      summary: The command log with applied times
      responses:
        '200':
          description: log
          content:
            application/json:
              schema:
                type: object
                properties:
                  session: {type: string}
                  commands: {type: array, items: {$ref: '#/components/schemas/Command'}}
  /api/sessions/{id}/samples:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - {name: from, in: query, schema: {type: number}, description: 'earliest t (s)'}
      - {name: to, in: query, schema: {type: number}, description: 'latest t (s)'}
      - {name: every, in: query, schema: {type: integer, minimum: 1}, description: every Nth retained sample}
      - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
      - {name: source, in: query, schema: {type: string, enum: [history, archive], default: history}, description: 'archive: every archived sample (archive_hz)'}
    get:
      summary: Recorded samples (from memory at history_hz, or from the archive for ended and archived runs)
      responses:
        '200':
          description: samples
          content:
            application/json:
              schema:
                type: object
                properties:
                  session: {type: string}
                  source: {type: string, enum: [memory, archive]}
                  retained: {type: integer}
                  capacity: {type: integer, nullable: true}
                  every_steps: {type: integer}
                  count: {type: integer}
                  samples: {type: array, items: {$ref: '#/components/schemas/Sample'}}
            text/csv:
              schema: {type: string}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/export:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - {name: format, in: query, schema: {type: string, enum: [json, mcap], default: json}, description: "json: the export document; mcap: an MCAP file for Foxglove (docs/foxglove.md)"}
    get:
      summary: Everything stored of a run (description, command log, every archived sample)
      responses:
        '200':
          description: the export document (format=json) or an MCAP file (format=mcap)
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
            application/json:
              schema:
                type: object
                properties:
                  format: {type: string, enum: [amsim-run-export]}
                  version: {type: integer}
                  run: {$ref: '#/components/schemas/Session'}
                  commands: {type: array, items: {$ref: '#/components/schemas/Command'}}
                  samples: {type: object}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/replay:
    parameters: [{$ref: '#/components/parameters/SessionId'}]
    post:
      summary: Start a new session that replays a run (live or archived) bit for bit
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                mode: {type: string, enum: [realtime, fast]}
                rate: {type: number}
                stream_hz: {type: number}
                dds_hz: {type: number}
                history_hz: {type: number}
                archive_hz: {type: number}
      responses:
        '201':
          description: the new session (replay_of names the run); Location header
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Session'}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '429': {$ref: '#/components/responses/Error'}
  /metrics:
    get:
      summary: Server metrics in the Prometheus text format 0.0.4 (docs/operations.md)
      responses:
        '200':
          description: metrics
          content:
            text/plain:
              schema: {type: string}
  /api/sessions/{id}/stream:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - {name: hz, in: query, schema: {type: number}, description: "frame rate (default: the session's stream_hz)"}
    get:
      summary: WebSocket telemetry of one session
      description: |
        Upgrade to WebSocket. Server messages: {"type":"sample",...} frames (schema Sample),
        events {"type":"state"|"command"|"deleted",...} (never dropped), and
        {"type":"lost","lost":N}, the running count of frames this client lost. See docs/api.md.
      responses:
        '101': {description: switching protocols}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '426': {$ref: '#/components/responses/Error'}
  /foxglove:
    parameters:
      - {name: session, in: query, schema: {type: string}, description: "bind to one session (Time on its sim clock); an ended or archived run is replayed from its recording; default: every live session"}
      - {name: hz, in: query, schema: {type: number}, description: "state/control/tf rate (default: the session's stream_hz)"}
    get:
      summary: Foxglove WebSocket protocol (foxglove.websocket.v1 or foxglove.sdk.v1)
      description: |
        Upgrade to WebSocket with Sec-WebSocket-Protocol foxglove.websocket.v1 or
        foxglove.sdk.v1. Channels /amsim/<id>/state, control, events, scene, reference_path
        and /tf (json, jsonschema); gains as parameters /amsim/<id>/gains/<name>. See
        docs/foxglove.md.
      responses:
        '101': {description: switching protocols}
        '400': {$ref: '#/components/responses/Error'}
  /api/sessions/{id}/control:
    parameters:
      - {$ref: '#/components/parameters/SessionId'}
      - {name: encoding, in: query, schema: {type: string, enum: [json, binary], default: json}, description: "the control requests' encoding: JSON text frames, or binary frames (docs/external-control.md, Binary encoding)"}
      - {name: fields, in: query, schema: {type: string}, description: "comma-separated request fields to send (t, Ts, xi, xi_dot, xi_ref, xi_ref_dot, xi_ref_ddot, e, e_dot, M0, C0_xidot, G0); default: all. An unknown name is refused with 400 unknown_field"}
    get:
      summary: WebSocket controller socket of an external-controller session
      description: |
        Upgrade to WebSocket (controller.type = "external" only). Server messages:
        {"type":"control_request","seq","t","Ts","xi",...,"M0","C0_xidot","G0"} at each
        control instant (or, with encoding=binary, a binary frame holding the same doubles;
        only the requested fields either way) and the session's state events; the client
        answers {"op":"control","seq","u":[8]} as text or the binary command as a binary
        frame. One controller per session: a second connection gets
        {"type":"error","status":409,"error":{"code":"controller_connected",...}} and is
        closed. See docs/external-control.md.
      responses:
        '101': {description: switching protocols}
        '400': {$ref: '#/components/responses/Error'}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
        '426': {$ref: '#/components/responses/Error'}
  /api/studies:
    get:
      summary: All studies, newest first (archived ones included)
      responses:
        '200':
          description: studies
          content:
            application/json:
              schema:
                type: object
                properties:
                  studies: {type: array, items: {$ref: '#/components/schemas/StudyBrief'}}
    post:
      summary: Start a study
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/StudySpec'}
      responses:
        '201':
          description: created (Location header names it)
          content: {application/json: {schema: {$ref: '#/components/schemas/Study'}}}
        '400': {$ref: '#/components/responses/Error'}
        '429': {$ref: '#/components/responses/Error'}
  /api/studies/{id}:
    parameters: [{$ref: '#/components/parameters/StudyId'}]
    get:
      summary: One study with its progress and summary so far
      responses:
        '200': {description: study, content: {application/json: {schema: {$ref: '#/components/schemas/Study'}}}}
        '404': {$ref: '#/components/responses/Error'}
    delete:
      summary: Cancel (if running) and forget a study, in memory and in the archive
      responses:
        '204': {description: deleted}
        '404': {$ref: '#/components/responses/Error'}
  /api/studies/{id}/results:
    parameters:
      - {$ref: '#/components/parameters/StudyId'}
      - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
    get:
      summary: The rows so far, by index (csv is exactly amsim study's results.csv)
      responses:
        '200':
          description: results
          content:
            application/json: {schema: {$ref: '#/components/schemas/StudyResults'}}
            text/csv: {schema: {type: string}}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/studies/{id}/cancel:
    parameters: [{$ref: '#/components/parameters/StudyId'}]
    post:
      summary: Cancel a running study (its finished rows are kept)
      responses:
        '200': {description: study, content: {application/json: {schema: {$ref: '#/components/schemas/Study'}}}}
        '404': {$ref: '#/components/responses/Error'}
        '409': {$ref: '#/components/responses/Error'}
  /api/studies/{id}/runs/{run}/session:
    parameters:
      - {$ref: '#/components/parameters/StudyId'}
      - {name: run, in: path, required: true, schema: {type: integer, minimum: 0}}
    post:
      summary: Start a session with run `run`'s scenario
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              properties:
                mode: {type: string, enum: [realtime, fast], default: realtime}
                speed: {type: number, description: 'sim seconds per wall second (the session rate)'}
      responses:
        '201':
          description: 'the session, with "study": {"id", "run"}'
          content: {application/json: {schema: {$ref: '#/components/schemas/Session'}}}
        '400': {$ref: '#/components/responses/Error'}
        '404': {$ref: '#/components/responses/Error'}
  /api/ws:
    get:
      summary: WebSocket control socket
      description: |
        Upgrade to WebSocket. Requests {"op", "id", ...} with op in start, get, list, stats,
        set_gains, set_disturbance, pause, resume, stop, delete, commands, subscribe,
        unsubscribe, control_attach, control, control_detach, study_start, study_get, study_list,
        study_cancel, study_subscribe, study_unsubscribe; each answered by {"type":"reply","id","op","result"} or
        {"type":"error","id","status","error":{...}}. Subscribed sessions' frames and events
        arrive on the same socket, and subscribed studies' {"type":"study"} progress and
        {"type":"study_deleted"} events. See docs/api.md.
      responses:
        '101': {description: switching protocols}
        '401': {$ref: '#/components/responses/Error'}
        '403': {$ref: '#/components/responses/Error'}
        '426': {$ref: '#/components/responses/Error'}
