# proto/openapi.yaml: the meshd HTTP API v1, the machine-readable form of docs/http.md.
#
# Written in a plain YAML subset that tests/api/schema.py reads (no PyYAML in the project):
# block mappings and sequences, flow [..]/{..} collections, 'single' or "double" quoted
# strings, >- and | block scalars, comments. No anchors, aliases, tags or multiple
# documents. Quote response codes ('200'), $refs ("#/..."), the type name "null", and any
# string with ": " or " #" in it.
#
# Checked by tests/api/openapi_check.py (python3 tests/api/openapi_check.py build/meshd):
# OpenAPI 3.1 structure, every route of docs/http.md, every problem type of
# proto/problems.json, only schema keywords tests/api/schema.py enforces, the examples
# against their schemas, and x-meshd-operations (at the end) == `meshd ops --json`.
#
# Problem types: each error response names the problem types it may carry in an enum of
# "urn:meshd:problem:<slug>" (under allOf, next to the Problem $ref); the check requires
# every slug of proto/problems.json to be named somewhere, each with the HTTP status
# problems.json gives it (exceptions are listed in x-meshd-problem-status-exceptions on
# the response). Titles are not repeated here: proto/problems.json is their one place.
openapi: "3.1.0"
info:
  title: meshd
  version: "0.1.0"
  summary: Geometry processing over HTTP - triangle meshes in, processed meshes and per-vertex fields out.
  description: >-
    The meshd daemon (`meshd serve`) stores uploaded triangle meshes, runs operations on
    them as jobs in a worker pool and serves the results as stored meshes. The detailed
    contract is docs/http.md; this document is its machine-readable form. The operations
    and their parameters come from the engine's operation table (GET /v1/operations, `meshd
    ops --json`), mirrored in x-meshd-operations below.


    Errors are RFC 9457 `application/problem+json` objects (schema Problem); the problem
    types are listed in proto/problems.json. Every response carries `Cache-Control:
    no-store` except mesh data (immutable). With `--cors-origin`, every response carries
    the CORS headers and OPTIONS on any route answers a preflight. A method a route does not
    have answers 405 with `Allow`, an unknown route (or a malformed id) 404; both are in
    x-meshd-routing-responses. An unknown route is 404 before authentication; on a route
    that needs a token, authentication (401) comes before 405. HEAD is answered like GET
    without the body. A request body on a method that takes none is 400 bad-request.
    Request headers over 64 KiB are refused by the HTTP layer (431 or a closed connection).
servers:
  - url: "http://127.0.0.1:8080"
    description: the default --listen address
tags:
  - name: service
    description: liveness, readiness, metrics
  - name: operations
    description: the operation table
  - name: meshes
    description: stored meshes (uploads and job results)
  - name: jobs
    description: operations run on stored meshes
# a daemon started with --token-file wants the bearer token on every route but health,
# ready, metrics and preflights; one without it wants none: both are allowed here
security:
  - {}
  - bearer: []

paths:
  "/v1/health":
    get:
      operationId: getHealth
      tags: [service]
      summary: Liveness and facts
      description: Always 200 while the daemon runs, draining or not (`draining` says which). No token needed.
      security: []
      responses:
        '200':
          description: the daemon is alive
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Health"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsHealth
      tags: [service]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/ready":
    get:
      operationId: getReady
      tags: [service]
      summary: Readiness
      description: 200 when accepting work; 503 while draining (shutting-down), while the job queue is full (queue-full, with Retry-After), or in the cluster while this replica cannot reach the database (database-unavailable). No token needed.
      security: []
      responses:
        '200':
          description: accepting work
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Ready"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '503':
          description: >-
            Not accepting work: `shutting-down` while draining, `queue-full` while the queue
            is full (then with Retry-After), `database-unavailable` in the cluster while this
            replica cannot reach the database. The queue-full problem here has status 503
            (the HTTP status of this answer), not the 429 POST /v1/jobs gives it.
          x-meshd-problem-status-exceptions: [queue-full]
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
            Retry-After:
              description: seconds; present with queue-full, absent with shutting-down
              required: false
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:shutting-down", "urn:meshd:problem:queue-full",
                               "urn:meshd:problem:database-unavailable"]
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsReady
      tags: [service]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/metrics":
    get:
      operationId: getMetrics
      tags: [service]
      summary: Prometheus metrics
      description: >-
        Prometheus text format 0.0.4: meshd_http_requests_total{route,method,status},
        meshd_jobs_total{operation,outcome} (outcome succeeded, failed or canceled),
        meshd_job_duration_seconds{operation} (histogram: _bucket{le}, _sum, _count),
        meshd_queue_depth, meshd_queue_capacity, meshd_jobs_running, meshd_meshes_stored,
        meshd_stored_bytes; in the cluster (--database) also meshd_database_up,
        meshd_database_failures_total and meshd_database_reconnects_total, and the queue
        gauges are the cluster's. The route label is the route pattern (/v1/jobs/{id}),
        never a raw path. No token needed.
      security: []
      responses:
        '200':
          description: the metrics
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            "text/plain; version=0.0.4":
              schema:
                type: string
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsMetrics
      tags: [service]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/operations":
    get:
      operationId: getOperations
      tags: [operations]
      summary: The operation table
      description: The same JSON as `meshd ops --json` (one writer in the engine). x-meshd-operations mirrors it.
      responses:
        '200':
          description: every operation with its parameters and fields
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/OperationTable"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsOperations
      tags: [operations]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/meshes":
    post:
      operationId: uploadMesh
      tags: [meshes]
      summary: Upload a mesh
      description: >-
        The body is the raw mesh file. The size limit (--max-upload-mb) is checked from
        Content-Length before reading and again while streaming; the vertex limit
        (--max-vertices) while reading. A request without Content-Type is sniffed like
        application/octet-stream; a media type meshd cannot read is 415.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        $ref: "#/components/requestBodies/MeshFile"
      responses:
        '403':
          $ref: "#/components/responses/ForbiddenOrigin"
        '201':
          description: stored; the body is the mesh's facts
          headers:
            Idempotent-Replayed:
              $ref: "#/components/headers/IdempotentReplayed"
            Location:
              $ref: "#/components/headers/LocationMesh"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/MeshFacts"
        '400':
          description: "the file does not parse (`invalid-mesh`, with `line` for OBJ), or the request is malformed (`bad-request`)"
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:invalid-mesh", "urn:meshd:problem:bad-request"]
        '401':
          $ref: "#/components/responses/Unauthorized"
        '409':
          $ref: "#/components/responses/IdempotencyPending"
        '413':
          $ref: "#/components/responses/UploadTooLarge"
        '415':
          $ref: "#/components/responses/UnsupportedMediaType"
        '422':
          $ref: "#/components/responses/IdempotencyKeyReused"
        '500':
          $ref: "#/components/responses/Internal"
        '503':
          $ref: "#/components/responses/Unavailable"
        '507':
          $ref: "#/components/responses/InsufficientStorage"
    options:
      operationId: optionsMeshes
      tags: [meshes]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/meshes/{id}":
    parameters:
      - $ref: "#/components/parameters/MeshId"
    get:
      operationId: getMesh
      tags: [meshes]
      summary: A stored mesh's facts
      responses:
        '200':
          description: the same object as the upload response
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/MeshFacts"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '500':
          $ref: "#/components/responses/Internal"
    delete:
      operationId: deleteMesh
      tags: [meshes]
      summary: Remove a stored mesh
      description: Jobs that already hold the mesh finish normally.
      responses:
        '403':
          $ref: "#/components/responses/ForbiddenOrigin"
        '204':
          description: removed
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsMesh
      tags: [meshes]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/meshes/{id}/data":
    parameters:
      - $ref: "#/components/parameters/MeshId"
    get:
      operationId: getMeshData
      tags: [meshes]
      summary: The mesh itself, with its fields
      description: >-
        The mesh in `format` (default: the mesh's own `format`). Stored meshes never
        change, so the answer is cacheable for good and carries an ETag; a request whose
        If-None-Match names the current ETag answers 304.
      parameters:
        - $ref: "#/components/parameters/DataFormat"
        - $ref: "#/components/parameters/DracoQp"
        - $ref: "#/components/parameters/DracoCl"
        - $ref: "#/components/parameters/DracoVertexId"
        - $ref: "#/components/parameters/DracoGltf"
        - $ref: "#/components/parameters/IfNoneMatch"
      responses:
        '200':
          description: the mesh in the requested format
          headers:
            ETag:
              $ref: "#/components/headers/ETag"
            Cache-Control:
              $ref: "#/components/headers/CacheControlImmutable"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            model/obj:
              schema:
                $ref: "#/components/schemas/ObjFile"
            application/x-ply:
              schema:
                $ref: "#/components/schemas/PlyFile"
            application/x-draco:
              schema:
                $ref: "#/components/schemas/DracoFile"
            model/gltf+json:
              schema:
                $ref: "#/components/schemas/GltfFile"
            model/gltf-binary:
              schema:
                $ref: "#/components/schemas/GlbFile"
            application/json:
              schema:
                $ref: "#/components/schemas/JsonMesh"
        '304':
          description: If-None-Match matched; no body
          headers:
            ETag:
              $ref: "#/components/headers/ETag"
            Cache-Control:
              $ref: "#/components/headers/CacheControlImmutable"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
        '400':
          description: "unknown `format`, or a Draco option out of range (`invalid-parameter` with param `format`, `draco_qp`, `draco_cl`, `draco_vertex_id` or `draco_gltf`), or a request body (`bad-request`)"
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - oneOf:
                      - required: [param]
                        properties:
                          type:
                            const: "urn:meshd:problem:invalid-parameter"
                          param:
                            enum: [format, draco_qp, draco_cl, draco_vertex_id, draco_gltf]
                      - properties:
                          type:
                            const: "urn:meshd:problem:bad-request"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '500':
          $ref: "#/components/responses/Internal"
        '503':
          $ref: "#/components/responses/OutOfMemory"
    options:
      operationId: optionsMeshData
      tags: [meshes]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/jobs":
    post:
      operationId: createJob
      tags: [jobs]
      summary: Run an operation on a stored mesh
      description: >-
        Parameters are JSON typed (number for integer and number parameters, boolean,
        string for enums) and checked against the operation table before the job is queued;
        the job's `params` are the resolved values (every parameter, defaults filled in).
        A malformed mesh id counts as unknown (404). A body over --max-upload-mb is 413.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: "#/components/schemas/JobRequest"
      responses:
        '403':
          $ref: "#/components/responses/ForbiddenOrigin"
        '202':
          description: queued; the body is the job
          headers:
            Idempotent-Replayed:
              $ref: "#/components/headers/IdempotentReplayed"
            Location:
              $ref: "#/components/headers/LocationJob"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Job"
        '400':
          description: >-
            `invalid-json` (the body is not JSON), `bad-request` (not an object, `mesh` or
            `operation` missing or not strings, `params` not an object, any other member),
            `unknown-operation`, `invalid-parameter` (wrong type, unknown name, out of
            range, not one of the choices; with `param`)
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum:
                          - "urn:meshd:problem:invalid-json"
                          - "urn:meshd:problem:bad-request"
                          - "urn:meshd:problem:unknown-operation"
                          - "urn:meshd:problem:invalid-parameter"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '409':
          $ref: "#/components/responses/IdempotencyPending"
        '413':
          $ref: "#/components/responses/BodyTooLarge"
        '415':
          $ref: "#/components/responses/UnsupportedMediaType"
        '422':
          $ref: "#/components/responses/IdempotencyKeyReused"
        '429':
          $ref: "#/components/responses/QueueFull"
        '500':
          $ref: "#/components/responses/Internal"
        '503':
          $ref: "#/components/responses/Unavailable"
        '507':
          $ref: "#/components/responses/InsufficientStorage"
    options:
      operationId: optionsJobs
      tags: [jobs]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/jobs/{id}":
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: getJob
      tags: [jobs]
      summary: A job's state
      responses:
        '200':
          description: the job
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Job"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '500':
          $ref: "#/components/responses/Internal"
    delete:
      operationId: cancelJob
      tags: [jobs]
      summary: Cancel a queued or running job
      description: >-
        A queued job is canceled at once (200). A running job has its cancel flag set (202;
        its status stays `running` until the engine stops at its next progress point; asking
        again answers 202 again). A finished job (succeeded, failed or canceled) is 409.
      responses:
        '403':
          $ref: "#/components/responses/ForbiddenOrigin"
        '200':
          description: the job was queued and is now canceled
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Job"
                  - properties:
                      status:
                        const: canceled
        '202':
          description: the job is running; cancellation was requested
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Job"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '409':
          $ref: "#/components/responses/Conflict"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsJob
      tags: [jobs]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/jobs/{id}/picture":
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: getJobPicture
      tags: [jobs]
      summary: A succeeded job's picture, as PNG (remesh makes its importance map)
      description: >-
        Present when the job's result lists a `picture` (an operation that makes one,
        succeeded); kept with the job (with --data-dir, on disk beside its record) until the
        job expires. Else 404.
      responses:
        '200':
          description: the PNG
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlImmutable"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            image/png:
              schema:
                type: string
                contentMediaType: image/png
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsJobPicture
      tags: [jobs]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/jobs/{id}/events":
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      operationId: getJobEvents
      tags: [jobs]
      summary: The job's progress as a stream of Server-Sent Events, ending with the job
      description: >-
        A `text/event-stream` (chunked; EventSource reads it). First the job's state now,
        then an event on every change of status or stage and every hundredth of progress
        (coalesced: a slow reader gets the latest state, not a backlog), and once the job
        has ended an `end` event whose data is the job object; then the stream closes. Each
        event has an increasing `id:`; the first carries `retry: 2000`. A quiet stream (a
        job waiting in the queue) gets a `: keepalive` comment after 10 s of silence. A
        reconnecting client is sent the current state again, but one that comes back with
        Last-Event-ID to a job that has ended gets 204 (an EventSource then stops).
        Polling GET /v1/jobs/{id} keeps working.
        Events of the stream, `event: NAME` then `data: JSON`:
        `progress` — {"id", "status", "stage", "progress"}; `end` — the job (the Job schema).
      responses:
        '200':
          description: the stream of events
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            text/event-stream:
              schema:
                type: string
        '204':
          description: a client reconnecting (Last-Event-ID) to a job that has ended
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
        '400':
          $ref: "#/components/responses/UnexpectedBody"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          $ref: "#/components/responses/NotFound"
        '503':
          $ref: "#/components/responses/DatabaseUnavailable"
        '500':
          $ref: "#/components/responses/Internal"
    options:
      operationId: optionsJobEvents
      tags: [jobs]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

  "/v1/process":
    post:
      operationId: process
      tags: [jobs]
      summary: Upload, run and answer with the result in one round trip
      description: >-
        The body is a mesh file as for POST /v1/meshes. The query names the operation, the
        result format and the operation's parameters as NAME=VALUE text, parsed like the
        CLI's --param (typed by the operation table; `operation`, `format` and the Draco
        output options `draco_qp`, `draco_cl`, `draco_vertex_id`, `draco_gltf` are reserved and never
        parameter names; a parameter given twice is 400 invalid-parameter). The
        request waits, without holding a worker or an HTTP thread, until the job ends. The
        job id is in X-Meshd-Job (and Location) on the answer, also on the answer of a
        failed job. A job canceled by a shutdown answers 503 shutting-down.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
        - $ref: "#/components/parameters/ProcessOperation"
        - $ref: "#/components/parameters/ProcessFormat"
        - $ref: "#/components/parameters/DracoQp"
        - $ref: "#/components/parameters/DracoCl"
        - $ref: "#/components/parameters/DracoVertexId"
        - $ref: "#/components/parameters/DracoGltf"
        - $ref: "#/components/parameters/ProcessParams"
      requestBody:
        $ref: "#/components/requestBodies/MeshFile"
      responses:
        '403':
          $ref: "#/components/responses/ForbiddenOrigin"
        '200':
          description: the job succeeded; the body is the result mesh in `format`
          headers:
            Idempotent-Replayed:
              $ref: "#/components/headers/IdempotentReplayed"
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJob"
            Location:
              $ref: "#/components/headers/LocationJob"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            model/obj:
              schema:
                $ref: "#/components/schemas/ObjFile"
            application/x-ply:
              schema:
                $ref: "#/components/schemas/PlyFile"
            application/x-draco:
              schema:
                $ref: "#/components/schemas/DracoFile"
            model/gltf+json:
              schema:
                $ref: "#/components/schemas/GltfFile"
            model/gltf-binary:
              schema:
                $ref: "#/components/schemas/GlbFile"
            application/json:
              schema:
                $ref: "#/components/schemas/JsonMesh"
        '400':
          description: >-
            `bad-request`, `unknown-operation`, `invalid-parameter` (with `param`; also for a
            missing `operation`, an unknown `format`, an unknown parameter), `invalid-mesh`
            (with `line` for OBJ)
          headers:
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum:
                          - "urn:meshd:problem:bad-request"
                          - "urn:meshd:problem:unknown-operation"
                          - "urn:meshd:problem:invalid-parameter"
                          - "urn:meshd:problem:invalid-mesh"
        '401':
          $ref: "#/components/responses/Unauthorized"
        '404':
          description: the result mesh expired before the answer could be written (a --result-ttl shorter than the job)
          headers:
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJob"
            Location:
              $ref: "#/components/headers/LocationJob"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:not-found"]
        '409':
          $ref: "#/components/responses/IdempotencyPending"
        '413':
          $ref: "#/components/responses/UploadTooLarge"
        '415':
          $ref: "#/components/responses/UnsupportedMediaType"
        '422':
          description: "the job failed because the operation refused the mesh (`unprocessable-mesh`, with X-Meshd-Job and Location), or the Idempotency-Key belongs to another request (`idempotency-key-reused`, no job)"
          headers:
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJobIfAny"
            Location:
              $ref: "#/components/headers/LocationJobIfAny"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:unprocessable-mesh", "urn:meshd:problem:idempotency-key-reused"]
        '429':
          $ref: "#/components/responses/QueueFull"
        '500':
          description: "an internal error; X-Meshd-Job and Location when a job was created"
          headers:
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJobIfAny"
            Location:
              $ref: "#/components/headers/LocationJobIfAny"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:internal"]
        '503':
          description: >-
            `out-of-memory` (the job ran out of memory), `shutting-down` (draining: refused
            before the upload, or the job was canceled by the shutdown), `uploads-busy` (the
            bodies in flight at --upload-budget-mb, with Retry-After); X-Meshd-Job and
            Location when a job was created
          headers:
            Retry-After:
              $ref: "#/components/headers/RetryAfterIfAny"
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJobIfAny"
            Location:
              $ref: "#/components/headers/LocationJobIfAny"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:out-of-memory", "urn:meshd:problem:shutting-down",
                               "urn:meshd:problem:uploads-busy"]
        '507':
          description: >-
            `insufficient-storage`: the data directory cannot store the upload, or the job's
            result (then with X-Meshd-Job and Location)
          headers:
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJobIfAny"
            Location:
              $ref: "#/components/headers/LocationJobIfAny"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:insufficient-storage"]
        '504':
          description: the job ran longer than --job-timeout
          headers:
            X-Meshd-Job:
              $ref: "#/components/headers/XMeshdJob"
            Location:
              $ref: "#/components/headers/LocationJob"
            Cache-Control:
              $ref: "#/components/headers/CacheControlNoStore"
            Access-Control-Allow-Origin:
              $ref: "#/components/headers/AccessControlAllowOrigin"
            Vary:
              $ref: "#/components/headers/Vary"
            Access-Control-Expose-Headers:
              $ref: "#/components/headers/AccessControlExposeHeaders"
          content:
            application/problem+json:
              schema:
                allOf:
                  - $ref: "#/components/schemas/Problem"
                  - properties:
                      type:
                        enum: ["urn:meshd:problem:job-timeout"]
    options:
      operationId: optionsProcess
      tags: [jobs]
      summary: CORS preflight
      security: []
      responses:
        '204':
          $ref: "#/components/responses/Preflight"
        '404':
          $ref: "#/components/responses/NotFound"

# Answers that belong to no documented operation: an unknown route (404, before
# authentication), a method a route does not have (405; 401 first on a route that needs
# a token), a request target with over 100 query parameters on any route (414, before
# anything else) and a Host the daemon does not serve (421, before routing: DNS rebinding). tests/api/schema.py validate_response uses them for path_template None and for
# a method the path item lacks.
x-meshd-routing-responses:
  '401':
    $ref: "#/components/responses/Unauthorized"
  '414':
    $ref: "#/components/responses/UriTooLong"
  '421':
    $ref: "#/components/responses/MisdirectedRequest"
  '404':
    $ref: "#/components/responses/NotFound"
  '405':
    $ref: "#/components/responses/MethodNotAllowed"

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: >-
        Only when the daemon runs with --token-file: then every route except /v1/health,
        /v1/ready, /metrics and OPTIONS preflights needs `Authorization: Bearer <token>`
        (compared in constant time), else 401 `unauthorized` with `WWW-Authenticate:
        Bearer`. Without --token-file no route needs a token.

  parameters:
    MeshId:
      name: id
      in: path
      required: true
      description: a mesh id; anything that is not 32 lowercase hex characters is 404 not-found
      schema:
        $ref: "#/components/schemas/Id"
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      required: false
      description: >-
        1 to 255 visible ASCII characters naming this request: a retry with the same key
        and the same request (method, path, query, Content-Type, body) is answered with the
        first one's success again (`Idempotent-Replayed: true`) instead of making a second
        mesh or job; the same key with another request is 422 idempotency-key-reused; a
        retry while the first is still being answered is 409 conflict. An answer that is no
        success frees the key. Keys are held --result-ttl seconds after their answer, in
        the daemon's memory (a restart forgets them).
      schema:
        type: string
        minLength: 1
        maxLength: 255
        pattern: '^[!-~]+$'
    JobId:
      name: id
      in: path
      required: true
      description: a job id; anything that is not 32 lowercase hex characters is 404 not-found
      schema:
        $ref: "#/components/schemas/Id"
    DataFormat:
      name: format
      in: query
      required: false
      description: "the format to answer in (default: the mesh's `format`); anything else is 400 invalid-parameter (param `format`)"
      schema:
        $ref: "#/components/schemas/OutputFormat"
    DracoQp:
      name: draco_qp
      in: query
      required: false
      description: "format=drc, and gltf/glb with draco_gltf: quantization bits of positions, normals and float fields (0: none, float32 values); texcoords, uv, integer fields and vertex_id are always exact. Out of range is 400 invalid-parameter (param `draco_qp`)"
      schema:
        type: integer
        minimum: 0
        maximum: 24
        default: 14
    DracoCl:
      name: draco_cl
      in: query
      required: false
      description: "format=drc, and gltf/glb with draco_gltf: Draco compression level, 0 (sequential coder: fastest, keeps the vertex order) to 10 (smallest); out of range is 400 invalid-parameter (param `draco_cl`)"
      schema:
        type: integer
        minimum: 0
        maximum: 10
        default: 7
    DracoVertexId:
      name: draco_vertex_id
      in: query
      required: false
      description: "format=drc: add the vertex_id attribute (each point's index in the stored mesh), true/false/1/0/yes/no/on/off"
      schema:
        type: string
        enum: ["true", "false", "1", "0", "yes", "no", "on", "off"]
        default: "true"
    DracoGltf:
      name: draco_gltf
      in: query
      required: false
      description: "format=gltf|glb: the primitive as KHR_draco_mesh_compression (a required extension: loaders need a Draco decoder, three.js's DRACOLoader), quantized and coded by draco_qp and draco_cl; true/false/1/0/yes/no/on/off"
      schema:
        type: string
        enum: ["true", "false", "1", "0", "yes", "no", "on", "off"]
        default: "false"
    IfNoneMatch:
      name: If-None-Match
      in: header
      required: false
      description: an ETag of an earlier answer; when it is the current one the answer is 304
      schema:
        type: string
    ProcessOperation:
      name: operation
      in: query
      required: true
      description: "the operation's name, one of x-meshd-operations / GET /v1/operations, or a pipeline of 1 to 8 names joined by commas (`smooth,remesh,curvature`: each step on the previous one's output, one job, as POST /v1/jobs with steps); missing is 400 invalid-parameter (param `operation`), an unknown name is 400 unknown-operation, more than 8 steps 400 invalid-parameter"
      schema:
        type: string
    ProcessFormat:
      name: format
      in: query
      required: false
      description: "the result's format (default: the upload's format)"
      schema:
        $ref: "#/components/schemas/OutputFormat"
    ProcessParams:
      name: params
      in: query
      required: false
      description: >-
        The operation's parameters, each as its own NAME=VALUE query parameter (for
        example `method=cotan&fit_rings=3`), parsed like `meshd process --param`: numbers
        in C locale, booleans true/false/1/0/yes/no/on/off, enums by choice name, lists as
        numbers separated by commas (`sources=0,512`). In a pipeline, `STEP.NAME=VALUE`
        sets NAME of one step (STEP: its operation's name or its 1-based index, as
        `smooth.iterations=3` or `2.method=cotan`) and a plain NAME every step that has it;
        a refusal's detail names the step ("step 2 of 3 (remesh): ..."). Unknown
        names, bad values, out-of-range values and a parameter given twice are 400
        invalid-parameter with `param`.
      style: form
      explode: true
      schema:
        type: object
        additionalProperties:
          type: string

  requestBodies:
    MeshFile:
      required: true
      description: >-
        The raw mesh file. model/obj and text/plain are OBJ; application/octet-stream and
        no Content-Type are sniffed (Draco by its magic, PLY by "ply", OBJ when text);
        application/x-ply is PLY (ascii or binary); application/x-draco is Draco (a mesh;
        a point cloud, a file without positions or a corrupt one is 400 invalid-mesh).
        application/x-www-form-urlencoded (what `curl --data-binary` sends unless told
        otherwise) is sniffed like application/octet-stream, so the obvious curl command
        works. Any other media type is 415. An empty body is 400 invalid-mesh.
      content:
        model/obj:
          schema:
            $ref: "#/components/schemas/ObjFile"
        text/plain:
          schema:
            $ref: "#/components/schemas/ObjFile"
        application/octet-stream:
          schema:
            type: string
            contentMediaType: application/octet-stream
        application/x-www-form-urlencoded:
          schema:
            type: string
            contentMediaType: application/octet-stream
        application/x-ply:
          schema:
            $ref: "#/components/schemas/PlyFile"
        application/x-draco:
          schema:
            type: string
            contentMediaType: application/x-draco

  headers:
    CacheControlNoStore:
      description: every response except mesh data
      required: true
      schema:
        const: no-store
    CacheControlImmutable:
      description: mesh data never changes under its id
      required: true
      schema:
        const: "private, max-age=31536000, immutable"
    AccessControlAllowOrigin:
      description: "with --cors-origin: the configured origin, or *"
      required: false
      schema:
        type: string
        minLength: 1
    Vary:
      description: "with --cors-origin: Origin"
      required: false
      schema:
        type: string
        pattern: '(^|,) *Origin *(,|$)'
    AccessControlExposeHeaders:
      description: "with --cors-origin: Location, Retry-After, ETag, X-Meshd-Job, Idempotent-Replayed"
      required: false
      schema:
        type: string
        pattern: '^(?=.*\bLocation\b)(?=.*\bRetry-After\b)(?=.*\bETag\b)(?=.*\bX-Meshd-Job\b)'
    AccessControlAllowMethods:
      description: "with --cors-origin: the route's methods"
      required: false
      schema:
        type: string
        pattern: '^[A-Z]+( *, *[A-Z]+)*$'
    AccessControlAllowHeaders:
      description: "with --cors-origin: Authorization, Content-Type"
      required: false
      schema:
        type: string
        pattern: '^(?=.*\bAuthorization\b)(?=.*\bContent-Type\b)'
    AccessControlMaxAge:
      description: "with --cors-origin: 600 (seconds)"
      required: false
      schema:
        type: integer
        const: 600
    Allow:
      description: the methods of the route, OPTIONS included (e.g. "GET, DELETE, OPTIONS")
      required: true
      schema:
        type: string
        pattern: '^[A-Z]+( *, *[A-Z]+)*$'
    LocationMesh:
      description: the new mesh, /v1/meshes/{id}
      required: true
      schema:
        type: string
        pattern: '^/v1/meshes/[0-9a-f]{32}$'
    LocationJob:
      description: the job, /v1/jobs/{id}
      required: true
      schema:
        type: string
        pattern: '^/v1/jobs/[0-9a-f]{32}$'
    LocationJobIfAny:
      description: the job, /v1/jobs/{id}, when one was created
      required: false
      schema:
        type: string
        pattern: '^/v1/jobs/[0-9a-f]{32}$'
    IdempotentReplayed:
      description: the answer is the stored one of an earlier request with this Idempotency-Key
      required: false
      schema:
        type: string
        enum: ["true"]
    XMeshdJob:
      description: the job's id
      required: true
      schema:
        $ref: "#/components/schemas/Id"
    XMeshdJobIfAny:
      description: the job's id, when one was created
      required: false
      schema:
        $ref: "#/components/schemas/Id"
    RetryAfter:
      description: seconds to wait before trying again
      required: true
      schema:
        type: integer
        minimum: 1
    RetryAfterIfAny:
      description: seconds to wait before trying again (`uploads-busy`)
      required: false
      schema:
        type: integer
        minimum: 1
    WWWAuthenticate:
      description: Bearer
      required: true
      schema:
        type: string
        pattern: '^Bearer( |$)'
    ETag:
      description: '"<id>-<format>" (a strong ETag: the mesh id and the format of the body; for drc also the Draco options, "<id>-drc-q<draco_qp>-c<draco_cl>-v<0|1>", for gltf/glb with draco_gltf "<id>-glb-draco-q<draco_qp>-c<draco_cl>")'
      required: true
      schema:
        type: string
        pattern: '^"[0-9a-f]{32}-(obj|ply|json|gltf|glb|drc-q[0-9]+-c[0-9]+-v[01])"$'

  responses:
    Preflight:
      description: >-
        OPTIONS on any route (no token needed): 204 with Allow; with --cors-origin also the
        CORS preflight headers.
      headers:
        Allow:
          $ref: "#/components/headers/Allow"
        Access-Control-Allow-Methods:
          $ref: "#/components/headers/AccessControlAllowMethods"
        Access-Control-Allow-Headers:
          $ref: "#/components/headers/AccessControlAllowHeaders"
        Access-Control-Max-Age:
          $ref: "#/components/headers/AccessControlMaxAge"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
    Unauthorized:
      description: "a token is configured and the request has none or a wrong one"
      headers:
        WWW-Authenticate:
          $ref: "#/components/headers/WWWAuthenticate"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:unauthorized"]
    NotFound:
      description: "unknown, expired or malformed id; or an unknown route"
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:not-found"]
    MethodNotAllowed:
      description: a method the route does not have
      headers:
        Allow:
          $ref: "#/components/headers/Allow"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:method-not-allowed"]
    IdempotencyPending:
      description: the first request with this Idempotency-Key is still being answered (`conflict`)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:conflict"]
    IdempotencyKeyReused:
      description: the Idempotency-Key was used for another request (`idempotency-key-reused`)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:idempotency-key-reused"]
    Conflict:
      description: the job has already finished (succeeded, failed or canceled)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:conflict"]
    UploadTooLarge:
      description: "over --max-upload-mb (`payload-too-large`) or over --max-vertices (`mesh-too-large`)"
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:payload-too-large", "urn:meshd:problem:mesh-too-large"]
    BodyTooLarge:
      description: a request body over --max-upload-mb
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:payload-too-large"]
    UnsupportedMediaType:
      description: a request body Content-Type the route does not take (or cannot read yet)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:unsupported-media-type"]
    ForbiddenOrigin:
      description: >-
        a state-changing request (POST, DELETE) from a web page of another origin than the
        daemon's own or --cors-origin (its Origin header says which): a browser sends such
        "simple" requests without a preflight, so they are refused here
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:forbidden-origin"]
    QueueFull:
      description: the job queue is full; try again after Retry-After seconds
      headers:
        Retry-After:
          $ref: "#/components/headers/RetryAfter"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:queue-full"]
    Unavailable:
      description: >-
        draining (`shutting-down`), not enough memory for the request (`out-of-memory`),
        the request bodies in flight at --upload-budget-mb (`uploads-busy`, with Retry-After),
        or in the cluster the database unreachable (`database-unavailable`, with Retry-After:
        nothing was accepted)
      headers:
        Retry-After:
          $ref: "#/components/headers/RetryAfterIfAny"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:shutting-down", "urn:meshd:problem:out-of-memory",
                           "urn:meshd:problem:uploads-busy", "urn:meshd:problem:database-unavailable"]
    DatabaseUnavailable:
      description: >-
        the cluster (--database) only: this replica cannot reach the database, so it cannot
        say whether the job or mesh exists (`database-unavailable`, with Retry-After); the
        replicas reconnect with a backoff, retry shortly
      headers:
        Retry-After:
          $ref: "#/components/headers/RetryAfterIfAny"
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    const: "urn:meshd:problem:database-unavailable"
    UnexpectedBody:
      description: a request body on a method that takes none (`bad-request`)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:bad-request"]
    MisdirectedRequest:
      description: >-
        the Host header names a host this daemon does not serve (`misdirected-request`):
        it serves localhost, IP addresses, the --listen host and --allowed-hosts; a guard
        against DNS rebinding, checked before routing
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:misdirected-request"]
    UriTooLong:
      description: >-
        more than 100 query parameters (`uri-too-long`), answered before routing, with
        Connection: close
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:uri-too-long"]
    InsufficientStorage:
      description: >-
        the data directory cannot store it (`insufficient-storage`: the disk is full, or a
        write failed; the detail says why); nothing was stored
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:insufficient-storage"]
    OutOfMemory:
      description: not enough memory to write the answer (`out-of-memory`)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:out-of-memory"]
    Internal:
      description: an internal error (a bug, or an allocation failure outside a job)
      headers:
        Cache-Control:
          $ref: "#/components/headers/CacheControlNoStore"
        Access-Control-Allow-Origin:
          $ref: "#/components/headers/AccessControlAllowOrigin"
        Vary:
          $ref: "#/components/headers/Vary"
        Access-Control-Expose-Headers:
          $ref: "#/components/headers/AccessControlExposeHeaders"
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:meshd:problem:internal"]

  schemas:
    Id:
      description: a mesh or job id, 128 random bits as 32 lowercase hex characters
      type: string
      pattern: '^[0-9a-f]{32}$'
      example: "3f2a9c0d5e6b47a18c9d0e1f2a3b4c5d"
    Timestamp:
      description: RFC 3339, UTC, with milliseconds
      type: string
      format: date-time
      pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$'
      example: "2026-12-12T20:05:00.123Z"
    MeshFormat:
      description: a stored mesh's format (that of its upload; a result takes its input's)
      type: string
      enum: [obj, ply, drc, json]
    OutputFormat:
      description: the formats meshd writes (gltf and glb are output only)
      type: string
      enum: [obj, ply, drc, json, gltf, glb]
    ObjFile:
      description: a Wavefront OBJ file
      type: string
      contentMediaType: model/obj
    PlyFile:
      description: a binary PLY file, every field a vertex property
      type: string
      contentMediaType: application/x-ply
    DracoFile:
      description: >-
        A Draco mesh (docs/draco.md): every per-vertex field is an attribute with metadata
        entry `name`; `position` is attribute 0, `vertex_id` (the point's vertex in the
        stored mesh) the last; `draco_attributes` of the mesh or job gives every id
      type: string
      contentMediaType: application/x-draco
    GltfFile:
      description: >-
        glTF 2.0 (docs/gltf.md): one mesh, its buffer a base64 data: URI; NORMAL,
        TEXCOORD_0 (v flipped) and every other per-vertex field as a custom attribute
        `_NAME`, the fields listed with their ranges in the mesh's extras
      type: object
      required: [asset, scenes, meshes, accessors, bufferViews, buffers]
      properties:
        asset:
          type: object
          required: [version]
          properties:
            version:
              const: "2.0"
        scenes:
          type: array
        meshes:
          type: array
        accessors:
          type: array
        bufferViews:
          type: array
        buffers:
          type: array
    GlbFile:
      description: the same glTF 2.0 mesh as one binary GLB file
      type: string
      contentMediaType: model/gltf-binary
    DracoAttributes:
      description: >-
        The Draco unique id of each attribute a format=drc answer carries, by name
        (position, texcoord when the mesh has texture coordinates, each field, vertex_id),
        for decoders such as three.js's DRACOLoader that fetch attributes by id
      type: object
      additionalProperties:
        type: integer
        minimum: 0

    Problem:
      description: >-
        An RFC 9457 problem. `type` is "urn:meshd:problem:<slug>" with a slug of
        proto/problems.json, whose `title` and `status` it carries (`status` equals the HTTP
        status of the answer; in a job's `error`, the status the problem type has).
        `instance` is the request path (in a job's `error`, the job's path /v1/jobs/{id}).
        `param` names the parameter of an invalid-parameter problem, `line` the OBJ line of
        an invalid-mesh problem (1-based), `offset` the byte offset in a binary file.
      type: object
      required: [type, title, status, detail, instance]
      properties:
        type:
          type: string
          pattern: '^urn:meshd:problem:[a-z0-9]+(-[a-z0-9]+)*$'
        title:
          type: string
          minLength: 1
        status:
          type: integer
          minimum: 400
          maximum: 599
        detail:
          type: string
          minLength: 1
        instance:
          type: string
          pattern: '^/'
        param:
          type: string
          minLength: 1
        line:
          type: integer
          minimum: 1
        offset:
          type: integer
          minimum: 0
      example:
        type: "urn:meshd:problem:invalid-parameter"
        title: Invalid parameter
        status: 400
        detail: "parameter fit_rings = 9 is out of range [1, 4]"
        instance: /v1/jobs
        param: fit_rings

    JobError:
      description: the problem of a failed or canceled job, with the status its type has in proto/problems.json
      allOf:
        - $ref: "#/components/schemas/Problem"
        - oneOf:
            - description: the operation refused the mesh
              properties:
                type:
                  const: "urn:meshd:problem:unprocessable-mesh"
                status:
                  const: 422
            - description: the job ran longer than --job-timeout
              properties:
                type:
                  const: "urn:meshd:problem:job-timeout"
                status:
                  const: 504
            - description: the job ran out of memory
              properties:
                type:
                  const: "urn:meshd:problem:out-of-memory"
                status:
                  const: 503
            - description: the data directory could not store the result
              properties:
                type:
                  const: "urn:meshd:problem:insufficient-storage"
                status:
                  const: 507
            - description: an internal error
              properties:
                type:
                  const: "urn:meshd:problem:internal"
                status:
                  const: 500
            - description: the daemon stopped while the job was queued or running
              properties:
                type:
                  const: "urn:meshd:problem:job-interrupted"
                status:
                  const: 500
            - description: >-
                the cluster: the replica running the job stopped renewing its lease on each of
                its --max-attempts attempts (killed, its host lost, cut off from the database)
              properties:
                type:
                  const: "urn:meshd:problem:job-lost"
                status:
                  const: 500
            - description: the job was canceled (DELETE /v1/jobs/{id}, or a shutdown)
              properties:
                type:
                  const: "urn:meshd:problem:job-canceled"
                status:
                  const: 409

    Health:
      type: object
      additionalProperties: false
      required: [status, version, workers, queue_depth, queue_capacity, jobs_running, jobs_held, meshes_stored, bytes_stored, uptime_s, draining, database]
      properties:
        status:
          description: always "ok" while the daemon answers (liveness); `draining` tells readiness apart
          const: ok
        version:
          type: string
          minLength: 1
        workers:
          type: integer
          minimum: 1
        queue_depth:
          description: jobs waiting (not running)
          type: integer
          minimum: 0
        queue_capacity:
          description: --queue
          type: integer
          minimum: 0
        jobs_running:
          type: integer
          minimum: 0
        jobs_held:
          description: jobs the daemon remembers (queued, running, and finished ones until their TTL)
          type: integer
          minimum: 0
        meshes_stored:
          type: integer
          minimum: 0
        bytes_stored:
          type: integer
          minimum: 0
        uptime_s:
          type: number
          minimum: 0
        draining:
          type: boolean
        database:
          description: >-
            the cluster (--database): whether this replica reaches the database (then
            queue_depth and jobs_running are the cluster's); null for a daemon alone
          enum: [up, unreachable, null]
      example:
        status: ok
        version: "0.1.0"
        workers: 2
        queue_depth: 0
        queue_capacity: 64
        jobs_running: 0
        jobs_held: 0
        meshes_stored: 0
        bytes_stored: 0
        uptime_s: 12.5
        draining: false
        database: null

    Ready:
      type: object
      additionalProperties: false
      required: [ready]
      properties:
        ready:
          const: true
      example:
        ready: true

    OperationTable:
      description: the engine's operation table (GET /v1/operations, `meshd ops --json`)
      type: object
      additionalProperties: false
      required: [operations]
      properties:
        operations:
          type: array
          items:
            $ref: "#/components/schemas/Operation"
    Operation:
      type: object
      additionalProperties: false
      required: [name, summary, params, fields]
      properties:
        name:
          type: string
          pattern: '^[a-z][a-z0-9_]*$'
        summary:
          type: string
          minLength: 1
        params:
          type: array
          items:
            $ref: "#/components/schemas/Param"
        example:
          description: >-
            parameter values with which the operation runs on any mesh, for an operation
            whose defaults it refuses (geodesic needs a source)
          $ref: "#/components/schemas/ParamValues"
        fields:
          type: array
          items:
            $ref: "#/components/schemas/Field"
    ParamValues:
      description: >-
        parameter values by name, JSON typed: numbers for integer and number parameters,
        booleans, strings for enums, arrays of numbers for lists (nested arrays such as
        [[x, y, z], ...] are flattened)
      type: object
      additionalProperties:
        oneOf:
          - type: [number, boolean, string]
          - type: array
            items:
              oneOf:
                - type: number
                - type: array
                  items:
                    type: number
    ParamName:
      description: "a parameter name; `operation`, `format` and the Draco output options `draco_qp`, `draco_cl`, `draco_vertex_id`, `draco_gltf` are reserved (query names of POST /v1/process)"
      type: string
      pattern: '^[a-z][a-z0-9_]*$'
      not:
        enum: [operation, format, draco_qp, draco_cl, draco_vertex_id, draco_gltf]
    Param:
      description: >-
        One parameter of an operation: its JSON type, default, inclusive range (integer and
        number) or choices (string), and a one-line description.
      x-meshd-invariant: operation-param
      oneOf:
        - type: object
          additionalProperties: false
          required: [name, type, default, minimum, maximum, description]
          properties:
            name:
              $ref: "#/components/schemas/ParamName"
            type:
              const: integer
            default:
              type: integer
            minimum:
              type: number
            maximum:
              type: number
            description:
              type: string
              minLength: 1
        - type: object
          additionalProperties: false
          required: [name, type, default, minimum, maximum, description]
          properties:
            name:
              $ref: "#/components/schemas/ParamName"
            type:
              const: number
            default:
              type: number
            minimum:
              type: number
            maximum:
              type: number
            description:
              type: string
              minLength: 1
        - type: object
          additionalProperties: false
          required: [name, type, default, description]
          properties:
            name:
              $ref: "#/components/schemas/ParamName"
            type:
              const: boolean
            default:
              type: boolean
            description:
              type: string
              minLength: 1
        - type: object
          additionalProperties: false
          required: [name, type, default, items, description]
          properties:
            name:
              $ref: "#/components/schemas/ParamName"
            type:
              const: array
            default:
              type: array
              maxItems: 0
            items:
              type: object
              additionalProperties: false
              required: [type, minimum, maximum]
              properties:
                type:
                  const: number
                minimum:
                  type: number
                maximum:
                  type: number
            description:
              type: string
              minLength: 1
        - type: object
          additionalProperties: false
          required: [name, type, default, enum, description]
          properties:
            name:
              $ref: "#/components/schemas/ParamName"
            type:
              const: string
            default:
              type: string
            enum:
              type: array
              minItems: 1
              uniqueItems: true
              items:
                type: string
            description:
              type: string
              minLength: 1
    Field:
      description: a per-vertex field an operation produces, with its number of components
      type: object
      additionalProperties: false
      required: [name, dims, description]
      properties:
        name:
          type: string
          pattern: '^[a-z][a-z0-9_]*$'
        dims:
          type: integer
          minimum: 1
        description:
          type: string
          minLength: 1
        methods:
          description: the methods that make the field, when not every one of the operation's does
          type: array
          minItems: 1
          items:
            type: string

    MeshFacts:
      description: >-
        A stored mesh: its topology and quality facts (DESIGN.md section 3, as `meshd info`
        prints them; counts are after reading: unreferenced vertices dropped, polygons
        fan-triangulated) and the store's facts (id, format, bytes, fields, times, source).
      type: object
      additionalProperties: false
      required: [id, format, bytes, fields, created_at, expires_at, source_job, vertices, faces, edges, components, boundary_loops, nonmanifold_edges, nonmanifold_vertices, euler_characteristic, genus, orientable, degenerate_faces, unreferenced_vertices, polygons_triangulated, dropped_faces, has_texcoords, bbox_min, bbox_max]
      properties:
        id:
          $ref: "#/components/schemas/Id"
        format:
          $ref: "#/components/schemas/MeshFormat"
        bytes:
          description: size of the upload, or of the result as first written
          type: integer
          minimum: 0
        fields:
          description: names of the per-vertex fields, in order
          type: array
          items:
            type: string
        draco_attributes:
          $ref: "#/components/schemas/DracoAttributes"
        created_at:
          $ref: "#/components/schemas/Timestamp"
        expires_at:
          description: "when --result-ttl forgets it (uploads: counted from their last use by a job); null when it never expires"
          type: [string, "null"]
          pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$'
        source_job:
          description: the job that produced it; null for an upload
          type: [string, "null"]
          pattern: '^[0-9a-f]{32}$'
        vertices:
          type: integer
          minimum: 1
        faces:
          description: triangles (an upload without faces is 400 invalid-mesh)
          type: integer
          minimum: 1
        edges:
          type: integer
          minimum: 0
        components:
          type: integer
          minimum: 1
        boundary_loops:
          type: integer
          minimum: 0
        nonmanifold_edges:
          type: integer
          minimum: 0
        nonmanifold_vertices:
          type: integer
          minimum: 0
        euler_characteristic:
          type: integer
        genus:
          description: null where undefined (boundary, non-manifold or non-orientable)
          type: [integer, "null"]
          minimum: 0
        orientable:
          type: boolean
        degenerate_faces:
          description: zero-area triangles
          type: integer
          minimum: 0
        unreferenced_vertices:
          description: vertices no face uses, dropped on read
          type: integer
          minimum: 0
        polygons_triangulated:
          type: integer
          minimum: 0
        dropped_faces:
          description: faces dropped on read (repeated vertex indices)
          type: integer
          minimum: 0
        has_texcoords:
          type: boolean
        bbox_min:
          type: array
          minItems: 3
          maxItems: 3
          items:
            type: number
        bbox_max:
          type: array
          minItems: 3
          maxItems: 3
          items:
            type: number
      example:
        id: "3f2a9c0d5e6b47a18c9d0e1f2a3b4c5d"
        format: obj
        bytes: 2048
        fields: []
        created_at: "2026-12-12T20:05:00.123Z"
        expires_at: "2026-12-12T21:05:00.123Z"
        source_job: null
        vertices: 6
        faces: 8
        edges: 12
        components: 1
        boundary_loops: 0
        nonmanifold_edges: 0
        nonmanifold_vertices: 0
        euler_characteristic: 2
        genus: 0
        orientable: true
        degenerate_faces: 0
        unreferenced_vertices: 0
        polygons_triangulated: 0
        dropped_faces: 0
        has_texcoords: false
        bbox_min: [-1, -1, -1]
        bbox_max: [1, 1, 1]

    JobRequest:
      description: >-
        One operation (operation, params), or a pipeline (steps: 1 to 8 operations, each run
        on the previous one's output; every step is checked before the job is queued, a
        refusal names the step: "step 2 of 3 (remesh): ...")
      type: object
      additionalProperties: false
      required: [mesh]
      properties:
        mesh:
          description: the input mesh's id (an upload or an earlier job's result)
          type: string
        operation:
          description: an operation's name (x-meshd-operations)
          type: string
        params:
          $ref: "#/components/schemas/ParamValues"
        steps:
          type: array
          minItems: 1
          maxItems: 8
          items:
            type: object
            additionalProperties: false
            required: [operation]
            properties:
              operation:
                type: string
              params:
                $ref: "#/components/schemas/ParamValues"
      oneOf:
        - required: [operation]
        - required: [steps]
      example:
        mesh: "3f2a9c0d5e6b47a18c9d0e1f2a3b4c5d"
        operation: curvature
        params:
          method: cotan

    Job:
      description: >-
        A job. `progress` is 0 while queued and 1 once succeeded; `stage` is the current
        stage's name ("queued" before it starts). `error` is set exactly when the job
        failed or was canceled, `result` exactly when it succeeded.
      type: object
      additionalProperties: false
      required: [id, status, operation, mesh, params, progress, stage, created_at, started_at, finished_at, error, result]
      x-meshd-invariant: job
      properties:
        id:
          $ref: "#/components/schemas/Id"
        status:
          type: string
          enum: [queued, running, succeeded, failed, canceled]
        operation:
          description: the operation's name; a pipeline's names joined by commas (smooth,remesh,curvature)
          type: string
        mesh:
          description: the input mesh
          $ref: "#/components/schemas/Id"
        steps:
          description: a pipeline's steps, each with its resolved parameters (absent for one operation)
          type: array
          items:
            type: object
            additionalProperties: false
            required: [operation, params]
            properties:
              operation:
                type: string
              params:
                type: object
        params:
          description: "the resolved parameters: every parameter of the operation with its value (enums by name, lists flat); {} for a pipeline (see steps)"
          type: object
          additionalProperties:
            oneOf:
              - type: [number, boolean, string]
              - type: array
                items:
                  type: number
        progress:
          type: number
          minimum: 0
          maximum: 1
        stage:
          type: string
        created_at:
          $ref: "#/components/schemas/Timestamp"
        started_at:
          type: [string, "null"]
          pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$'
        finished_at:
          type: [string, "null"]
          pattern: '^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}Z$'
        error:
          anyOf:
            - $ref: "#/components/schemas/JobError"
            - type: "null"
        result:
          anyOf:
            - $ref: "#/components/schemas/JobResult"
            - type: "null"
      oneOf:
        - description: queued
          properties:
            status:
              const: queued
            progress:
              const: 0
            started_at:
              type: "null"
            finished_at:
              type: "null"
            error:
              type: "null"
            result:
              type: "null"
        - description: running (also after a cancel request, until the engine stops)
          properties:
            status:
              const: running
            started_at:
              type: string
            finished_at:
              type: "null"
            error:
              type: "null"
            result:
              type: "null"
        - description: succeeded
          properties:
            status:
              const: succeeded
            progress:
              const: 1
            started_at:
              type: string
            finished_at:
              type: string
            error:
              type: "null"
            result:
              type: object
        - description: "failed (started_at null when it failed before it started: job-interrupted)"
          properties:
            status:
              const: failed
            finished_at:
              type: string
            error:
              type: object
              properties:
                type:
                  not:
                    const: "urn:meshd:problem:job-canceled"
            result:
              type: "null"
        - description: "canceled (started_at null when it was canceled while queued)"
          properties:
            status:
              const: canceled
            finished_at:
              type: string
            error:
              type: object
              properties:
                type:
                  const: "urn:meshd:problem:job-canceled"
            result:
              type: "null"
      example:
        id: "9b1c2d3e4f5a46b7a8c9d0e1f2a3b4c5"
        status: succeeded
        operation: curvature
        mesh: "3f2a9c0d5e6b47a18c9d0e1f2a3b4c5d"
        params:
          method: fit
          fit_rings: 2
        progress: 1
        stage: curvature
        created_at: "2026-12-12T20:05:00.123Z"
        started_at: "2026-12-12T20:05:00.125Z"
        finished_at: "2026-12-12T20:05:00.250Z"
        error: null
        result:
          mesh: "0a1b2c3d4e5f46a7b8c9d0e1f2a3b4c5"
          fields: [normal, vertex_area, mean_curvature, gaussian_curvature, k_min, k_max, dir_min, dir_max, is_boundary]
          stats:
            operation: curvature
            method: fit
            time_total_s: 0.12

    JobResult:
      type: object
      additionalProperties: false
      required: [mesh, fields, stats]
      properties:
        mesh:
          description: the output, a stored mesh (it can be the input of the next job)
          $ref: "#/components/schemas/Id"
        fields:
          description: names of the output's per-vertex fields
          type: array
          items:
            type: string
        draco_attributes:
          $ref: "#/components/schemas/DracoAttributes"
        stats:
          $ref: "#/components/schemas/ResultStats"
        steps:
          description: a pipeline's stats per step (the last step's are `stats`)
          type: array
          items:
            type: object
            additionalProperties: false
            required: [operation, stats]
            properties:
              operation:
                type: string
              stats:
                $ref: "#/components/schemas/ResultStats"
        picture:
          description: >-
            the operation's picture, when it makes one (remesh: its importance map), at
            GET /v1/jobs/{id}/picture
          type: object
          additionalProperties: false
          required: [href, name, type]
          properties:
            href:
              type: string
              pattern: '^/v1/jobs/[0-9a-f]{32}/picture$'
            name:
              type: string
              minLength: 1
            type:
              const: image/png

    Stats:
      description: a flat object of numbers and short strings (a number that is not finite is null)
      type: object
      additionalProperties:
        type: [number, string, "null"]
    ResultStats:
      description: an operation's stats; always with the operation's name and its total wall time
      allOf:
        - $ref: "#/components/schemas/Stats"
        - required: [operation, time_total_s]
          properties:
            operation:
              type: string
            time_total_s:
              type: number
              minimum: 0

    JsonField:
      type: object
      additionalProperties: false
      required: [dims, data]
      properties:
        dims:
          type: integer
          minimum: 1
        data:
          description: "dims x count numbers, element by element; null where the field is undefined (only where the operation's contract says so)"
          type: array
          items:
            type: [number, "null"]
    JsonMesh:
      description: >-
        The JSON mesh form (DESIGN.md section 3): flat arrays a browser can turn into typed
        arrays; vertex order is the mesh's; each field's `data` has dims x vertex_count
        numbers. `texcoords` (u, v pairs) and `face_texcoords` (3 indices per face) come
        together when the mesh has texture coordinates; `face_fields` (dims x face_count
        numbers each) when it has per-face fields. `stats` are the job's for a result, {}
        for an upload.
      type: object
      additionalProperties: false
      required: [vertex_count, face_count, vertices, faces, fields, stats]
      x-meshd-invariant: json-mesh
      properties:
        vertex_count:
          type: integer
          minimum: 0
        face_count:
          type: integer
          minimum: 0
        vertices:
          description: x, y, z of each vertex
          type: array
          items:
            type: number
        faces:
          description: three vertex indices (0-based) per triangle
          type: array
          items:
            type: integer
        texcoords:
          type: array
          items:
            type: number
        face_texcoords:
          type: array
          items:
            type: integer
        fields:
          type: object
          additionalProperties:
            $ref: "#/components/schemas/JsonField"
        face_fields:
          type: object
          additionalProperties:
            $ref: "#/components/schemas/JsonField"
        stats:
          $ref: "#/components/schemas/Stats"
      example:
        vertex_count: 3
        face_count: 1
        vertices: [0, 0, 0, 1, 0, 0, 0, 1, 0]
        faces: [0, 1, 2]
        fields:
          mean_curvature:
            dims: 1
            data: [0, 0, 0]
          normal:
            dims: 3
            data: [0, 0, 1, 0, 0, 1, 0, 0, 1]
        stats:
          time_total_s: 0.001

# The operation table, mirrored from the engine: must equal `meshd ops --json`'s
# "operations" exactly (names, summaries, params with type, default, minimum, maximum,
# enum and description, fields with dims and description, all in order);
# tests/api/openapi_check.py compares them. When an operation or parameter is added in
# the engine, copy it here (the check prints the difference).
x-meshd-operations:
  - name: curvature
    summary: "normals, vertex areas, mean, Gaussian and principal curvatures and directions"
    params:
      - name: method
        type: string
        default: "fit"
        enum: [cotan, fit]
        description: "cotan: Meyer et al. 2002 discrete operators; fit: cubic jet fit, accurate on irregular triangulations such as scans"
      - name: fit_rings
        type: integer
        default: 2
        minimum: 1
        maximum: 4
        description: "neighbourhood of the jet fit in rings of neighbours (grown until it holds enough points to fit)"
      - name: weights
        type: string
        default: "cotan"
        enum: [cotan, robust]
        description: "method=cotan: the Laplacian whose mean curvature normal gives H: cotan (Meyer et al.) or robust (Sharp and Crane 2020: intrinsic Delaunay, mollified; the same on Delaunay meshes, closer on irregular ones)"
    fields:
      - name: normal
        dims: 3
        description: "angle-weighted unit vertex normal, outward on oriented closed meshes"
      - name: vertex_area
        dims: 1
        description: "mixed Voronoi area (Meyer et al. 2002); the areas sum to the surface area"
      - name: mean_curvature
        dims: 1
        description: "H = (k_min + k_max)/2, positive on a sphere (1/r)"
      - name: gaussian_curvature
        dims: 1
        description: "K = k_min k_max; angle defect / area for method cotan"
      - name: k_min
        dims: 1
        description: "smaller principal curvature"
      - name: k_max
        dims: 1
        description: "larger principal curvature"
      - name: dir_min
        dims: 3
        description: "unit principal direction of k_min (sign arbitrary)"
      - name: dir_max
        dims: 3
        description: "unit principal direction of k_max, normal x dir_min"
      - name: is_boundary
        dims: 1
        description: "1 on a boundary vertex (an edge with one face), else 0"
  - name: smooth
    summary: "smoothing: explicit Laplacian, Taubin lambda/mu, implicit fairing, Laplacian mesh optimization"
    params:
      - name: method
        type: string
        default: "implicit"
        enum: [laplacian, taubin, implicit, lmo]
        description: "laplacian: explicit steps; taubin: lambda/mu steps that do not shrink; implicit: Desbrun et al. 1999 backward Euler; lmo: Nealen et al. 2006 least squares"
      - name: weights
        type: string
        default: "cotan"
        enum: [uniform, cotan, robust]
        description: "Laplacian weights: uniform (umbrella), cotan, or robust (Sharp and Crane 2020: the intrinsic Delaunay cotan Laplacian of the tufted cover, never negative, on any mesh; laplacian, taubin and implicit)"
      - name: iterations
        type: integer
        default: 5
        minimum: 1
        maximum: 10000
        description: "steps (laplacian: steps; taubin: lambda/mu pairs; implicit: time steps; lmo: solves)"
      - name: fix_boundary
        type: boolean
        default: true
        description: "boundary vertices stay where they are"
      - name: lambda
        type: number
        default: 0.5
        minimum: 1.0e-06
        maximum: 1
        description: "laplacian, taubin: step factor (cotan steps use the cot weights, clamped at 0, normalized by their sum: the umbrella step on a regular mesh)"
      - name: mu
        type: number
        default: 0
        minimum: -1
        maximum: 0
        description: "taubin: the shrink-compensating factor, < -lambda; 0 = from pass_band (1/lambda + 1/mu = pass_band)"
      - name: pass_band
        type: number
        default: 0.1
        minimum: 0.001
        maximum: 0.999
        description: "taubin: pass-band frequency k_pb used to choose mu (Taubin 1995)"
      - name: time_step
        type: number
        default: 1
        minimum: 1.0e-06
        maximum: 1000000
        description: "implicit: h in units of the mean edge length squared (cotan); dimensionless (uniform)"
      - name: preserve_volume
        type: boolean
        default: true
        description: "implicit: rescale a closed mesh to its original volume after each step"
      - name: lmo_mode
        type: string
        default: "smooth"
        enum: [smooth, shape]
        description: "lmo: smooth (L x = 0) or shape (L_uniform x = L_cot x0: better triangles, same surface)"
      - name: smoothness_weight
        type: number
        default: 1
        minimum: 0
        maximum: 1000000
        description: "lmo: weight W_L of the Laplacian rows"
      - name: position_weight
        type: number
        default: 1
        minimum: 1.0e-06
        maximum: 1000000
        description: "lmo: weight W_P of the positional rows"
      - name: position_weighting
        type: string
        default: "constant"
        enum: [constant, curvature]
        description: "lmo: positional weights constant, or growing with |mean curvature| so features stay"
    fields:
      - name: displacement
        dims: 3
        description: "new position minus old position"
  - name: parameterize
    summary: "flatten a surface to the plane: Tutte, Floater shape-preserving and mean-value, harmonic, LSCM, ABF++; seams cut automatically"
    params:
      - name: method
        type: string
        default: "lscm"
        enum: [tutte, shape_preserving, mean_value, harmonic, lscm, abf]
        description: "tutte (uniform weights), shape_preserving (Floater 1997), mean_value (Floater 2003), harmonic (cotan): boundary fixed on a circle or square; lscm: free boundary, conformal (Levy et al. 2002); abf: free boundary, the angles of ABF++ (Sheffer et al. 2005) laid out by LSCM: less angle distortion on strongly curved surfaces"
      - name: boundary
        type: string
        default: "circle"
        enum: [circle, square]
        description: "fixed-boundary methods: the boundary loop on the unit circle or square, by arc length"
      - name: cut
        type: string
        default: "auto"
        enum: [auto, none]
        description: "auto: cut a closed or multiply-bounded surface into a disk along a short seam; none: refuse anything that is not a disk"
      - name: pinning
        type: string
        default: "farthest"
        enum: [farthest, free]
        description: "lscm, abf: farthest = the two boundary vertices farthest apart pinned (classic LSCM); free = no pins, the energy normalized over the boundary (Mullen et al. 2008; on a planar or developable disk any conformal map has zero energy, so it need not be a similarity)"
      - name: pin_a
        type: integer
        default: -1
        minimum: -1
        maximum: 2147483647
        description: "lscm, abf: first pinned vertex (input index), overriding pinning; -1 = none"
      - name: pin_b
        type: integer
        default: -1
        minimum: -1
        maximum: 2147483647
        description: "lscm, abf: second pinned vertex (input index), given with pin_a"
      - name: repair_flips
        type: boolean
        default: true
        description: "lscm, abf: re-embed the neighbourhood of any folded triangle with convex weights"
      - name: abf_max_steps
        type: integer
        default: 20
        minimum: 1
        maximum: 200
        description: "abf: Newton steps at most (each a sparse factorization); a chart not converged to 1e-9 rad by then is laid out from its 3D angles, as lscm (stats: abf_fallbacks)"
      - name: split_charts
        type: boolean
        default: true
        description: "split a chart whose map folds or overlaps itself into smaller charts until each is one-to-one (false: one chart per component, folds and overlaps counted)"
      - name: max_area_shrink
        type: number
        default: 0
        minimum: 0
        maximum: 1000000000000000
        description: "with split_charts: also split a chart where a triangle gets less than 1/max_area_shrink of its share of the surface in the chart's uv area (a conformal map shrinks protrusions exponentially; 1000 keeps the texel density within that factor); 0 = no limit"
      - name: padding
        type: number
        default: 0.005
        minimum: 0
        maximum: 0.2
        description: "gap between packed charts, as a share of the atlas side (0.005: 5 texels at 1024)"
    fields:
      - name: uv
        dims: 2
        description: "texture coordinates in [0,1]^2 (aspect ratio kept)"
      - name: angle_distortion
        dims: 1
        description: "sigma1/sigma2 of the triangles' Jacobians, area-weighted per vertex (1 = conformal)"
      - name: area_distortion
        dims: 1
        description: "log of the normalized uv/3D area ratio, area-weighted per vertex (0 = kept)"
      - name: source_vertex
        dims: 1
        description: "input vertex of each output vertex (vertices on a seam are duplicated)"
      - name: chart
        dims: 1
        description: "the chart of each vertex, 0, 1, ... (one per part, more where a chart was split)"
  - name: remesh
    summary: "remeshing: importance-map (Alliez et al. 2002: LSCM, importance map, sampling, Lloyd, Delaunay, lift), isotropic and curvature-adaptive edge remeshing (Botsch and Kobbelt 2004) keeping sharp edges"
    params:
      - name: method
        type: string
        default: "importance"
        enum: [importance, isotropic, adaptive]
        description: "importance: importance-map sampling of a parameterization (Alliez et al. 2002), the vertex count to a few percent; isotropic: edge splits, collapses, flips and tangential relaxation to one edge length (Botsch and Kobbelt 2004), sharp edges and boundaries kept; adaptive: the same with the edge length following the curvature (a chordal error tolerance, as the PMP library)"
      - name: target_vertices
        type: integer
        default: 5000
        minimum: 100
        maximum: 5000000
        description: "vertices of the result (importance: within a few percent; isotropic: through the edge length that gives it, unless target_edge_length is set)"
      - name: target_edge_length
        type: number
        default: 0
        minimum: 0
        maximum: 1000000000000000
        description: "isotropic, adaptive: the edge length L in model units; 0 = the length of an equilateral mesh of target_vertices over the surface's area"
      - name: iterations
        type: integer
        default: 10
        minimum: 1
        maximum: 100
        description: "isotropic, adaptive: rounds of split, collapse, flip, relax and project"
      - name: feature_angle
        type: number
        default: 60
        minimum: 0
        maximum: 180
        description: "isotropic, adaptive: edges whose faces meet at a dihedral angle over this (degrees) are sharp and kept, with the boundary (not beside a sliver, whose normal is noise); 180 = none"
      - name: tolerance
        type: number
        default: 0
        minimum: 0
        maximum: 1000000000000000
        description: "adaptive: the chordal error e an edge may have, L = sqrt(6 e / k - 3 e^2) at curvature k (model units); 0 = L / 50"
      - name: min_edge_length
        type: number
        default: 0
        minimum: 0
        maximum: 1000000000000000
        description: "adaptive: the shortest target edge length; 0 = L / 5"
      - name: max_edge_length
        type: number
        default: 0
        minimum: 0
        maximum: 1000000000000000
        description: "adaptive: the longest target edge length (where the surface is flat); 0 = L"
      - name: curvature_weight
        type: number
        default: 0
        minimum: 0
        maximum: 100
        description: "density on the surface proportional to 1 + w * min(c / c_mean, curvature_clamp); 0 = uniform sampling of the surface"
      - name: curvature
        type: string
        default: "total"
        enum: [total, mean]
        description: "the curvature magnitude c: total = |k_min| + |k_max|, mean = |H| (cotan operators)"
      - name: curvature_clamp
        type: number
        default: 10
        minimum: 1
        maximum: 1000
        description: "cap of c / c_mean, so that a few sharp vertices do not take the whole budget"
      - name: filter_radius
        type: number
        default: 2
        minimum: 0
        maximum: 64
        description: "Gaussian smoothing of the curvature term of the importance map: sigma in map pixels"
      - name: resolution
        type: integer
        default: 512
        minimum: 64
        maximum: 4096
        description: "importance map pixels per side of the uv square"
      - name: lloyd_iterations
        type: integer
        default: 12
        minimum: 0
        maximum: 200
        description: "density-weighted Lloyd relaxation steps of the samples in the uv plane"
      - name: flips
        type: boolean
        default: true
        description: "final pass: 3D edge flips that raise the smaller minimum angle of two nearly coplanar triangles (where the conformal map is locally far from conformal)"
      - name: relax_iterations
        type: integer
        default: 3
        minimum: 0
        maximum: 50
        description: "final pass: tangential relaxation steps in 3D (each vertex towards its density-weighted centroid, kept on the input through the uv map, only where the smallest angle improves)"
      - name: measure_distance
        type: boolean
        default: true
        description: "compute the Hausdorff distance stats (sampled, both ways)"
    fields:
      - name: importance
        dims: 1
        description: "requested relative vertex density on the surface (area-weighted mean 1)"
        methods: ["importance"]
      - name: uv
        dims: 2
        description: "position in the parameterization the samples were placed in"
        methods: ["importance"]
      - name: feature
        dims: 1
        description: "1 on vertices of the boundary and of sharp edges"
        methods: ["isotropic", "adaptive"]
  - name: simplify
    summary: "quadric error simplification (Garland and Heckbert 1997): edge collapses to target_faces or target_ratio, keeping boundaries, topology and orientation; fields carried"
    params:
      - name: target_faces
        type: integer
        default: 0
        minimum: 0
        maximum: 1000000000
        description: "faces of the result; 0: target_ratio of the input's faces"
      - name: target_ratio
        type: number
        default: 0.1
        minimum: 0
        maximum: 1
        description: "share of the input's faces to keep, when target_faces is 0"
      - name: max_error
        type: number
        default: 0
        minimum: 0
        maximum: 1
        description: "stop before a collapse whose error (RMS distance to the planes it replaces) exceeds this share of the bounding-box diagonal; 0 = no limit"
      - name: preserve_boundary
        type: boolean
        default: true
        description: "boundary vertices move only along boundary edges; interior vertices collapse into them"
      - name: preserve_topology
        type: boolean
        default: true
        description: "refuse collapses that would change the topology (the link condition) or double a face"
      - name: attribute_weight
        type: number
        default: 0
        minimum: 0
        maximum: 100
        description: "weight of the per-vertex fields in the quadrics (Hoppe 1999): a field's whole range counts as this share of the bbox diagonal; 0 = geometry only, the fields interpolated"
      - name: measure_distance
        type: boolean
        default: true
        description: "compute the Hausdorff distance stats (sampled, both ways)"
    fields: []
  - name: geodesic
    summary: "geodesic distance from source vertices or points by the heat method (Crane, Weischedel and Wardetzky 2013) on the robust Laplacian; factors reused per stored mesh"
    params:
      - name: sources
        type: array
        default: []
        items: {type: number, minimum: 0, maximum: 2147483647}
        description: "source vertices (0-based indices), e.g. 0,512"
      - name: source_points
        type: array
        default: []
        items: {type: number, minimum: -1.0e+300, maximum: 1.0e+300}
        description: "source points x,y,z,... (JSON: [[x, y, z], ...]), each snapped to the nearest vertex on a face"
      - name: time_factor
        type: number
        default: 1
        minimum: 0.001
        maximum: 10000
        description: "heat time t = time_factor h^2, h the mean edge length (larger: smoother, less accurate)"
      - name: boundary
        type: string
        default: "neumann"
        enum: [neumann, dirichlet, average]
        description: "boundary condition of the heat flow: neumann, dirichlet, or their average"
      - name: laplacian
        type: string
        default: "robust"
        enum: [robust, cotan]
        description: "operators on the robust Laplacian's intrinsic Delaunay triangulation, or on the mesh's faces"
    example: {"source_points": [0, 0, 0]}
    fields:
      - name: distance
        dims: 1
        description: "geodesic distance to the nearest source (0 at sources, -1 where none is reachable)"
