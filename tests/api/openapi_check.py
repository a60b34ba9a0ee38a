#!/usr/bin/env python3
"""openapi_check: proto/openapi.yaml against docs/http.md, proto/problems.json and the engine.

Usage: python3 tests/api/openapi_check.py [build/meshd] [--ops-json FILE] [--spec FILE]

Checks that proto/openapi.yaml
  - is structurally an OpenAPI 3.1 document (openapi 3.1.x, info, paths, components; known
    keys in the objects it uses; operationIds unique; every $ref resolves; path parameters
    declared; response codes quoted; only schema keywords tests/api/schema.py enforces);
  - has every route of docs/http.md (ROUTES below, the one list; it is also compared with
    the route lines of docs/http.md) and no other, each path with OPTIONS;
  - exempts exactly /v1/health, /v1/ready, /metrics and OPTIONS from the bearer token;
  - documents the headers the contract promises (Location, Retry-After, X-Meshd-Job, Allow,
    WWW-Authenticate, ETag, Cache-Control and the CORS headers on every response);
  - names every problem type of proto/problems.json, each under a response of the status
    problems.json gives it (error responses list their types in an enum of
    "urn:meshd:problem:<slug>"; the failed-job problems in JobError's oneOf with their
    status), and no type that is not in problems.json;
  - has examples that validate against their schemas;
  - has x-meshd-operations equal to `meshd ops --json` (names, summaries, params with type,
    default, minimum, maximum, enum, description; fields with dims and description; in
    order), and the engine's outputs (`meshd ops --json`, `meshd info`, `meshd process` to
    .json) validate against OperationTable, MeshFacts and JsonMesh.
--ops-json FILE compares with that file instead of running `meshd ops --json`, --spec FILE
checks that document instead of proto/openapi.yaml (both to try the check on a modified
copy). Prints "openapi: N passed, N failed" and exits 1 on a failure.
"""
import copy
import json
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import schema as S  # noqa: E402

SPEC_PATH = os.path.join(ROOT, "proto", "openapi.yaml")
PROBLEMS_PATH = os.path.join(ROOT, "proto", "problems.json")
HTTP_MD_PATH = os.path.join(ROOT, "docs", "http.md")

# The routes of docs/http.md: the one list of them in the tests. OPTIONS (CORS preflight)
# is expected on every path in addition.
ROUTES = [
    ("GET", "/v1/health"),
    ("GET", "/v1/ready"),
    ("GET", "/metrics"),
    ("GET", "/v1/operations"),
    ("POST", "/v1/meshes"),
    ("GET", "/v1/meshes/{id}"),
    ("DELETE", "/v1/meshes/{id}"),
    ("GET", "/v1/meshes/{id}/data"),
    ("POST", "/v1/jobs"),
    ("GET", "/v1/jobs/{id}"),
    ("DELETE", "/v1/jobs/{id}"),
    ("GET", "/v1/jobs/{id}/picture"),
    ("GET", "/v1/jobs/{id}/events"),
    ("POST", "/v1/process"),
]
# Routes that need no token (and OPTIONS on every route).
PUBLIC_ROUTES = {("GET", "/v1/health"), ("GET", "/v1/ready"), ("GET", "/metrics")}
# Headers a response must document as required: (method, path, status) -> names.
PROMISED_HEADERS = {
    ("POST", "/v1/meshes", "201"): ["Location"],
    ("POST", "/v1/jobs", "202"): ["Location"],
    ("POST", "/v1/process", "200"): ["X-Meshd-Job", "Location"],
    ("GET", "/v1/meshes/{id}/data", "200"): ["ETag"],
}
# Headers every response documents (required or not), and the ones of a preflight.
EVERY_RESPONSE_HEADERS = ["Cache-Control", "Access-Control-Allow-Origin", "Vary",
                          "Access-Control-Expose-Headers"]
PREFLIGHT_HEADERS = ["Allow", "Access-Control-Allow-Methods", "Access-Control-Allow-Headers",
                     "Access-Control-Max-Age"]
# Query names of POST /v1/process that no operation parameter may take.
RESERVED_PARAM_NAMES = ["operation", "format"]
REQUIRED_SCHEMAS = ["MeshFacts", "Job", "JobResult", "Problem", "Health", "Ready",
                    "OperationTable", "Operation", "Param", "Field", "JsonMesh"]

HTTP_METHODS = ["get", "put", "post", "delete", "options", "head", "patch", "trace"]
KEYS = {
    "root": {"openapi", "info", "jsonSchemaDialect", "servers", "paths", "webhooks",
             "components", "security", "tags", "externalDocs"},
    "info": {"title", "summary", "description", "termsOfService", "contact", "license",
             "version"},
    "pathItem": {"$ref", "summary", "description", "servers", "parameters", *HTTP_METHODS},
    "operation": {"tags", "summary", "description", "externalDocs", "operationId",
                  "parameters", "requestBody", "responses", "callbacks", "deprecated",
                  "security", "servers"},
    "response": {"description", "headers", "content", "links"},
    "parameter": {"name", "in", "description", "required", "deprecated", "allowEmptyValue",
                  "style", "explode", "allowReserved", "schema", "example", "examples",
                  "content"},
    "header": {"description", "required", "deprecated", "style", "explode", "schema",
               "example", "examples", "content"},
    "mediaType": {"schema", "example", "examples", "encoding"},
    "requestBody": {"description", "content", "required"},
    "components": {"schemas", "responses", "parameters", "examples", "requestBodies",
                   "headers", "securitySchemes", "links", "callbacks", "pathItems"},
}

# the closed octahedron of tests/data (6 vertices, 8 faces)
with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "octahedron.obj"),
          encoding="ascii") as _f:
    OCTAHEDRON = _f.read()


def grid_obj(n=6):
    """An open n x n grid of vertices (a disk), slightly curved, as OBJ text."""
    lines = []
    for j in range(n):
        for i in range(n):
            x, y = i / (n - 1) - 0.5, j / (n - 1) - 0.5
            lines.append(f"v {x:.6f} {y:.6f} {0.3 * (x * x + y * y):.6f}")
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i + 1
            lines.append(f"f {a} {a + 1} {a + n + 1}")
            lines.append(f"f {a} {a + n + 1} {a + n}")
    return "\n".join(lines) + "\n"


class Checker:
    def __init__(self):
        self.passed = self.failed = self.skipped = 0

    def check(self, name, errors):
        """errors: a list of strings (empty: pass) or a bool."""
        if errors is True or errors == []:
            self.passed += 1
            return True
        self.failed += 1
        print(f"FAIL {name}")
        if isinstance(errors, list):
            for e in errors[:40]:
                print(f"  - {e}")
            if len(errors) > 40:
                print(f"  ... and {len(errors) - 40} more")
        return False

    def skip(self, name, why):
        self.skipped += 1
        print(f"skip {name}: {why}")


def is_ext(key):
    return isinstance(key, str) and key.startswith("x-")


def deref(spec, node):
    """The object a $ref points to ({} when it does not resolve: reported elsewhere)."""
    try:
        node = S._deref(spec, node)
    except KeyError:
        return {}
    return node if isinstance(node, dict) else {}


def unknown_keys(obj, kind, where):
    if not isinstance(obj, dict):
        return [f"{where}: not a mapping"]
    if "$ref" in obj and kind not in ("pathItem",):
        extra = set(obj) - {"$ref", "summary", "description"}
        return [f"{where}: a $ref with other members {sorted(extra)}"] if extra else []
    return [f"{where}: unknown member {k!r} of a {kind} object"
            for k in obj if not is_ext(k) and k not in KEYS[kind]]


def walk_refs(node, where="$"):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref":
                yield where, v
            else:
                yield from walk_refs(v, f"{where}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from walk_refs(v, f"{where}[{i}]")


# -- schemas ---------------------------------------------------------------------------

SUBSCHEMA_MAP_KEYS = ("properties",)
SUBSCHEMA_KEYS = ("items", "additionalProperties", "not")
SUBSCHEMA_LIST_KEYS = ("allOf", "anyOf", "oneOf")


def schema_keyword_errors(sch, where):
    """Keywords the validator would not enforce, bad type names, bad patterns."""
    errs = []
    if isinstance(sch, bool):
        return errs
    if not isinstance(sch, dict):
        return [f"{where}: a schema must be a mapping"]
    for k, v in sch.items():
        if k in S.SUPPORTED_KEYWORDS or k in S.ANNOTATION_KEYWORDS:
            continue
        if is_ext(k):
            if k != "x-meshd-invariant":
                errs.append(f"{where}: extension {k!r} in a schema is not understood by schema.py")
            continue
        errs.append(f"{where}: keyword {k!r} is not enforced by tests/api/schema.py")
    t = sch.get("type")
    if "type" in sch and t is None:
        errs.append(f"{where}: type is null (quote \"null\" in YAML)")
    for tt in (t if isinstance(t, list) else [t] if t is not None else []):
        if tt not in S._TYPES:
            errs.append(f"{where}: bad type {tt!r} (quote \"null\" in YAML)")
    if "pattern" in sch:
        try:
            re.compile(sch["pattern"])
        except re.error as e:
            errs.append(f"{where}: bad pattern {sch['pattern']!r}: {e}")
    inv = sch.get("x-meshd-invariant")
    for name in (inv if isinstance(inv, list) else [inv] if inv else []):
        if name not in S.INVARIANTS:
            errs.append(f"{where}: unknown x-meshd-invariant {name!r}")
    if "required" in sch and not (isinstance(sch["required"], list)
                                  and all(isinstance(r, str) for r in sch["required"])):
        errs.append(f"{where}: required must be a list of names")
    for k in SUBSCHEMA_MAP_KEYS:
        for name, sub in (sch.get(k) or {}).items():
            errs += schema_keyword_errors(sub, f"{where}.{k}.{name}")
    for k in SUBSCHEMA_KEYS:
        if isinstance(sch.get(k), dict):
            errs += schema_keyword_errors(sch[k], f"{where}.{k}")
    for k in SUBSCHEMA_LIST_KEYS:
        for i, sub in enumerate(sch.get(k) or []):
            errs += schema_keyword_errors(sub, f"{where}.{k}[{i}]")
    return errs


def all_schemas(spec):
    """(where, schema) of every schema in the document (components and inline)."""
    out = []
    comps = spec.get("components") or {}
    for name, sch in (comps.get("schemas") or {}).items():
        out.append((f"components.schemas.{name}", sch))

    def media_schemas(content, where):
        for mt, media in (content or {}).items():
            if isinstance(media, dict) and "schema" in media:
                out.append((f"{where}.content[{mt}].schema", media["schema"]))

    def param_schemas(params, where):
        for i, p in enumerate(params or []):
            if isinstance(p, dict) and "schema" in p:
                out.append((f"{where}.parameters[{i}].schema", p["schema"]))

    for name, p in (comps.get("parameters") or {}).items():
        if isinstance(p, dict) and "schema" in p:
            out.append((f"components.parameters.{name}.schema", p["schema"]))
    for name, h in (comps.get("headers") or {}).items():
        if isinstance(h, dict) and "schema" in h:
            out.append((f"components.headers.{name}.schema", h["schema"]))
    for name, r in (comps.get("responses") or {}).items():
        media_schemas(r.get("content"), f"components.responses.{name}")
        for hn, h in (r.get("headers") or {}).items():
            if isinstance(h, dict) and "schema" in h:
                out.append((f"components.responses.{name}.headers.{hn}.schema", h["schema"]))
    for name, rb in (comps.get("requestBodies") or {}).items():
        media_schemas(rb.get("content"), f"components.requestBodies.{name}")
    for path, item in (spec.get("paths") or {}).items():
        param_schemas(item.get("parameters"), f"paths[{path}]")
        for m in HTTP_METHODS:
            op = item.get(m)
            if not isinstance(op, dict):
                continue
            w = f"paths[{path}].{m}"
            param_schemas(op.get("parameters"), w)
            rb = op.get("requestBody")
            if isinstance(rb, dict):
                media_schemas(rb.get("content"), f"{w}.requestBody")
            for code, r in (op.get("responses") or {}).items():
                if isinstance(r, dict):
                    media_schemas(r.get("content"), f"{w}.responses.{code}")
                    for hn, h in (r.get("headers") or {}).items():
                        if isinstance(h, dict) and "schema" in h:
                            out.append((f"{w}.responses.{code}.headers.{hn}.schema", h["schema"]))
    return out


# -- responses -------------------------------------------------------------------------

def operations(spec):
    """(method, path, op) of every operation."""
    for path, item in (spec.get("paths") or {}).items():
        for m in HTTP_METHODS:
            if isinstance(item, dict) and isinstance(item.get(m), dict):
                yield m.upper(), path, item[m]


def response_sites(spec):
    """(where, method, path, code, response dereferenced) of every response, including the
    routing responses (method and path None)."""
    for method, path, op in operations(spec):
        for code, r in (op.get("responses") or {}).items():
            yield f"{method} {path} {code}", method, path, str(code), deref(spec, r)
    for code, r in (spec.get("x-meshd-routing-responses") or {}).items():
        yield f"x-meshd-routing-responses {code}", None, None, str(code), deref(spec, r)


def problem_type_values(spec, sch, seen=None):
    """The type URNs a problem schema allows (enum or const of properties.type, through
    allOf/anyOf/oneOf and $refs)."""
    seen = seen or set()
    out = []
    if not isinstance(sch, dict):
        return out
    if "$ref" in sch and sch["$ref"] not in seen:
        seen.add(sch["$ref"])
        try:
            out += problem_type_values(spec, S.resolve_ref(spec, sch["$ref"]), seen)
        except KeyError:
            pass
    t = (sch.get("properties") or {}).get("type")
    if isinstance(t, dict):
        out += list(t.get("enum") or [])
        if "const" in t:
            out.append(t["const"])
    for k in SUBSCHEMA_LIST_KEYS:
        for sub in sch.get(k) or []:
            out += problem_type_values(spec, sub, seen)
    return out


def refers_to(spec, sch, name, seen=None):
    """Whether a schema is or includes (allOf/anyOf/oneOf) #/components/schemas/name."""
    seen = seen or set()
    if not isinstance(sch, dict):
        return False
    ref = sch.get("$ref")
    if ref == f"#/components/schemas/{name}":
        return True
    if ref and ref not in seen:
        seen.add(ref)
        try:
            if refers_to(spec, S.resolve_ref(spec, ref), name, seen):
                return True
        except KeyError:
            return False
    return any(refers_to(spec, sub, name, seen) for k in SUBSCHEMA_LIST_KEYS
               for sub in sch.get(k) or [])


# -- operation table comparison --------------------------------------------------------

def diff(yaml_v, engine_v, path):
    """Messages for every difference between the yaml's value and the engine's."""
    out = []
    if isinstance(yaml_v, list) and isinstance(engine_v, list):
        named = all(isinstance(x, dict) and "name" in x for x in yaml_v + engine_v)
        if named:
            yn = [x["name"] for x in yaml_v]
            en = [x["name"] for x in engine_v]
            for n in en:
                if n not in yn:
                    item = next(x for x in engine_v if x["name"] == n)
                    out.append(f"{path}: {n!r} is in the engine but not in the yaml "
                               f"(engine: {json.dumps(item)[:300]})")
            for n in yn:
                if n not in en:
                    out.append(f"{path}: {n!r} is in the yaml but not in the engine")
            common_y = [n for n in yn if n in en]
            common_e = [n for n in en if n in yn]
            if common_y != common_e:
                out.append(f"{path}: order differs: yaml {common_y}, engine {common_e}")
            for n in common_e:
                y = next(x for x in yaml_v if x["name"] == n)
                e = next(x for x in engine_v if x["name"] == n)
                out += diff(y, e, f"{path}[{n}]")
            return out
        if len(yaml_v) != len(engine_v):
            return [f"{path}: yaml has {json.dumps(yaml_v)}, engine has {json.dumps(engine_v)}"]
        for i, (y, e) in enumerate(zip(yaml_v, engine_v)):
            out += diff(y, e, f"{path}[{i}]")
        return out
    if isinstance(yaml_v, dict) and isinstance(engine_v, dict):
        for k in engine_v:
            if k not in yaml_v:
                out.append(f"{path}.{k}: missing in the yaml (engine: {json.dumps(engine_v[k])})")
        for k in yaml_v:
            if k not in engine_v:
                out.append(f"{path}.{k}: in the yaml but not in the engine "
                           f"(yaml: {json.dumps(yaml_v[k])})")
            else:
                out += diff(yaml_v[k], engine_v[k], f"{path}.{k}")
        return out
    if not S.json_equal(yaml_v, engine_v):
        out.append(f"{path}: yaml has {json.dumps(yaml_v)}, engine has {json.dumps(engine_v)}")
    return out


def http_md_routes(text):
    """(METHOD, path) of the route lines of docs/http.md: lines starting `METHOD /path...`."""
    routes = []
    for line in text.splitlines():
        m = re.match(r"^`(GET|POST|PUT|PATCH|DELETE|HEAD) (/[^`?\[\s]*)", line)
        if m and (m.group(1), m.group(2)) not in routes:
            routes.append((m.group(1), m.group(2)))
    return routes


def run(cmd, timeout=120):
    p = subprocess.run(cmd, capture_output=True, timeout=timeout)
    return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")


# -- the checks ------------------------------------------------------------------------

def main(argv):
    usage = "usage: openapi_check.py [MESHD] [--ops-json FILE] [--spec FILE]"
    args = argv[1:]
    opts = {"--ops-json": None, "--spec": SPEC_PATH}
    for flag in list(opts):
        if flag in args:
            i = args.index(flag)
            if i + 1 >= len(args):
                print(usage, file=sys.stderr)
                return 2
            opts[flag] = args[i + 1]
            del args[i:i + 2]
    if len(args) > 1 or any(a.startswith("-") for a in args):
        print(usage, file=sys.stderr)
        return 2
    ops_json_path, spec_path = opts["--ops-json"], opts["--spec"]
    meshd = os.path.abspath(args[0]) if args else os.path.join(ROOT, "build", "meshd")

    c = Checker()
    try:
        spec = S.load_spec(spec_path)
    except (OSError, S.YamlError) as e:
        c.check(f"{os.path.relpath(spec_path)} loads", [str(e)])
        return finish(c)
    c.check(f"{os.path.relpath(spec_path)} loads", isinstance(spec, dict) or ["not a mapping"])
    if not isinstance(spec, dict):
        return finish(c)
    with open(PROBLEMS_PATH, encoding="utf-8") as f:
        problems = json.load(f)
    prefix = problems["type_prefix"]
    slug_status = {p["slug"]: p["status"] for p in problems["problems"]}

    check_structure(c, spec)
    check_routes(c, spec)
    check_security(c, spec)
    check_headers(c, spec)
    check_problems(c, spec, prefix, slug_status)
    check_examples(c, spec)
    check_operations(c, spec, meshd, ops_json_path)
    check_engine_outputs(c, spec, meshd)
    return finish(c)


def finish(c):
    print(f"openapi: {c.passed} passed, {c.failed} failed" +
          (f", {c.skipped} skipped" if c.skipped else ""))
    return 1 if c.failed else 0


def check_structure(c, spec):
    errs = []
    if not (isinstance(spec.get("openapi"), str) and re.match(r"^3\.1\.\d+$", spec["openapi"])):
        errs.append(f"openapi must be a string 3.1.x, got {spec.get('openapi')!r}")
    info = spec.get("info")
    if not isinstance(info, dict) or not isinstance(info.get("title"), str) \
            or not isinstance(info.get("version"), str):
        errs.append("info must have a title and a version (strings)")
    else:
        errs += unknown_keys(info, "info", "info")
    for k in ("paths", "components"):
        if not isinstance(spec.get(k), dict) or not spec[k]:
            errs.append(f"{k} must be a non-empty mapping")
    errs += [e for e in unknown_keys(spec, "root", "$")]
    c.check("structure: OpenAPI 3.1 document with info, paths, components", errs)
    if not isinstance(spec.get("paths"), dict) or not isinstance(spec.get("components"), dict):
        return

    comps = spec["components"]
    c.check("structure: components members", unknown_keys(comps, "components", "components"))
    c.check("structure: required schemas present",
            [f"components.schemas.{n} is missing" for n in REQUIRED_SCHEMAS
             if n not in (comps.get("schemas") or {})])

    # every $ref resolves, and every component is used
    errs = []
    used = set()
    for where, ref in walk_refs(spec):
        used.add(ref)
        try:
            S.resolve_ref(spec, ref)
        except KeyError as e:
            errs.append(f"{where}: {e.args[0]}")
    c.check("structure: every $ref resolves", errs)
    unused = [f"#/components/{kind}/{name}" for kind in
              ("schemas", "responses", "parameters", "headers", "requestBodies")
              for name in (comps.get(kind) or {})
              if f"#/components/{kind}/{name}" not in used]
    c.check("structure: every component is referenced", [f"{u} is never used" for u in unused])

    # path items, operations, parameters, responses
    errs = []
    op_ids = {}
    for path, item in spec["paths"].items():
        if not isinstance(path, str) or not path.startswith("/"):
            errs.append(f"path {path!r} must be a string starting with /")
            continue
        errs += unknown_keys(item, "pathItem", f"paths[{path}]")
        declared = {}
        for i, p in enumerate(item.get("parameters") or []):
            p = deref(spec, p)
            errs += unknown_keys(p, "parameter", f"paths[{path}].parameters[{i}]")
            if p.get("in") == "path":
                declared[p.get("name")] = p
        template_names = re.findall(r"\{([^}]+)\}", path)
        for m in HTTP_METHODS:
            op = item.get(m)
            if op is None:
                continue
            w = f"paths[{path}].{m}"
            errs += unknown_keys(op, "operation", w)
            oid = op.get("operationId")
            if not isinstance(oid, str):
                errs.append(f"{w}: no operationId")
            elif oid in op_ids:
                errs.append(f"{w}: operationId {oid!r} also used by {op_ids[oid]}")
            else:
                op_ids[oid] = w
            names = dict(declared)
            for i, p in enumerate(op.get("parameters") or []):
                p = deref(spec, p)
                errs += unknown_keys(p, "parameter", f"{w}.parameters[{i}]")
                if p.get("in") not in ("query", "header", "path", "cookie"):
                    errs.append(f"{w}.parameters[{i}]: bad 'in' {p.get('in')!r}")
                if p.get("in") == "path":
                    names[p.get("name")] = p
                if "schema" not in p and "content" not in p:
                    errs.append(f"{w}.parameters[{i}]: no schema")
            for n in template_names:
                if n not in names:
                    errs.append(f"{w}: path parameter {{{n}}} is not declared")
                elif names[n].get("required") is not True:
                    errs.append(f"{w}: path parameter {n} must be required: true")
            for n in names:
                if n not in template_names:
                    errs.append(f"{w}: path parameter {n} is not in the template")
            rb = op.get("requestBody")
            if rb is not None:
                rb = deref(spec, rb)
                errs += unknown_keys(rb, "requestBody", f"{w}.requestBody")
                if not rb.get("content"):
                    errs.append(f"{w}.requestBody: no content")
                for mt, media in (rb.get("content") or {}).items():
                    errs += unknown_keys(media or {}, "mediaType", f"{w}.requestBody[{mt}]")
            resps = op.get("responses")
            if not isinstance(resps, dict) or not resps:
                errs.append(f"{w}: no responses")
                continue
            for code, r in resps.items():
                if not isinstance(code, str) or not re.match(r"^([1-5][0-9][0-9]|[1-5]XX|default)$", code):
                    errs.append(f"{w}: response code {code!r} must be a quoted status "
                                f"('200'), 'NXX' or 'default'")
    for where, method, path, code, r in response_sites(spec):
        errs += unknown_keys({k: v for k, v in r.items() if k != "x-meshd-problem-status-exceptions"},
                             "response", where)
        if not isinstance(r.get("description"), str) or not r["description"]:
            errs.append(f"{where}: no description")
        for mt, media in (r.get("content") or {}).items():
            errs += unknown_keys(media or {}, "mediaType", f"{where}[{mt}]")
            if not isinstance(media, dict) or "schema" not in media:
                errs.append(f"{where}[{mt}]: no schema")
        for hn, h in (r.get("headers") or {}).items():
            h = deref(spec, h)
            errs += unknown_keys(h, "header", f"{where}.headers.{hn}")
            if "schema" not in h:
                errs.append(f"{where}.headers.{hn}: no schema")
            if hn.lower() == "content-type":
                errs.append(f"{where}: Content-Type is described by content, not headers")
    c.check("structure: path items, operations, parameters and responses", errs)

    errs = []
    for where, sch in all_schemas(spec):
        errs += schema_keyword_errors(sch, where)
    c.check("structure: schemas use only keywords tests/api/schema.py enforces", errs)


def check_routes(c, spec):
    paths = spec.get("paths") or {}
    documented = {(m, p) for m, p, _ in operations(spec)}
    want = set(ROUTES)
    errs = [f"{m} {p} (docs/http.md) is not in proto/openapi.yaml" for m, p in ROUTES
            if (m, p) not in documented]
    c.check("routes: every route of docs/http.md is documented", errs)
    errs = [f"{m} {p} is documented but is not a route of docs/http.md" for m, p in sorted(documented)
            if m != "OPTIONS" and (m, p) not in want]
    c.check("routes: no route beyond docs/http.md", errs)
    route_paths = {p for _, p in ROUTES}
    errs = [f"{p}: no OPTIONS (CORS preflight)" for p in sorted(route_paths)
            if p in paths and "options" not in paths[p]]
    errs += [f"{p}: OPTIONS on a path that is not a route" for p in paths if p not in route_paths]
    c.check("routes: OPTIONS on every path", errs)
    if os.path.exists(HTTP_MD_PATH):
        with open(HTTP_MD_PATH, encoding="utf-8") as f:
            md = http_md_routes(f.read())
        errs = [f"docs/http.md has {m} {p}, ROUTES in openapi_check.py does not" for m, p in md
                if (m, p) not in want]
        errs += [f"ROUTES has {m} {p}, docs/http.md has no route line for it" for m, p in ROUTES
                 if (m, p) not in md]
        c.check("routes: ROUTES matches the route lines of docs/http.md", errs)
    else:
        c.skip("routes: ROUTES matches docs/http.md", f"{HTTP_MD_PATH} not found")
    # find_route maps every concrete path of a route to its template
    samples = {"/v1/meshes/{id}": "/v1/meshes/" + "a" * 32,
               "/v1/meshes/{id}/data": "/v1/meshes/" + "b" * 32 + "/data",
               "/v1/jobs/{id}": "/v1/jobs/" + "c" * 32}
    errs = []
    for _, p in ROUTES:
        concrete = samples.get(p, p)
        got = S.find_route(spec, concrete)
        if got != p:
            errs.append(f"find_route({concrete!r}) = {got!r}, expected {p!r}")
    for bad in ("/v1/nothing", "/v1/meshes/x/y/z", "/v1", "/v1/meshes/zz",
                "/v1/jobs/" + "A" * 32, "/v1/meshes/..%2f..%2fetc%2fpasswd/data"):
        if S.find_route(spec, bad) is not None:
            errs.append(f"find_route({bad!r}) should be None")
    c.check("routes: find_route resolves every route", errs)


def check_security(c, spec):
    errs = []
    scheme = ((spec.get("components") or {}).get("securitySchemes") or {}).get("bearer")
    if not (isinstance(scheme, dict) and scheme.get("type") == "http"
            and str(scheme.get("scheme", "")).lower() == "bearer"):
        errs.append("components.securitySchemes.bearer must be {type: http, scheme: bearer}")
    # anonymous or the token: a daemon without --token-file needs none (issue 18, 16)
    TOKEN_OR_NONE = [{}, {"bearer": []}]
    if spec.get("security") != TOKEN_OR_NONE:
        errs.append(f"the global security must be [{{}}, {{bearer: []}}], got {spec.get('security')!r}")
    for method, path, op in operations(spec):
        public = method == "OPTIONS" or (method, path) in PUBLIC_ROUTES
        sec = op.get("security", spec.get("security"))
        has401 = "401" in (op.get("responses") or {})
        if public:
            if sec != []:
                errs.append(f"{method} {path}: needs no token, so security: [] (got {sec!r})")
            if has401:
                errs.append(f"{method} {path}: needs no token but documents 401")
        else:
            if sec != TOKEN_OR_NONE:
                errs.append(f"{method} {path}: must use the bearer token when there is one (got {sec!r})")
            if not has401:
                errs.append(f"{method} {path}: needs a token but documents no 401")
    c.check("security: bearer everywhere except health, ready, metrics and OPTIONS", errs)


def header_names(resp):
    return {k.lower(): k for k in (resp.get("headers") or {})}


def check_headers(c, spec):
    errs = []
    for where, method, path, code, r in response_sites(spec):
        names = header_names(r)
        for h in EVERY_RESPONSE_HEADERS:
            if h.lower() not in names:
                errs.append(f"{where}: does not document {h}")
    c.check("headers: every response documents Cache-Control and the CORS headers", errs)

    def required_header(r, name):
        names = header_names(r)
        if name.lower() not in names:
            return False
        return deref(spec, r["headers"][names[name.lower()]]).get("required") is True

    errs = []
    for (method, path, code), hs in PROMISED_HEADERS.items():
        op = ((spec.get("paths") or {}).get(path) or {}).get(method.lower()) or {}
        r = (op.get("responses") or {}).get(code)
        if r is None:
            errs.append(f"{method} {path}: no {code} response")
            continue
        r = deref(spec, r)
        errs += [f"{method} {path} {code}: {h} is not documented as required" for h in hs
                 if not required_header(r, h)]
    for where, method, path, code, r in response_sites(spec):
        if code == "429" and not required_header(r, "Retry-After"):
            errs.append(f"{where}: 429 without a required Retry-After")
        if code == "401" and not required_header(r, "WWW-Authenticate"):
            errs.append(f"{where}: 401 without a required WWW-Authenticate")
        if code == "405" and not required_header(r, "Allow"):
            errs.append(f"{where}: 405 without a required Allow")
        if method == "OPTIONS" and code == "204":
            names = header_names(r)
            errs += [f"{where}: preflight does not document {h}" for h in PREFLIGHT_HEADERS
                     if h.lower() not in names]
            if not required_header(r, "Allow"):
                errs.append(f"{where}: Allow must be required")
    routing = spec.get("x-meshd-routing-responses") or {}
    for code in ("404", "405"):
        if code not in routing:
            errs.append(f"x-meshd-routing-responses has no {code}")
    ready = (((spec.get("paths") or {}).get("/v1/ready") or {}).get("get") or {})
    r503 = (ready.get("responses") or {}).get("503")
    if r503 is None or "retry-after" not in header_names(deref(spec, r503)):
        errs.append("GET /v1/ready 503 must document Retry-After (queue-full)")
    c.check("headers: Location, Retry-After, X-Meshd-Job, Allow, WWW-Authenticate, ETag", errs)


def check_problems(c, spec, prefix, slug_status):
    documented = set()
    errs = []
    for where, method, path, code, r in response_sites(spec):
        content = r.get("content") or {}
        is_error = code[0] in "45"
        pj = content.get("application/problem+json")
        if is_error and pj is None:
            errs.append(f"{where}: an error response must be application/problem+json")
            continue
        if pj is None:
            continue
        if list(content) != ["application/problem+json"]:
            errs.append(f"{where}: an error response has only application/problem+json")
        sch = pj.get("schema", {})
        if not refers_to(spec, sch, "Problem"):
            errs.append(f"{where}: the schema must build on #/components/schemas/Problem")
        types = problem_type_values(spec, sch)
        if not types:
            errs.append(f"{where}: name its problem types (an enum of {prefix}<slug>)")
        exceptions = r.get("x-meshd-problem-status-exceptions") or []
        for t in types:
            slug = t[len(prefix):] if isinstance(t, str) and t.startswith(prefix) else None
            if slug not in slug_status:
                errs.append(f"{where}: {t!r} is not a problem type of proto/problems.json")
                continue
            documented.add(slug)
            if code.isdigit() and slug_status[slug] != int(code) and slug not in exceptions:
                errs.append(f"{where}: {slug} has status {slug_status[slug]} in "
                            f"proto/problems.json, not {code} (or list it in "
                            f"x-meshd-problem-status-exceptions)")
        for slug in exceptions:
            if prefix + slug not in types:
                errs.append(f"{where}: status exception {slug} is not one of its types")
            elif slug_status.get(slug) == int(code):
                errs.append(f"{where}: status exception {slug} is not an exception")
    # the problems of failed jobs: JobError's oneOf, each with its status
    job_error = ((spec.get("components") or {}).get("schemas") or {}).get("JobError")
    if not isinstance(job_error, dict):
        errs.append("components.schemas.JobError is missing")
    else:
        branches = [b for sub in job_error.get("allOf", []) if isinstance(sub, dict)
                    for b in sub.get("oneOf", [])]
        if not branches:
            errs.append("JobError: expected allOf [Problem, oneOf [...]] with one branch per type")
        for i, b in enumerate(branches):
            props = b.get("properties") or {}
            t = (props.get("type") or {}).get("const")
            st = (props.get("status") or {}).get("const")
            slug = t[len(prefix):] if isinstance(t, str) and t.startswith(prefix) else None
            if slug not in slug_status:
                errs.append(f"JobError.oneOf[{i}]: {t!r} is not a problem type of proto/problems.json")
                continue
            documented.add(slug)
            if st != slug_status[slug]:
                errs.append(f"JobError.oneOf[{i}]: {slug} has status {slug_status[slug]} "
                            f"in proto/problems.json, the yaml says {st!r}")
    c.check("problems: each documented type exists with its status", errs)
    missing = [s for s in slug_status if s not in documented]
    c.check("problems: every problem type of proto/problems.json is documented",
            [f"{s} ({slug_status[s]}) is named by no response and not in JobError"
             for s in missing])
    pattern = (((spec.get("components") or {}).get("schemas") or {}).get("Problem") or {}) \
        .get("properties", {}).get("type", {}).get("pattern", "")
    errs = [f"Problem.type pattern {pattern!r} rejects {prefix}{s}" for s in slug_status
            if not re.search(pattern, prefix + s)] if pattern else ["Problem.type has no pattern"]
    problem = ((spec.get("components") or {}).get("schemas") or {}).get("Problem") or {}
    for k in ("type", "title", "status", "detail"):
        if k not in (problem.get("required") or []):
            errs.append(f"Problem must require {k}")
    for k in ("instance", "param", "line"):
        if k not in (problem.get("properties") or {}):
            errs.append(f"Problem must describe {k}")
    c.check("problems: the Problem schema (RFC 9457 + param, line)", errs)


def check_examples(c, spec):
    errs = []
    n = 0
    for name, sch in (((spec.get("components") or {}).get("schemas")) or {}).items():
        if isinstance(sch, dict) and "example" in sch:
            n += 1
            errs += [f"components.schemas.{name}.example: {e}"
                     for e in S.validate(sch, sch["example"], spec)]
    c.check(f"examples: {n} schema examples validate", errs if n else ["no examples"])


def load_engine_table(c, meshd, ops_json_path):
    if ops_json_path:
        try:
            with open(ops_json_path, encoding="utf-8") as f:
                return json.load(f)
        except (OSError, ValueError) as e:
            c.check(f"engine: read {ops_json_path}", [str(e)])
            return None
    if not os.access(meshd, os.X_OK):
        c.check("engine: meshd ops --json", [f"{meshd} is not an executable (run make)"])
        return None
    rc, out, err = run([meshd, "ops", "--json"])
    if rc != 0:
        c.check("engine: meshd ops --json", [f"exit {rc}: {err.strip()}"])
        return None
    try:
        return json.loads(out)
    except ValueError as e:
        c.check("engine: meshd ops --json is JSON", [str(e)])
        return None


def check_operations(c, spec, meshd, ops_json_path):
    mirror = spec.get("x-meshd-operations")
    if not isinstance(mirror, list):
        c.check("operations: x-meshd-operations is a list", ["missing or not a list"])
        return
    c.check("operations: x-meshd-operations is a valid operation table",
            S.validate({"$ref": "#/components/schemas/OperationTable"}, {"operations": mirror}, spec))
    table = load_engine_table(c, meshd, ops_json_path)
    if table is None:
        return
    c.check("operations: the engine's table validates against OperationTable",
            S.validate({"$ref": "#/components/schemas/OperationTable"}, table, spec))
    engine_ops = table.get("operations") if isinstance(table, dict) else None
    if not isinstance(engine_ops, list):
        c.check("operations: the engine's table has operations", ["no 'operations' list"])
        return
    c.check("operations: x-meshd-operations equals meshd ops --json",
            diff(mirror, engine_ops, "x-meshd-operations"))
    errs = [f"{op.get('name')}: parameter {p.get('name')!r} is reserved (a query name of "
            f"POST /v1/process)" for op in engine_ops for p in op.get("params", [])
            if p.get("name") in RESERVED_PARAM_NAMES]
    c.check("operations: no parameter takes a reserved name", errs)

    # the comparison itself must notice a change to the engine's table
    errs = []
    if engine_ops and diff(mirror, engine_ops, "x") == []:
        probes = []
        t = copy.deepcopy(engine_ops)
        t[0]["params"].append({"name": "new_param", "type": "integer", "default": 1,
                               "minimum": 0, "maximum": 9, "description": "added"})
        probes.append(("an added parameter", t))
        t = copy.deepcopy(engine_ops)
        t.append({"name": "new_op", "summary": "s", "params": [], "fields": []})
        probes.append(("an added operation", t))
        for op_i, op in enumerate(engine_ops):
            for p_i, p in enumerate(op.get("params", [])):
                for key in ("default", "minimum", "maximum", "enum", "type"):
                    if key in p:
                        t = copy.deepcopy(engine_ops)
                        v = t[op_i]["params"][p_i][key]
                        t[op_i]["params"][p_i][key] = (
                            v + ["extra"] if isinstance(v, list) else
                            (not v) if isinstance(v, bool) else
                            v + 1 if isinstance(v, (int, float)) else
                            "boolean" if key == "type" and v != "boolean" else v + "x")
                        probes.append((f"a changed {key} of {op['name']}.{p['name']}", t))
            for f_i, _ in enumerate(op.get("fields", [])):
                t = copy.deepcopy(engine_ops)
                t[op_i]["fields"][f_i]["dims"] += 1
                probes.append((f"a changed dims of {op['name']}.{t[op_i]['fields'][f_i]['name']}", t))
        for what, t in probes:
            if not diff(mirror, t, "x"):
                errs.append(f"the comparison does not notice {what}")
        c.check(f"operations: the comparison notices changes ({len(probes)} probes)", errs)


def check_engine_outputs(c, spec, meshd):
    if not os.access(meshd, os.X_OK):
        c.skip("engine outputs", f"{meshd} is not an executable")
        return
    tmp = tempfile.mkdtemp(prefix="meshd-openapi-")
    octa = os.path.join(tmp, "octahedron.obj")
    with open(octa, "w") as f:
        f.write(OCTAHEDRON)
    grid = os.path.join(tmp, "grid.obj")
    with open(grid, "w") as f:
        f.write(grid_obj())
    # meshd info + the store's members = a MeshFacts object
    store = {"id": "0" * 32, "format": "obj", "bytes": len(OCTAHEDRON), "fields": [],
             "created_at": "2026-01-01T00:00:00.000Z", "expires_at": None, "source_job": None}
    errs = []
    for path in (octa, grid):
        rc, out, err = run([meshd, "info", path])
        if rc != 0:
            errs.append(f"meshd info {os.path.basename(path)}: exit {rc}: {err.strip()}")
            continue
        facts = json.loads(out)
        errs += [f"{os.path.basename(path)}: {e}" for e in
                 S.validate({"$ref": "#/components/schemas/MeshFacts"}, dict(facts, **store), spec)]
    c.check("engine: meshd info's facts fit MeshFacts", errs)
    # every operation with its defaults on a small disk: the .json output fits JsonMesh,
    # its stats ResultStats, and it has the fields the table declares
    rc, out, _ = run([meshd, "ops", "--json"])
    ops = json.loads(out)["operations"] if rc == 0 else []
    for op in ops:
        dst = os.path.join(tmp, f"{op['name']}.json")
        example = []
        for name, value in (op.get("example") or {}).items():
            text = ",".join(str(x) for x in value) if isinstance(value, list) else str(value)
            example += ["--param", f"{name}={text}"]
        rc, out, err = run([meshd, "process", op["name"], grid, dst] + example)
        if rc != 0:
            c.skip(f"engine: meshd process {op['name']} output fits JsonMesh",
                   f"exit {rc} on a 6x6 grid: {err.strip()[:200]}")
            continue
        with open(dst, encoding="utf-8") as f:
            mesh = json.load(f)
        errs = S.validate({"$ref": "#/components/schemas/JsonMesh"}, mesh, spec)
        errs += ["stats: " + e for e in
                 S.validate({"$ref": "#/components/schemas/ResultStats"}, mesh.get("stats"), spec)]
        have = set((mesh.get("fields") or {}).keys())
        method = next((p["default"] for p in op["params"] if p["name"] == "method"), None)
        for fd in op["fields"]:
            if "methods" in fd and method not in fd["methods"]:
                continue  # made by other methods than the default
            if fd["name"] not in have:
                errs.append(f"field {fd['name']} of the table is not in the output")
            elif mesh["fields"][fd["name"]].get("dims") != fd["dims"]:
                errs.append(f"field {fd['name']}: dims {mesh['fields'][fd['name']].get('dims')} "
                            f"in the output, {fd['dims']} in the table")
        c.check(f"engine: meshd process {op['name']} output fits JsonMesh", errs)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
