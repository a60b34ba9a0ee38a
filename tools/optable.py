"""The operation table as the tools that run every operation see it (tools/golden.py,
tools/stress_random.py, tests/messy): each operation with each of its methods, and the
parameters it needs to run on any mesh (its "example" in `meshd ops --json`: geodesic's
source), as `--param` texts."""
import json
import subprocess


def param_text(name, value):
    """NAME=VALUE as the CLI reads it (a list as numbers separated by commas)."""
    if isinstance(value, list):
        value = ",".join(repr(x) if isinstance(x, float) else str(x) for x in value)
    elif isinstance(value, bool):
        value = "true" if value else "false"
    return f"{name}={value}"


def operations(meshd):
    """(name, method or None, [NAME=VALUE, ...]) for every operation and method."""
    table = json.loads(subprocess.check_output([meshd, "ops", "--json"]))["operations"]
    for op in table:
        needed = [param_text(k, v) for k, v in (op.get("example") or {}).items()]
        methods = next((p["enum"] for p in op["params"] if p["name"] == "method"), [None])
        for m in methods:
            yield op["name"], m, needed + ([f"method={m}"] if m else [])
