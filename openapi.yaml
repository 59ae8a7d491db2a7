openapi: 3.1.0
info:
  title: hetuav
  version: 0.2.0
  summary: Secrecy precoding (S2DC) and trajectory planning for heterogeneous UAV swarms over RSMA.
  description: >
    The wire contract of hetuav-server, the offline CLI (`hetuav precode`, `hetuav plan`) and
    the client library. Units are in field names (`_m`, `_w`, `_dbm`, `_bps_hz`, `_mps`, `_ms`).
    Complex numbers are `[re, im]` pairs; a channel or precoding vector is a list of M of them.
    Indices are 0-based. Every 4xx/5xx body is `application/problem+json` (RFC 9457) with a
    stable `code` and, for a bad field, the JSON `pointer` of that field. Unknown keys are
    rejected (`unknown_field`) so that typos cannot silently change a request's meaning.
    Authentication is off by default (`scripts/run` on loopback). A server started with
    `--api-keys-file` requires `Authorization: Bearer <key>` on every data route (401 with
    `WWW-Authenticate` otherwise); `/livez` and `/readyz` stay open, and `/metrics` too unless
    `--metrics-auth`. A connection beyond the server's connection limit gets 503
    `too_many_connections` on any route and is closed.
  contact: {name: hetuav developers, url: 'https://hetuav.dev'}
  license: {name: MIT, identifier: MIT}
servers:
  - url: http://127.0.0.1:8080
    description: scripts/run on loopback (plain HTTP; https with --tls-cert/--tls-key)
tags:
  - name: precoding
    description: Secrecy precoders (S2DC and baselines) and their evaluation for one slot
  - name: planning
    description: Swarm trajectories from the loaded policies
  - name: scenarios
    description: The named scenarios the server ships
  - name: health
    description: Liveness, readiness and metrics for orchestrators and scrapers (also on --admin-port)
security:
  - bearerAuth: []
  - {}
paths:
  /v1/precode:
    post:
      operationId: precode
      tags: [precoding]
      summary: Secrecy precoders for given positions (and channels)
      description: >
        Solves the max-min secrecy precoding problem of one slot jointly for all UAVs with the
        chosen method (S2DC by default). Ipopt-based methods (`s2dc`, `direct`) run on bounded
        solver workers: when every worker is busy and the wait queue is full the answer is an
        immediate 503 with `Retry-After`. A deadline returns 200 with `status: deadline` and
        the best feasible iterate, never 504.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/PrecodeRequest'}
            examples:
              given_channels:
                summary: One UAV, one GT, one Eve, channels given
                value:
                  antennas: 2
                  max_power_w: 35.0
                  noise_psd_dbm_hz: -170.0
                  bandwidth_hz: 1.0e+6
                  uavs: [{position_m: [175, 175, 100], coverage_m: 50, capacity: 5}]
                  gts: [{position_m: [160, 170, 0]}]
                  eves: [{position_m: [300, 20, 0]}]
                  channels:
                    gt: [[[[1.0e-5, 2.0e-6], [3.0e-6, -1.0e-6]]]]
                    eve: [[[[1.0e-7, 0], [0, 1.0e-7]]]]
                  assignment: [[0]]
                  options: {method: s2dc, max_iterations: 30, tolerance: 1.0e-4, deadline_ms: 2000}
              generated_channels:
                summary: Channels generated from positions, greedy association
                value:
                  uavs:
                    - {position_m: [100, 100, 100], coverage_m: 60, capacity: 2}
                    - {position_m: [160, 100, 100], coverage_m: 60, capacity: 1}
                  gts: [{position_m: [110, 100, 0]}, {position_m: [90, 120, 0]}, {position_m: [170, 90, 0]}]
                  eves: [{position_m: [130, 100, 0]}]
                  channel_seed: 4
      responses:
        '200':
          description: Precoders, rates and the solver's report
          headers:
            X-Request-Id: {$ref: '#/components/headers/RequestId'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PrecodeResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Saturated'}
        '500': {$ref: '#/components/responses/Internal'}
  /v1/evaluate:
    post:
      operationId: evaluate
      tags: [precoding]
      summary: Rates and F for caller-given precoders
      description: >
        Evaluates caller-given precoders on one slot: every GT's common and private rates, the
        Eves' rates, the secrecy rates and the objective F, under the same model and channel
        draw as /v1/precode (so that a precoder from elsewhere can be compared with S2DC's).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/EvaluateRequest'}
            examples:
              one_uav:
                value:
                  uavs: [{position_m: [175, 175, 100], coverage_m: 50, capacity: 5}]
                  gts: [{position_m: [160, 170, 0]}]
                  eves: [{position_m: [200, 180, 0]}]
                  precoders: [{common: [[1, 0], [0, 0]], private: [[[5, 0], [0, 1]]]}]
      responses:
        '200':
          description: The evaluation
          headers:
            X-Request-Id: {$ref: '#/components/headers/RequestId'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/EvaluateResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '500': {$ref: '#/components/responses/Internal'}
  /v1/plan:
    post:
      operationId: plan
      tags: [planning]
      summary: Each UAV's next action from a loaded policy
      description: >
        Runs a loaded policy's actors on the swarm's state (positions, coverage radii and
        capacities, GTs, Eves, optionally each UAV's previous action) and answers every UAV's
        next movement, greedy or sampled, among the safe actions (none leaves the area or comes
        within the collision distance; the mask can be turned off). Inference only: no solver.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/PlanRequest'}
            examples:
              greedy:
                value:
                  policy: paper-4uav
                  area_m: 400
                  uavs:
                    - {position_m: [175, 175, 100], coverage_m: 50, capacity: 5, previous_action: 8}
                    - {position_m: [225, 225, 100], coverage_m: 75, capacity: 7}
                    - {position_m: [175, 225, 100], coverage_m: 25, capacity: 3}
                    - {position_m: [225, 175, 100], coverage_m: 50, capacity: 5}
                  gts: [{position_m: [160, 170, 0]}]
                  eves: [{position_m: [300, 20, 0]}]
                  mode: greedy
                  seed: 1
      responses:
        '200':
          description: One action per UAV
          headers:
            X-Request-Id: {$ref: '#/components/headers/RequestId'}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PlanResponse'}
        '400': {$ref: '#/components/responses/BadRequest'}
        '404': {$ref: '#/components/responses/NotFound'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '411': {$ref: '#/components/responses/LengthRequired'}
        '413': {$ref: '#/components/responses/PayloadTooLarge'}
        '415': {$ref: '#/components/responses/UnsupportedMediaType'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '503': {$ref: '#/components/responses/Unavailable'}
        '500': {$ref: '#/components/responses/Internal'}
  /v1/policies:
    get:
      operationId: listPolicies
      tags: [planning]
      summary: The loaded policies
      description: >
        Every policy the server loaded from its policies directory (reloaded atomically on
        SIGHUP): name, version, the swarm size and action encoding it was trained for, and its
        observation layout.
      responses:
        '200':
          description: Every policy being served (reloaded on SIGHUP)
          content:
            application/json:
              schema: {$ref: '#/components/schemas/PolicyList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /v1/scenarios:
    get:
      operationId: listScenarios
      tags: [scenarios]
      summary: The named scenarios the server knows
      description: Names and entity counts of the scenario files the server loaded.
      responses:
        '200':
          description: Scenario names and entity counts
          content:
            application/json:
              schema: {$ref: '#/components/schemas/ScenarioList'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /v1/scenarios/{name}:
    get:
      operationId: getScenario
      tags: [scenarios]
      summary: One named scenario (the scenario file)
      description: >
        The scenario file of that name: the model's parameters, the UAVs, GTs and Eves, ready to
        be sent back as the body of /v1/precode or /v1/plan.
      parameters:
        - {name: name, in: path, required: true, schema: {type: string}}
      responses:
        '200':
          description: The scenario
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Scenario'}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '404': {$ref: '#/components/responses/NotFound'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /livez:
    get:
      operationId: livez
      tags: [health]
      summary: Liveness (the process answers)
      description: >
        200 while the process serves. Never needs a key; answered while the data routes are
        saturated (a reserve of connections beyond the limit carries health requests only).
      security: []
      responses:
        '200':
          description: Alive
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Health'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503': {$ref: '#/components/responses/Unavailable'}
  /readyz:
    get:
      operationId: readyz
      tags: [health]
      summary: Readiness (accepting traffic; fails once SIGTERM starts the drain)
      description: >
        200 with the solver's occupancy while the server accepts traffic; 503 `shutting_down`
        from the moment SIGTERM starts the drain (and `too_many_connections` beyond the
        connection limit and its reserve). Never needs a key.
      security: []
      responses:
        '200':
          description: Ready
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Ready'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503':
          description: Draining (shutting_down), or beyond the connection limit (too_many_connections)
          headers:
            Retry-After: {$ref: '#/components/headers/RetryAfter'}
          content:
            application/problem+json:
              schema: {$ref: '#/components/schemas/Problem'}
  /metrics:
    get:
      operationId: metrics
      tags: [health]
      summary: Prometheus metrics (text exposition format 0.0.4)
      description: >
        The service's counters, gauges and histograms for Prometheus. Open unless the server
        runs with --metrics-auth (the admin port's /metrics is always open).
      security:
        - {}
        - bearerAuth: []
      responses:
        '200':
          description: >
            hetuav_http_requests_total{route,code}, hetuav_http_request_duration_seconds{route},
            hetuav_http_requests_in_flight, hetuav_solves_in_flight, hetuav_solves_queued,
            hetuav_solves_total{method,status}, hetuav_solve_iterations_total{method},
            hetuav_solve_seconds{method}, hetuav_inference_seconds,
            hetuav_rejections_total{reason}, hetuav_policies_loaded,
            hetuav_policy_reloads_total{result}, hetuav_ready, and per port (data, admin):
            hetuav_connections_open, hetuav_connections_reserve_open, hetuav_connection_threads,
            hetuav_connections_accepted_total, hetuav_connections_refused_total,
            hetuav_connections_evicted_total, hetuav_connection_header_timeouts_total,
            hetuav_connection_headers_too_large_total, hetuav_connection_body_timeouts_total
          content:
            text/plain:
              schema: {type: string}
        '401': {$ref: '#/components/responses/Unauthorized'}
        '405': {$ref: '#/components/responses/MethodNotAllowed'}
        '503': {$ref: '#/components/responses/Unavailable'}
components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: >
        An API key from the server's --api-keys-file, as `Authorization: Bearer <key>`. Only
        when the server runs with keys; without them no route needs one.
  headers:
    RetryAfter:
      description: Seconds to wait before retrying (estimated from recent solve times)
      schema: {type: integer, minimum: 1}
    WwwAuthenticate:
      description: 'Bearer realm="hetuav" (with error="invalid_token" when a key was sent)'
      schema: {type: string}
    RequestId:
      description: The caller's X-Request-Id (1-128 characters of [A-Za-z0-9._:-]) or a generated one
      schema: {type: string}
  responses:
    BadRequest:
      description: >
        A field is missing, unknown, of the wrong type, out of range, of the wrong length, over
        the service's bounds, an illegal assignment, or the body is not JSON.
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
          example:
            type: https://hetuav.dev/errors/invalid-dimension
            title: An array has the wrong length
            status: 400
            code: invalid_dimension
            detail: channels.gt[0][0] has 3 entries, expected antennas = 2
            pointer: /channels/gt/0/0
    NotFound:
      description: Unknown policy or scenario (or route)
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    MethodNotAllowed:
      description: The route does not take this method (see the Allow header)
      headers:
        Allow: {schema: {type: string}}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    LengthRequired:
      description: A chunked or length-less body; refused before it is read
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    PayloadTooLarge:
      description: Content-Length over the server's limit; refused before the body is read
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    UnsupportedMediaType:
      description: Content-Type is not application/json (utf-8), or the body has a Content-Encoding
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unauthorized:
      description: No API key, or not one of the server's (only when it runs with --api-keys-file)
      headers:
        WWW-Authenticate: {$ref: '#/components/headers/WwwAuthenticate'}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Unavailable:
      description: >
        The connection limit and its health reserve are full (too_many_connections; the
        connection is closed), or the server is draining (shutting_down)
      headers:
        Retry-After: {$ref: '#/components/headers/RetryAfter'}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Saturated:
      description: >
        Every solver worker is busy and the wait queue is full, or the wait timed out
        (solver_saturated); or the connection limit is full (too_many_connections)
      headers:
        Retry-After: {$ref: '#/components/headers/RetryAfter'}
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
    Internal:
      description: A bug (never expected); the detail carries the request id, not internals
      content:
        application/problem+json:
          schema: {$ref: '#/components/schemas/Problem'}
  schemas:
    Problem:
      type: object
      description: RFC 9457 problem details with a stable machine code and a JSON pointer.
      required: [type, title, status, code, detail]
      properties:
        type: {type: string, format: uri}
        title: {type: string}
        status: {type: integer, minimum: 400, maximum: 599}
        code:
          type: string
          enum: [invalid_json, invalid_type, missing_field, unknown_field, out_of_range,
                 invalid_dimension, too_many, invalid_assignment, invalid_value,
                 unknown_scenario, unknown_policy, internal, not_found, method_not_allowed,
                 length_required, payload_too_large, unsupported_media_type, solver_saturated,
                 shutting_down, bad_request, unauthorized, request_timeout,
                 too_many_connections]
        detail: {type: string}
        pointer: {type: string, description: JSON pointer (RFC 6901) of the offending field}
      additionalProperties: false
    Complex:
      type: array
      description: A complex number [re, im]
      items: {type: number}
      minItems: 2
      maxItems: 2
    ComplexVector:
      type: array
      description: M complex numbers (M = antennas)
      items: {$ref: '#/components/schemas/Complex'}
      minItems: 1
      maxItems: 64
    Position:
      type: array
      description: '[x, y, z] in metres'
      items: {type: number}
      minItems: 3
      maxItems: 3
    Uav:
      type: object
      required: [position_m, coverage_m, capacity]
      additionalProperties: false
      properties:
        position_m: {$ref: '#/components/schemas/Position'}
        coverage_m: {type: number, minimum: 0}
        capacity: {type: integer, minimum: 0, description: most GTs this UAV may serve}
        max_power_w: {type: number, minimum: 1.0e-12, description: overrides the global budget}
    Node:
      type: object
      required: [position_m]
      additionalProperties: false
      properties:
        position_m: {$ref: '#/components/schemas/Position'}
    ChannelSet:
      type: object
      description: gt[k][i] is h_ki (UAV k to GT i), eve[k][e] is h_ke, for every UAV-node pair
      required: [gt]
      additionalProperties: false
      properties:
        gt:
          type: array
          items: {type: array, items: {$ref: '#/components/schemas/ComplexVector'}}
        eve:
          type: array
          items: {type: array, items: {$ref: '#/components/schemas/ComplexVector'}}
    Precoder:
      type: object
      description: >-
        One UAV's precoders; private has one vector per served GT, in the order of served_gts
        when given (any order of the GTs the UAV serves), else in the assignment's order (the
        response's served_gts). A response's uavs can be sent back as they are: eves must then
        be the Eves in the UAV's coverage; power_w and common_secrecy_bps_hz are not used.
      required: [common, private]
      additionalProperties: false
      properties:
        common: {$ref: '#/components/schemas/ComplexVector'}
        private: {type: array, items: {$ref: '#/components/schemas/ComplexVector'}}
        served_gts: {type: array, items: {type: integer, minimum: 0}}
        eves: {type: array, items: {type: integer, minimum: 0}}
        power_w: {type: number, minimum: 0}
        common_secrecy_bps_hz: {type: number}
    ProblemMembers:
      description: The members of one slot's precoding problem (shared by precode and evaluate)
      type: object
      required: [uavs]
      properties:
        antennas: {type: integer, minimum: 1, maximum: 64, default: 2}
        max_power_w: {type: number, minimum: 1.0e-12, default: 35.0}
        noise_psd_dbm_hz: {type: number, exclusiveMinimum: -250, exclusiveMaximum: 0, default: -170.0}
        bandwidth_hz:
          type: number
          exclusiveMinimum: 0
          default: 1.0e+6
          description: with noise_psd_dbm_hz, a noise power inside noise_w's range (1e-30, 1e3) W
        noise_dbm:
          type: number
          exclusiveMinimum: -270
          exclusiveMaximum: 60
          description: total noise power, instead of PSD + bandwidth (noise_w's range in dBm)
        noise_w:
          type: number
          exclusiveMinimum: 1.0e-30
          exclusiveMaximum: 1000
          description: total noise power in watts (exact; what the client library sends)
        uavs: {type: array, items: {$ref: '#/components/schemas/Uav'}, minItems: 1, maxItems: 64}
        gts: {type: array, items: {$ref: '#/components/schemas/Node'}, maxItems: 2048}
        eves: {type: array, items: {$ref: '#/components/schemas/Node'}, maxItems: 256}
        channels: {$ref: '#/components/schemas/ChannelSet'}
        channel_seed:
          type: integer
          minimum: 0
          description: seed of the generated channels (only without `channels`)
        assignment:
          type: array
          description: >-
            assignment[k] lists the GTs UAV k serves (default greedy association, ascending
            GT indices); its order is kept: served_gts, private and warm_start's private of
            UAV k follow it
          items: {type: array, items: {type: integer, minimum: 0}}
    PrecodeOptions:
      type: object
      additionalProperties: false
      properties:
        method:
          type: string
          enum: [s2dc, mrt, zf, direct]
          default: s2dc
          description: >-
            s2dc and direct refuse (400 too_many, pointer /options/method) a problem whose
            convex step is too large to stop within a deadline: size = sum over the rate rows
            (per served GT 3, per Eve of its UAV 2 + the UAV's served GTs) of the streams that
            row hears (its UAV's and those of every UAV covering the node) x M^2, plus M^4 per
            stream; at most 2e7 with M = 2 and 1e6 otherwise
        max_iterations: {type: integer, minimum: 1, maximum: 1000, default: 30}
        tolerance: {type: number, minimum: 0, maximum: 1, default: 1.0e-4}
        deadline_ms:
          type: number
          exclusiveMinimum: 0
          description: capped by (and defaulting to) the server's maximum (10000 ms by default)
    PrecodeRequest:
      allOf: [{$ref: '#/components/schemas/ProblemMembers'}]
      properties:
        antennas: true
        max_power_w: true
        noise_psd_dbm_hz: true
        bandwidth_hz: true
        noise_dbm: true
        noise_w: true
        uavs: true
        gts: true
        eves: true
        channels: true
        channel_seed: true
        assignment: true
        warm_start:
          type: object
          additionalProperties: false
          required: [uavs]
          properties:
            uavs: {type: array, items: {$ref: '#/components/schemas/Precoder'}}
        options: {$ref: '#/components/schemas/PrecodeOptions'}
      unevaluatedProperties: false
    UavResult:
      type: object
      required: [served_gts, eves, power_w, common, private, common_secrecy_bps_hz]
      additionalProperties: false
      properties:
        served_gts: {type: array, items: {type: integer, minimum: 0}}
        eves: {type: array, items: {type: integer, minimum: 0}, description: Eves inside its coverage}
        power_w: {type: number, minimum: 0}
        common: {$ref: '#/components/schemas/ComplexVector'}
        private: {type: array, items: {$ref: '#/components/schemas/ComplexVector'}}
        common_secrecy_bps_hz: {type: number}
    GtResult:
      type: object
      required: [uav, common_rate_bps_hz, private_rate_bps_hz, secrecy_rate_bps_hz]
      additionalProperties: false
      properties:
        uav: {type: [integer, 'null'], minimum: 0, description: serving UAV (null when unserved)}
        common_rate_bps_hz: {type: number, minimum: 0}
        private_rate_bps_hz: {type: number, minimum: 0}
        secrecy_rate_bps_hz: {type: number, minimum: 0}
    PrecodeResponse:
      type: object
      required: [status, method, message, objective_bps_hz, uavs, gts, solver, channels_generated]
      additionalProperties: false
      properties:
        status:
          type: string
          enum: [converged, max_iterations, deadline, no_served_gts]
        method: {type: string, enum: [s2dc, mrt, zf, direct]}
        message: {type: string}
        objective_bps_hz: {type: number, minimum: 0, description: F (min secrecy rate over served GTs)}
        uavs: {type: array, items: {$ref: '#/components/schemas/UavResult'}}
        gts: {type: array, items: {$ref: '#/components/schemas/GtResult'}}
        solver:
          type: object
          required: [iterations, rank_one_residual, solve_ms, trace]
          additionalProperties: false
          properties:
            iterations: {type: integer, minimum: 0}
            rank_one_residual: {type: number, minimum: 0}
            solve_ms: {type: number, minimum: 0}
            trace: {type: array, items: {type: number}, description: true objective F per iteration}
        channels_generated: {type: boolean}
    EvaluateRequest:
      allOf: [{$ref: '#/components/schemas/ProblemMembers'}]
      required: [precoders]
      properties:
        antennas: true
        max_power_w: true
        noise_psd_dbm_hz: true
        bandwidth_hz: true
        noise_dbm: true
        noise_w: true
        uavs: true
        gts: true
        eves: true
        channels: true
        channel_seed: true
        assignment: true
        precoders: {type: array, items: {$ref: '#/components/schemas/Precoder'}}
      unevaluatedProperties: false
    EvaluateResponse:
      type: object
      required: [objective_bps_hz, uavs, gts, sum_secrecy_bps_hz, served, power_violation,
                 common_violation_bps_hz, feasible, channels_generated]
      additionalProperties: false
      properties:
        objective_bps_hz: {type: number, minimum: 0}
        uavs: {type: array, items: {$ref: '#/components/schemas/UavResult'}}
        gts: {type: array, items: {$ref: '#/components/schemas/GtResult'}}
        sum_secrecy_bps_hz: {type: number, minimum: 0}
        served: {type: integer, minimum: 0}
        power_violation: {type: number, minimum: 0, description: 'max_k max(P_k / Pmax_k - 1, 0)'}
        common_violation_bps_hz: {type: number, minimum: 0}
        feasible: {type: boolean, description: budgets and the common-secrecy constraint hold}
        channels_generated: {type: boolean}
    PlanUav:
      type: object
      required: [position_m, coverage_m, capacity]
      additionalProperties: false
      properties:
        position_m: {$ref: '#/components/schemas/Position'}
        coverage_m: {type: number, minimum: 0}
        capacity: {type: integer, minimum: 0}
        previous_action:
          type: integer
          minimum: 0
          description: >-
            The movement this UAV made in the previous slot (the last response's `action`,
            speed_level * 5 + direction, within the policy's action_encoding; outside it: 400 at
            this member). Absent: it hovered or just started. Policies whose observation layout
            is hetuav-tokens-v2 read it as the UAV's previous velocity; hetuav-tokens-v1 policies
            ignore it.
    PlanRequest:
      type: object
      required: [policy, area_m, uavs]
      additionalProperties: false
      properties:
        policy: {type: string}
        area_m: {type: number, exclusiveMinimum: 0}
        uavs: {type: array, items: {$ref: '#/components/schemas/PlanUav'}, minItems: 1, maxItems: 64}
        gts: {type: array, items: {$ref: '#/components/schemas/Node'}, maxItems: 2048}
        eves: {type: array, items: {$ref: '#/components/schemas/Node'}, maxItems: 256}
        mode: {type: string, enum: [greedy, sample], default: greedy}
        seed: {type: integer, minimum: 0, default: 0}
        mask:
          type: boolean
          default: true
          description: >-
            Safe actions: each UAV, in index order, picks (greedy or sampled) among its
            admissible moves only: none whose target leaves [0, area_m]^2 before clipping and
            none that ends within d_c (collision_m) of another UAV, the UAVs decided before it at their
            next positions and the others where they are. A swarm that starts inside the area
            and d_c apart then ends every slot that way. false: the actor's choice among all
            actions (its target clipped to the area).
        collision_m:
          type: number
          minimum: 0
          default: 5
          description: d_c of the safe-action rule (m), the scenario's collision distance.
    PlanResponse:
      type: object
      required: [policy, policy_sha256, actions, inference_ms]
      additionalProperties: false
      properties:
        policy: {type: string}
        policy_sha256: {type: string, pattern: '^[0-9a-f]{64}$'}
        inference_ms: {type: number, minimum: 0}
        actions:
          type: array
          items:
            type: object
            required: [uav, action, speed_mps, direction, next_position_m, probabilities,
                       masked_actions]
            additionalProperties: false
            properties:
              uav: {type: integer, minimum: 0}
              action: {type: integer, minimum: 0, description: 'the movement: speed_level * 5 + direction'}
              speed_mps: {type: number, minimum: 0}
              direction: {type: string, enum: ['+y', '-y', '-x', '+x', still]}
              next_position_m: {$ref: '#/components/schemas/Position'}
              masked_actions:
                type: integer
                minimum: 0
                description: >-
                  How many movements the safe-action rule excluded for this UAV (0 with mask
                  false). When it excluded all of them (the swarm started closer than d_c), the
                  UAV takes the in-area movement farthest from the nearest other UAV.
              probabilities:
                type: array
                items: {type: number, minimum: 0, maximum: 1}
                description: >-
                  The actor's distribution over its head's actions, indexed as the policy's
                  action_encoding.index says: the movement, or for a coupled policy
                  movement * 6 + codebook_entry.
              precoding:
                type: object
                description: >-
                  Only for coupled policies (action_encoding.precoding_codebook, the ISAC and
                  MASAC baselines): the UAV's precoding choice from the codebook of
                  hetuav/codebook.hpp (matched filter or null-steering x common share 0, 0.3,
                  0.6), to be used instead of /v1/precode.
                required: [codebook_entry, name]
                additionalProperties: false
                properties:
                  codebook_entry: {type: integer, minimum: 0, maximum: 5}
                  name: {type: string, enum: [mrt/0.0, mrt/0.3, mrt/0.6, zf/0.0, zf/0.3, zf/0.6]}
    Policy:
      type: object
      required: [name, version, sha256, architecture, action_encoding, observation, agents,
                 uav_agent, scenario, recipe]
      properties:
        name: {type: string}
        version: {type: string}
        sha256: {type: string, pattern: '^[0-9a-f]{64}$'}
        architecture:
          type: object
          required: [features, d_model, heads, layers, feedforward, mlp, actions]
          properties:
            features: {type: integer}
            d_model: {type: integer}
            heads: {type: integer}
            layers: {type: integer}
            feedforward: {type: integer}
            mlp: {type: array, items: {type: integer}}
            actions: {type: integer}
        action_encoding:
          type: object
          required: [speed_levels_mps, directions, index]
          properties:
            speed_levels_mps: {type: array, items: {type: number}}
            directions: {type: array, items: {type: string}}
            index: {type: string}
            precoding_codebook:
              type: array
              items: {type: string}
              description: coupled policies only (see PlanResponse precoding)
        observation:
          type: object
          required: [layout]
          properties:
            features: {type: integer, description: 'columns per token (8 in v1, 15 in v2)'}
            layout:
              type: string
              enum: [hetuav-tokens-v1, hetuav-tokens-v2]
              description: >-
                The entity-token layout the actors read (docs/model.md section 10.4). v2 adds
                offsets in units of the UAV's own coverage radius, the UAVs' previous
                velocities (PlanUav previous_action) and each GT's claim and coverage flags.
        agents: {type: integer, minimum: 1}
        uav_agent: {type: array, items: {type: integer, minimum: 0}, description: agent driving UAV k}
        scenario: {type: string}
        recipe: {type: object}
    PolicyList:
      type: object
      required: [policies]
      additionalProperties: false
      properties:
        policies: {type: array, items: {$ref: '#/components/schemas/Policy'}}
    ScenarioList:
      type: object
      required: [scenarios]
      additionalProperties: false
      properties:
        scenarios:
          type: array
          items:
            type: object
            required: [name, uavs, gts, eves]
            additionalProperties: false
            properties:
              name: {type: string}
              uavs: {type: integer, minimum: 0}
              gts: {type: integer, minimum: 0}
              eves: {type: integer, minimum: 0}
    Scenario:
      type: object
      description: A scenario file (see scenarios/*.json)
      required: [name, seed, params, uavs, gts, eves]
      properties:
        name: {type: string}
        seed: {type: integer}
        params: {type: object}
        uavs: {type: array, items: {$ref: '#/components/schemas/Uav'}}
        gts: {type: array, items: {$ref: '#/components/schemas/Node'}}
        eves: {type: array, items: {$ref: '#/components/schemas/Node'}}
    Health:
      type: object
      required: [status]
      properties:
        status: {type: string, const: ok}
    Ready:
      type: object
      required: [status, policies, solver_workers, solves_in_flight, solves_queued]
      additionalProperties: false
      properties:
        status: {type: string, const: ready}
        policies: {type: integer, minimum: 0}
        solver_workers: {type: integer, minimum: 1}
        solves_in_flight: {type: integer, minimum: 0}
        solves_queued: {type: integer, minimum: 0}
