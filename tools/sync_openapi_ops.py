#!/usr/bin/env python3
"""Rewrite the x-meshd-operations block at the end of proto/openapi.yaml from the engine's
operation table (`meshd ops --json`), the one source of truth for operations and their
parameters. tests/api/openapi_check.py fails when the two differ; this makes them agree.

usage: tools/sync_openapi_ops.py build/meshd
"""
import json
import subprocess
import sys

SPEC = "proto/openapi.yaml"
KEY = "x-meshd-operations:"


def scalar(v):
    """A YAML scalar that reads back as the same JSON value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        r = repr(v)
        if "e" in r and "." not in r.split("e")[0]:  # YAML 1.1 needs a dot: 1e-06 -> 1.0e-06
            m, e = r.split("e")
            r = m + ".0e" + e
        return r
    return json.dumps(v, ensure_ascii=False)


def block(table):
    out = [KEY]
    for op in table["operations"]:
        out.append(f"  - name: {op['name']}")
        out.append(f"    summary: {scalar(op['summary'])}")
        out.append("    params:")
        for p in op["params"]:
            out.append(f"      - name: {p['name']}")
            out.append(f"        type: {p['type']}")
            out.append(f"        default: {json.dumps(p['default']) if isinstance(p['default'], list) else scalar(p['default'])}")
            for k in ("minimum", "maximum"):
                if k in p:
                    out.append(f"        {k}: {scalar(p[k])}")
            if "items" in p:
                it = p["items"]
                out.append(f"        items: {{type: {it['type']}, minimum: {scalar(it['minimum'])}, "
                           f"maximum: {scalar(it['maximum'])}}}")
            if "enum" in p:
                out.append(f"        enum: [{', '.join(p['enum'])}]")
            out.append(f"        description: {scalar(p['description'])}")
        if "example" in op:
            out.append("    example: " + json.dumps(op["example"]))
        out.append("    fields:" if op["fields"] else "    fields: []")  # none of its own
        for f in op["fields"]:
            out.append(f"      - name: {f['name']}")
            out.append(f"        dims: {f['dims']}")
            out.append(f"        description: {scalar(f['description'])}")
            if "methods" in f:
                out.append("        methods: " + json.dumps(f["methods"]))
    return "\n".join(out) + "\n"


def main():
    meshd = sys.argv[1] if len(sys.argv) > 1 else "build/meshd"
    table = json.loads(subprocess.run([meshd, "ops", "--json"], check=True,
                                      capture_output=True, text=True).stdout)
    text = open(SPEC, encoding="utf-8").read()
    at = text.index("\n" + KEY) + 1
    rest = text[at:].split("\n")
    # the block ends at the next top-level key (a line that starts with a non-space)
    end = next((i for i, line in enumerate(rest[1:], 1) if line and not line.startswith(" ")), len(rest))
    tail = "\n".join(rest[end:])
    new = text[:at] + block(table) + (tail if tail.strip() else "")
    open(SPEC, "w", encoding="utf-8").write(new)
    print(f"{SPEC}: x-meshd-operations now lists {', '.join(o['name'] for o in table['operations'])}")


if __name__ == "__main__":
    main()
