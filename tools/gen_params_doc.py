#!/usr/bin/env python3
"""docs/parameters.md from the operation table (`meshd ops --json`), so the reference of
every operation's parameters and fields cannot drift from the code.

    python3 tools/gen_params_doc.py build/meshd > docs/parameters.md     (make docs)

tests/cli/test_cli.py checks that the committed file is what this prints."""
import json
import subprocess
import sys


def number(x):
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        x = int(x)
    if isinstance(x, int) and abs(x) >= 100000:
        return f"{x:.6g}" if abs(x) >= 1e9 else f"{x:,}"
    return str(x)


def type_text(p):
    if "enum" in p:
        return " \\| ".join(f"`{v}`" for v in p["enum"])
    if p["type"] == "array":
        it = p.get("items", {})
        rng = f" {number(it['minimum'])}..{number(it['maximum'])}" if "minimum" in it else ""
        return f"list of numbers{rng}"
    rng = f" {number(p['minimum'])}..{number(p['maximum'])}" if "minimum" in p else ""
    return {"integer": "int", "number": "number", "boolean": "bool", "string": "text"}[p["type"]] + rng


def default_text(p):
    d = p.get("default")
    if isinstance(d, bool):
        return "`true`" if d else "`false`"
    if isinstance(d, list):
        return "(none)" if not d else "`" + ",".join(number(x) for x in d) + "`"
    if isinstance(d, (int, float)):
        return f"`{number(d)}`"
    return f"`{d}`"


def cell(text):
    return text.replace("|", "\\|").replace("\n", " ")


def main():
    meshd = sys.argv[1] if len(sys.argv) > 1 else "build/meshd"
    table = json.loads(subprocess.run([meshd, "ops", "--json"], check=True, capture_output=True).stdout)
    out = ["# Operations: parameters and fields",
           "",
           "Generated from the operation table (`meshd ops --json`, `GET /v1/operations`) by",
           "`tools/gen_params_doc.py` (`make docs`); `make test` checks it is current. Give a",
           "parameter as `--param NAME=VALUE` (CLI), `\"params\": {NAME: VALUE}` (POST /v1/jobs) or",
           "`&NAME=VALUE` (POST /v1/process); lists as `0,512` or JSON arrays. What the operations",
           "do, how they behave on meshes from the wild and what they were measured at is in",
           "[operations.md](operations.md).",
           ""]
    ops = table["operations"]
    out.append(" · ".join(f"[{op['name']}](#{op['name']})" for op in ops))
    for op in ops:
        out += ["", f"## {op['name']}", "", op["summary"][0].upper() + op["summary"][1:] + ".", ""]
        if op["params"]:
            out += ["| parameter | type | default | meaning |", "|---|---|---|---|"]
            for p in op["params"]:
                out.append(f"| `{p['name']}` | {type_text(p)} | {default_text(p)} | {cell(p['description'])} |")
        else:
            out.append("No parameters.")
        if op.get("example"):
            ex = " ".join(f"{k}={','.join(number(x) for x in v) if isinstance(v, list) else v}"
                          for k, v in op["example"].items())
            out += ["", f"Example: `--param {ex}`."]
        out += ["", "Fields of the result:", ""]
        for f in op["fields"]:
            dims = f" ({f['dims']} values)" if f["dims"] > 1 else ""
            only = f" (method {', '.join(f['methods'])})" if f.get("methods") else ""
            out.append(f"- `{f['name']}`{dims}{only}: {f['description']}")
    sys.stdout.write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
