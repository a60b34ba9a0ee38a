#!/usr/bin/env python3
"""schema: read proto/openapi.yaml and check JSON values and HTTP responses against it.

Standard library only (no PyYAML: the project must not depend on it). Three parts:

  load_yaml(text) / load_spec(path)
      A loader for the plain YAML subset proto/openapi.yaml is written in: block mappings
      and sequences (including "- key: value" items), flow sequences and mappings
      ([a, b], {a: 1}, may span lines), plain / 'single' / "double" quoted scalars,
      block scalars (| and > with -, + chomping), comments, an optional leading "---".
      Scalars resolve as in YAML 1.2's core schema (null ~ true false ints floats .inf
      .nan). Anything else (anchors, aliases, tags, "? " keys, directives, several
      documents, tabs in indentation, duplicate keys, a plain value containing ": ") is
      refused with a YamlError naming the line, never silently misread.

  validate(schema, instance, root) -> [error strings]
      JSON Schema (2020-12 as used by OpenAPI 3.1) for the subset the document uses:
      type (a name or a list, incl. "null"), properties, required, additionalProperties
      (false or a schema), items, enum, const, minimum, maximum, exclusiveMinimum,
      exclusiveMaximum, minItems, maxItems, uniqueItems, minLength, maxLength, pattern,
      minProperties, maxProperties, allOf, anyOf, oneOf, not, and $ref to
      "#/..." (e.g. #/components/schemas/Job). Annotations (description, title, format,
      example(s), default, deprecated, readOnly, writeOnly, contentMediaType,
      contentEncoding, $comment) and x-* extensions are ignored, except the vendor
      keyword "x-meshd-invariant" (a name or a list of names from INVARIANTS): checks that
      JSON Schema cannot express (e.g. a JSON mesh's array lengths). SUPPORTED_KEYWORDS is
      the list; openapi_check.py refuses a document that uses any other keyword, so no
      constraint in the yaml is silently unenforced.

  validate_response(spec, method, path_template, status, content_type, body_json,
                    headers=None) -> [error strings]
      Whether one real HTTP response matches the document: its status is documented for
      the operation, its Content-Type is one of the response's media types, a JSON body
      validates against the schema (and a problem's "status" equals the HTTP status),
      and, when headers are given, the required headers are there and every documented
      header present fits its schema. See its docstring.
      find_route(spec, path) maps a concrete request path to its path template.

Run directly (python3 tests/api/schema.py) it runs its own unit tests and prints a closing
line "schema: N passed, N failed".
"""
import json
import math
import re
import sys

__all__ = [
    "YamlError", "load_yaml", "load_spec", "resolve_ref", "validate", "validate_response",
    "find_route", "json_equal", "SUPPORTED_KEYWORDS", "ANNOTATION_KEYWORDS", "INVARIANTS",
]


# ----------------------------------------------------------------------------------------
# YAML subset loader


class YamlError(ValueError):
    def __init__(self, line, message):
        super().__init__(f"line {line}: {message}" if line else message)
        self.line = line


_INT_RE = re.compile(r"^[-+]?[0-9]+$")
_HEX_RE = re.compile(r"^0x[0-9a-fA-F]+$")
_OCT_RE = re.compile(r"^0o[0-7]+$")
_FLOAT_RE = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")


def _resolve_plain(text):
    """A plain scalar's value under the YAML 1.2 core schema."""
    if text in ("", "~", "null", "Null", "NULL"):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    if _INT_RE.match(text):
        return int(text)
    if _HEX_RE.match(text):
        return int(text[2:], 16)
    if _OCT_RE.match(text):
        return int(text[2:], 8)
    if _FLOAT_RE.match(text):
        return float(text)
    if text in (".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"):
        return math.inf
    if text in ("-.inf", "-.Inf", "-.INF"):
        return -math.inf
    if text in (".nan", ".NaN", ".NAN"):
        return math.nan
    return text


_ESCAPES = {"0": "\0", "a": "\a", "b": "\b", "t": "\t", "\t": "\t", "n": "\n", "v": "\v",
            "f": "\f", "r": "\r", "e": "\x1b", " ": " ", '"': '"', "/": "/", "\\": "\\",
            "N": "\x85", "_": "\xa0", "L": "\u2028", "P": "\u2029"}


def _strip_comment(s, lineno):
    """The line without its comment: '#' at the start or after whitespace, outside quotes."""
    quote = None
    i = 0
    while i < len(s):
        c = s[i]
        if quote == '"':
            if c == "\\":
                i += 1
            elif c == '"':
                quote = None
        elif quote == "'":
            if c == "'":
                if i + 1 < len(s) and s[i + 1] == "'":
                    i += 1
                else:
                    quote = None
        elif c == "#" and (i == 0 or s[i - 1] in " \t"):
            return s[:i].rstrip()
        elif c in "\"'" and (i == 0 or s[i - 1] in " \t[{,:-"):
            quote = c
        i += 1
    return s.rstrip()


class _Line:
    __slots__ = ("no", "indent", "text", "raw")

    def __init__(self, no, indent, text, raw):
        self.no, self.indent, self.text, self.raw = no, indent, text, raw


class _Loader:
    def __init__(self, text):
        if text.startswith("\ufeff"):
            text = text[1:]
        self.raw_lines = text.split("\n")
        if self.raw_lines and self.raw_lines[-1] == "":
            self.raw_lines.pop()   # the final newline ends the last line, it adds none
        self.lines = []
        seen_content = False
        for no, raw in enumerate(self.raw_lines, 1):
            raw = raw.rstrip("\r")
            body = raw.lstrip(" ")
            indent = len(raw) - len(body)
            if body.startswith("\t") and body.strip():
                raise YamlError(no, "tab in indentation")
            stripped = _strip_comment(body, no)
            if not stripped:
                self.lines.append(_Line(no, indent, "", raw))
                continue
            if indent == 0 and stripped.startswith("%"):
                raise YamlError(no, "directives are not supported")
            if indent == 0 and (stripped == "---" or stripped.startswith("--- ")):
                if seen_content:
                    raise YamlError(no, "more than one document is not supported")
                if stripped != "---":
                    raise YamlError(no, "content after '---' is not supported")
                self.lines.append(_Line(no, indent, "", raw))
                continue
            if indent == 0 and stripped == "...":
                raise YamlError(no, "document end marker '...' is not supported")
            seen_content = True
            self.lines.append(_Line(no, indent, stripped, raw))
        self.pos = 0

    # -- line cursor
    def _skip_blank(self):
        while self.pos < len(self.lines) and not self.lines[self.pos].text:
            self.pos += 1

    def _peek(self):
        self._skip_blank()
        return self.lines[self.pos] if self.pos < len(self.lines) else None

    def load(self):
        first = self._peek()
        if first is None:
            return None
        if first.indent != 0:
            raise YamlError(first.no, "the document must start at column 0")
        value = self._block(0)
        rest = self._peek()
        if rest is not None:
            raise YamlError(rest.no, "unexpected content (bad indentation?)")
        return value

    def _block(self, indent):
        """The node whose first line is the next one, at exactly this indent."""
        line = self._peek()
        if _is_seq_item(line.text):
            return self._sequence(indent)
        if _split_key(line.text, line.no) is not None:
            return self._mapping(indent)
        # a lone scalar or flow collection spanning the block
        self.pos += 1
        return self._inline_value(line.text, line, indent)

    def _sequence(self, indent):
        items = []
        while True:
            line = self._peek()
            if line is None or line.indent < indent:
                break
            if line.indent > indent:
                raise YamlError(line.no, "bad indentation in a sequence")
            if not _is_seq_item(line.text):
                break
            rest = line.text[1:].lstrip(" ")
            if not rest:
                self.pos += 1
                nxt = self._peek()
                if nxt is None or nxt.indent <= indent:
                    items.append(None)
                else:
                    items.append(self._block(nxt.indent))
                continue
            # "- rest": re-read the rest as a node at the column where it starts
            col = indent + (len(line.text) - len(rest))
            if _is_seq_item(rest) or _split_key(rest, line.no) is not None:
                self.lines[self.pos] = _Line(line.no, col, rest, line.raw)
                items.append(self._block(col))
            else:
                self.pos += 1
                items.append(self._inline_value(rest, line, indent))
        return items

    def _mapping(self, indent):
        result = {}
        while True:
            line = self._peek()
            if line is None or line.indent < indent:
                break
            if line.indent > indent:
                raise YamlError(line.no, "bad indentation in a mapping")
            if _is_seq_item(line.text):
                raise YamlError(line.no, "a sequence item where a mapping key was expected")
            kv = _split_key(line.text, line.no)
            if kv is None:
                raise YamlError(line.no, f"expected 'key: value', got {line.text!r}")
            key_text, rest = kv
            key = self._scalar_key(key_text, line)
            if isinstance(key, (list, dict)):
                raise YamlError(line.no, "collection keys are not supported")
            if key in result:
                raise YamlError(line.no, f"duplicate key {key!r}")
            self.pos += 1
            if rest == "":
                nxt = self._peek()
                if nxt is not None and nxt.indent > indent:
                    result[key] = self._block(nxt.indent)
                elif nxt is not None and nxt.indent == indent and _is_seq_item(nxt.text):
                    result[key] = self._sequence(indent)   # "key:\n- item" at the same column
                else:
                    result[key] = None
            else:
                result[key] = self._inline_value(rest, line, indent)
        return result

    def _scalar_key(self, text, line):
        if text.startswith('"') or text.startswith("'"):
            value, end = _quoted(text, 0, line.no)
            if text[end:].strip():
                raise YamlError(line.no, f"unexpected text after quoted key: {text[end:]!r}")
            return value
        if text.startswith("? "):
            raise YamlError(line.no, "complex keys ('? ') are not supported")
        _check_plain(text, line.no)
        return _resolve_plain(text)

    def _inline_value(self, text, line, indent):
        """A value written after 'key: ' or '- ' (or alone on its line)."""
        c = text[0]
        if c in "|>":
            return self._block_scalar(text, line, indent)
        if c in "[{":
            # a flow collection, possibly continued on the following lines
            buf = text
            while not _flow_balanced(buf, line.no):
                nxt = self.lines[self.pos] if self.pos < len(self.lines) else None
                if nxt is None:
                    raise YamlError(line.no, "unterminated flow collection")
                self.pos += 1
                if nxt.text:
                    buf += " " + nxt.text.strip()
            value, end = _Flow(buf, line.no).parse()
            if buf[end:].strip():
                raise YamlError(line.no, f"unexpected text after flow collection: {buf[end:]!r}")
            return value
        if c in "\"'":
            value, end = _quoted(text, 0, line.no)
            if text[end:].strip():
                raise YamlError(line.no, f"unexpected text after quoted string: {text[end:]!r}")
            return value
        _check_plain(text, line.no)
        return _resolve_plain(text)

    def _block_scalar(self, header, line, indent):
        m = re.match(r"^([|>])([-+]?)([1-9]?)$", header) or re.match(r"^([|>])([1-9]?)([-+]?)$", header)
        if not m:
            raise YamlError(line.no, f"bad block scalar header {header!r}")
        style = m.group(1)
        chomp = m.group(2) if m.group(2) in ("-", "+") else m.group(3) if m.group(3) in ("-", "+") else ""
        explicit = next((g for g in m.groups()[1:] if g and g.isdigit()), None)
        # collect raw lines (comments are content inside a block scalar)
        raw = []
        while self.pos < len(self.lines):
            ln = self.lines[self.pos]
            body = ln.raw.rstrip("\r")
            content = body.lstrip(" ")
            ind = len(body) - len(content)
            if content and ind <= indent:
                break
            raw.append((ind, content, ln.no))
            self.pos += 1
        block_indent = None
        if explicit:
            block_indent = indent + int(explicit)
        else:
            for ind, content, no in raw:
                if content:
                    block_indent = ind
                    break
        if block_indent is None:
            return ""
        texts = []
        for ind, content, no in raw:
            if content and ind < block_indent:
                raise YamlError(no, "block scalar line is less indented than its first line")
            texts.append(" " * (ind - block_indent) + content if content else "")
        trailing = 0
        while texts and texts[-1] == "":
            texts.pop()
            trailing += 1
        if not texts:
            return "\n" * trailing if chomp == "+" else ""
        if style == "|":
            body = "\n".join(texts)
        else:
            # folding: a break between two normal lines is a space, k empty lines between
            # them are k newlines; breaks next to more-indented lines are kept
            body, prev, empty = "", None, 0
            for t in texts:
                if t == "":
                    empty += 1
                    continue
                if prev is None:
                    body = "\n" * empty + t
                else:
                    kept = prev.startswith(" ") or t.startswith(" ")
                    if empty == 0:
                        body += ("\n" if kept else " ") + t
                    else:
                        body += "\n" * (empty + (1 if kept else 0)) + t
                prev, empty = t, 0
        if chomp == "-":
            return body
        if chomp == "+":
            return body + "\n" + "\n" * trailing
        return body + "\n"


def _is_seq_item(text):
    return text == "-" or text.startswith("- ")


def _split_key(text, lineno):
    """(key text, rest) when the line is 'key: rest' or 'key:', else None."""
    if text.startswith("- ") or text == "-":
        return None
    if text[0] in "[{":
        return None
    if text[0] in "\"'":
        try:
            _, end = _quoted(text, 0, lineno)
        except YamlError:
            return None
        after = text[end:]
        if after.startswith(":") and (len(after) == 1 or after[1] == " "):
            return text[:end], after[1:].strip()
        return None
    i = 0
    while True:
        i = text.find(":", i)
        if i < 0:
            return None
        if i + 1 == len(text) or text[i + 1] == " ":
            return text[:i].rstrip(), text[i + 1:].strip()
        i += 1


def _check_plain(text, lineno):
    if not text:
        return
    c = text[0]
    if c == "&":
        raise YamlError(lineno, "anchors are not supported")
    if c == "*":
        raise YamlError(lineno, "aliases are not supported")
    if c == "!":
        raise YamlError(lineno, "tags are not supported")
    if c in "@`%":
        raise YamlError(lineno, f"a plain scalar cannot start with {c!r}; quote it")
    if c in "]}," or (c in "?:" and (len(text) == 1 or text[1] == " ")):
        raise YamlError(lineno, f"unexpected {c!r}; quote the value")
    if ": " in text or text.endswith(":"):
        raise YamlError(lineno, f"a plain value cannot contain ': '; quote it: {text!r}")


def _quoted(s, i, lineno):
    """Parse a quoted scalar starting at s[i]; return (value, index after it)."""
    q = s[i]
    out = []
    i += 1
    if q == "'":
        while i < len(s):
            c = s[i]
            if c == "'":
                if i + 1 < len(s) and s[i + 1] == "'":
                    out.append("'")
                    i += 2
                    continue
                return "".join(out), i + 1
            out.append(c)
            i += 1
        raise YamlError(lineno, "unterminated single-quoted string (they must fit on one line)")
    while i < len(s):
        c = s[i]
        if c == '"':
            return "".join(out), i + 1
        if c == "\\":
            if i + 1 >= len(s):
                break
            e = s[i + 1]
            if e in _ESCAPES:
                out.append(_ESCAPES[e])
                i += 2
                continue
            n = {"x": 2, "u": 4, "U": 8}.get(e)
            if n and re.match(r"^[0-9a-fA-F]{%d}$" % n, s[i + 2:i + 2 + n]):
                out.append(chr(int(s[i + 2:i + 2 + n], 16)))
                i += 2 + n
                continue
            raise YamlError(lineno, f"bad escape \\{e} in a double-quoted string")
        out.append(c)
        i += 1
    raise YamlError(lineno, "unterminated double-quoted string (they must fit on one line)")


def _flow_balanced(s, lineno):
    depth = 0
    i = 0
    while i < len(s):
        c = s[i]
        if c in "\"'":
            try:
                _, i = _quoted(s, i, lineno)
            except YamlError:
                return False
            continue
        if c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        i += 1
    return depth <= 0


class _Flow:
    """[a, b, {k: v}] flow collections (one logical line)."""

    def __init__(self, s, lineno):
        self.s, self.i, self.no = s, 0, lineno

    def _ws(self):
        while self.i < len(self.s) and self.s[self.i] == " ":
            self.i += 1

    def parse(self):
        self._ws()
        value = self._node()
        return value, self.i

    def _node(self):
        self._ws()
        if self.i >= len(self.s):
            raise YamlError(self.no, "unexpected end of flow collection")
        c = self.s[self.i]
        if c == "[":
            self.i += 1
            items = []
            self._ws()
            if self._take("]"):
                return items
            while True:
                items.append(self._node())
                self._ws()
                if self._take("]"):
                    return items
                if not self._take(","):
                    raise YamlError(self.no, f"expected ',' or ']' in flow sequence at {self.s[self.i:]!r}")
                self._ws()
                if self._take("]"):     # trailing comma
                    return items
        if c == "{":
            self.i += 1
            result = {}
            self._ws()
            if self._take("}"):
                return result
            while True:
                key = self._scalar(stop=":,}")
                self._ws()
                if not self._take(":"):
                    raise YamlError(self.no, "expected ':' in flow mapping")
                value = self._node()
                if key in result:
                    raise YamlError(self.no, f"duplicate key {key!r}")
                result[key] = value
                self._ws()
                if self._take("}"):
                    return result
                if not self._take(","):
                    raise YamlError(self.no, "expected ',' or '}' in flow mapping")
                self._ws()
                if self._take("}"):
                    return result
        return self._scalar(stop=",]}")

    def _take(self, c):
        if self.i < len(self.s) and self.s[self.i] == c:
            self.i += 1
            return True
        return False

    def _scalar(self, stop):
        self._ws()
        if self.i < len(self.s) and self.s[self.i] in "\"'":
            value, self.i = _quoted(self.s, self.i, self.no)
            return value
        start = self.i
        while self.i < len(self.s):
            c = self.s[self.i]
            if c in ",]}" or c in "[{":
                break
            if c == ":" and (self.i + 1 == len(self.s) or self.s[self.i + 1] in " ,]}"):
                if ":" in stop:
                    break
                raise YamlError(self.no, "':' inside a flow sequence item; quote it")
            self.i += 1
        text = self.s[start:self.i].strip()
        if text and text[0] in "[{":
            raise YamlError(self.no, "nested flow collection not allowed here")
        _check_plain(text, self.no)
        return _resolve_plain(text)


def load_yaml(text):
    """Parse the YAML subset described in the module docstring into Python values."""
    return _Loader(text).load()


def load_spec(path):
    with open(path, encoding="utf-8") as f:
        return load_yaml(f.read())


# ----------------------------------------------------------------------------------------
# JSON Schema subset validator

SUPPORTED_KEYWORDS = {
    "$ref", "type", "properties", "required", "additionalProperties", "items", "enum",
    "const", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "minItems",
    "maxItems", "uniqueItems", "minLength", "maxLength", "pattern", "minProperties",
    "maxProperties", "allOf", "anyOf", "oneOf", "not", "x-meshd-invariant",
}
ANNOTATION_KEYWORDS = {
    "description", "title", "format", "example", "examples", "default", "deprecated",
    "readOnly", "writeOnly", "contentMediaType", "contentEncoding", "$comment",
}

_TYPES = ("null", "boolean", "integer", "number", "string", "array", "object")


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _type_ok(t, x):
    if t == "null":
        return x is None
    if t == "boolean":
        return isinstance(x, bool)
    if t == "integer":
        return (isinstance(x, int) and not isinstance(x, bool)) or (
            isinstance(x, float) and math.isfinite(x) and x.is_integer())
    if t == "number":
        return _is_number(x)
    if t == "string":
        return isinstance(x, str)
    if t == "array":
        return isinstance(x, list)
    if t == "object":
        return isinstance(x, dict)
    raise ValueError(f"unknown type {t!r}")


def _json_type(x):
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "boolean"
    if isinstance(x, int):
        return "integer"
    if isinstance(x, float):
        return "number"
    if isinstance(x, str):
        return "string"
    if isinstance(x, list):
        return "array"
    if isinstance(x, dict):
        return "object"
    return type(x).__name__


def json_equal(a, b):
    """Equality of JSON values: numbers by value (1 == 1.0), booleans never equal numbers."""
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    if _is_number(a) and _is_number(b):
        return a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(json_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(json_equal(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def resolve_ref(root, ref):
    """The value a local reference ("#/components/schemas/Job") points to; KeyError if none."""
    if not isinstance(ref, str) or not ref.startswith("#"):
        raise KeyError(f"only local references are supported: {ref!r}")
    node = root
    if ref in ("#", "#/"):
        return node
    for part in ref[2:].split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            raise KeyError(f"unresolvable reference {ref!r} (no {part!r})")
    return node


def _short(x, n=60):
    s = json.dumps(x, allow_nan=True) if not isinstance(x, str) else json.dumps(x)
    return s if len(s) <= n else s[:n - 3] + "..."


# invariants: name -> function(instance, path) -> [errors]; used via "x-meshd-invariant"
def _inv_json_mesh(m, path):
    errs = []
    if not isinstance(m, dict):
        return errs
    vc, fc = m.get("vertex_count"), m.get("face_count")
    if not (_type_ok("integer", vc) and _type_ok("integer", fc)):
        return errs
    vc, fc = int(vc), int(fc)

    def length(key, want):
        v = m.get(key)
        if isinstance(v, list) and len(v) != want:
            errs.append(f"{path}.{key}: has {len(v)} numbers, expected {want}")

    length("vertices", 3 * vc)
    length("faces", 3 * fc)
    faces = m.get("faces")
    if isinstance(faces, list):
        bad = [f for f in faces if _is_number(f) and not 0 <= f < vc]
        if bad:
            errs.append(f"{path}.faces: {len(bad)} indices outside [0, {vc}), e.g. {bad[0]}")
    for group, count in (("fields", vc), ("face_fields", fc)):
        fs = m.get(group)
        if isinstance(fs, dict):
            for name, fd in fs.items():
                if isinstance(fd, dict) and _type_ok("integer", fd.get("dims")) \
                        and isinstance(fd.get("data"), list):
                    want = int(fd["dims"]) * count
                    if len(fd["data"]) != want:
                        errs.append(f"{path}.{group}.{name}.data: has {len(fd['data'])} "
                                    f"numbers, expected dims x {'vertex' if group == 'fields' else 'face'}"
                                    f"_count = {want}")
    if ("texcoords" in m) != ("face_texcoords" in m):
        errs.append(f"{path}: texcoords and face_texcoords come together")
    tc, ftc = m.get("texcoords"), m.get("face_texcoords")
    if isinstance(tc, list) and len(tc) % 2:
        errs.append(f"{path}.texcoords: odd length {len(tc)} (u, v pairs expected)")
    if isinstance(ftc, list):
        if len(ftc) != 3 * fc:
            errs.append(f"{path}.face_texcoords: has {len(ftc)} indices, expected {3 * fc}")
        if isinstance(tc, list):
            n = len(tc) // 2
            bad = [t for t in ftc if _is_number(t) and not 0 <= t < n]
            if bad:
                errs.append(f"{path}.face_texcoords: {len(bad)} indices outside [0, {n})")
    return errs


def _inv_job(job, path):
    """Timestamps in order (RFC 3339 strings of one fixed format compare as text)."""
    errs = []
    if not isinstance(job, dict):
        return errs
    stamps = [(k, job.get(k)) for k in ("created_at", "started_at", "finished_at")]
    stamps = [(k, v) for k, v in stamps if isinstance(v, str)]
    for (k1, v1), (k2, v2) in zip(stamps, stamps[1:]):
        if v1 > v2:
            errs.append(f"{path}: {k1} {v1} is after {k2} {v2}")
    return errs


def _inv_operation_param(p, path):
    """An operation parameter's default lies in its range / among its choices."""
    errs = []
    if not isinstance(p, dict):
        return errs
    d, lo, hi = p.get("default"), p.get("minimum"), p.get("maximum")
    if _is_number(lo) and _is_number(hi) and lo > hi:
        errs.append(f"{path}: minimum {lo} is more than maximum {hi}")
    if _is_number(d) and _is_number(lo) and d < lo:
        errs.append(f"{path}.default: {d} is less than the minimum {lo}")
    if _is_number(d) and _is_number(hi) and d > hi:
        errs.append(f"{path}.default: {d} is more than the maximum {hi}")
    if isinstance(p.get("enum"), list) and "default" in p and \
            not any(json_equal(d, e) for e in p["enum"]):
        errs.append(f"{path}.default: {_short(d)} is not one of its choices {_short(p['enum'])}")
    return errs


INVARIANTS = {"json-mesh": _inv_json_mesh, "job": _inv_job,
              "operation-param": _inv_operation_param}

_SIMPLE_ITEM_TYPES = {"number", "integer", "string", "boolean"}


def validate(schema, instance, root=None, path="$"):
    """Errors (strings "at PATH: message") of instance against schema; [] when valid.
    root is the document $refs resolve in (default: the schema itself)."""
    errors = []
    _validate(schema, instance, schema if root is None else root, path, errors, 0)
    return errors


def _validate(schema, x, root, path, errs, depth):
    if depth > 100:
        errs.append(f"{path}: schema nesting too deep (a $ref cycle?)")
        return
    if schema is True or schema == {}:
        return
    if schema is False:
        errs.append(f"{path}: no value is allowed here")
        return
    if not isinstance(schema, dict):
        errs.append(f"{path}: bad schema {schema!r}")
        return
    if "$ref" in schema:
        try:
            target = resolve_ref(root, schema["$ref"])
        except KeyError as e:
            errs.append(f"{path}: {e.args[0]}")
            return
        _validate(target, x, root, path, errs, depth + 1)

    t = schema.get("type")
    if "type" in schema:
        types = t if isinstance(t, list) else [t]
        bad = [tt for tt in types if tt not in _TYPES]
        if bad:
            errs.append(f"{path}: bad schema: type {bad[0]!r} (quote \"null\" in YAML)")
            return
        if not any(_type_ok(tt, x) for tt in types):
            want = " or ".join(types)
            errs.append(f"{path}: expected {want}, got {_json_type(x)} {_short(x)}")
            return   # the remaining keywords would only repeat the point

    if "enum" in schema and not any(json_equal(x, e) for e in schema["enum"]):
        errs.append(f"{path}: {_short(x)} is not one of {_short(schema['enum'], 120)}")
    if "const" in schema and not json_equal(x, schema["const"]):
        errs.append(f"{path}: {_short(x)} is not {_short(schema['const'])}")

    if _is_number(x):
        if "minimum" in schema and x < schema["minimum"]:
            errs.append(f"{path}: {x} is less than the minimum {schema['minimum']}")
        if "maximum" in schema and x > schema["maximum"]:
            errs.append(f"{path}: {x} is more than the maximum {schema['maximum']}")
        if "exclusiveMinimum" in schema and x <= schema["exclusiveMinimum"]:
            errs.append(f"{path}: {x} is not more than {schema['exclusiveMinimum']}")
        if "exclusiveMaximum" in schema and x >= schema["exclusiveMaximum"]:
            errs.append(f"{path}: {x} is not less than {schema['exclusiveMaximum']}")

    if isinstance(x, str):
        if "minLength" in schema and len(x) < schema["minLength"]:
            errs.append(f"{path}: {_short(x)} is shorter than {schema['minLength']} characters")
        if "maxLength" in schema and len(x) > schema["maxLength"]:
            errs.append(f"{path}: {_short(x)} is longer than {schema['maxLength']} characters")
        if "pattern" in schema and not re.search(schema["pattern"], x):
            errs.append(f"{path}: {_short(x)} does not match /{schema['pattern']}/")

    if isinstance(x, list):
        if "minItems" in schema and len(x) < schema["minItems"]:
            errs.append(f"{path}: {len(x)} items, fewer than {schema['minItems']}")
        if "maxItems" in schema and len(x) > schema["maxItems"]:
            errs.append(f"{path}: {len(x)} items, more than {schema['maxItems']}")
        if schema.get("uniqueItems"):
            for i in range(len(x)):
                if any(json_equal(x[i], x[j]) for j in range(i)):
                    errs.append(f"{path}[{i}]: duplicate item {_short(x[i])}")
                    break
        items = schema.get("items")
        if items is not None:
            simple = _simple_types(items)
            if simple is not None:   # fast path for long numeric arrays
                for i, v in enumerate(x):
                    if not any(_type_ok(tt, v) for tt in simple):
                        errs.append(f"{path}[{i}]: expected {' or '.join(simple)}, "
                                    f"got {_json_type(v)} {_short(v)}")
                        bad = sum(1 for w in x if not any(_type_ok(tt, w) for tt in simple))
                        if bad > 1:
                            errs.append(f"{path}: {bad} items of the wrong type in all")
                        break
            else:
                for i, v in enumerate(x):
                    before = len(errs)
                    _validate(items, v, root, f"{path}[{i}]", errs, depth + 1)
                    if len(errs) - before and len(errs) > 50:
                        errs.append(f"{path}: stopping after 50 errors")
                        break

    if isinstance(x, dict):
        props = schema.get("properties", {})
        for name in schema.get("required", []):
            if name not in x:
                errs.append(f"{path}: missing required member {name!r}")
        if "minProperties" in schema and len(x) < schema["minProperties"]:
            errs.append(f"{path}: fewer than {schema['minProperties']} members")
        if "maxProperties" in schema and len(x) > schema["maxProperties"]:
            errs.append(f"{path}: more than {schema['maxProperties']} members")
        extra = schema.get("additionalProperties", True)
        for name, v in x.items():
            sub = f"{path}.{name}" if re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", str(name)) \
                else f"{path}[{json.dumps(name)}]"
            if name in props:
                _validate(props[name], v, root, sub, errs, depth + 1)
            elif extra is False:
                errs.append(f"{path}: unexpected member {name!r}")
            elif isinstance(extra, dict):
                _validate(extra, v, root, sub, errs, depth + 1)

    for sub in schema.get("allOf", []):
        _validate(sub, x, root, path, errs, depth + 1)
    if "anyOf" in schema:
        results = [_sub_errors(s, x, root, path, depth) for s in schema["anyOf"]]
        if all(results):
            errs.append(f"{path}: matches none of anyOf: " + _branches(results))
    if "oneOf" in schema:
        results = [_sub_errors(s, x, root, path, depth) for s in schema["oneOf"]]
        ok = [i for i, r in enumerate(results) if not r]
        if not ok:
            errs.append(f"{path}: matches none of oneOf: " + _branches(results))
        elif len(ok) > 1:
            errs.append(f"{path}: matches more than one of oneOf (branches {ok})")
    if "not" in schema and not _sub_errors(schema["not"], x, root, path, depth):
        errs.append(f"{path}: must not match {_short(schema['not'], 120)}")

    inv = schema.get("x-meshd-invariant")
    if inv is not None:
        for name in inv if isinstance(inv, list) else [inv]:
            fn = INVARIANTS.get(name)
            if fn is None:
                errs.append(f"{path}: unknown x-meshd-invariant {name!r}")
            else:
                errs.extend(fn(x, path))


def _simple_types(items):
    """The types of an items schema that is only {"type": ...}, else None."""
    if isinstance(items, dict) and set(items) <= {"type", "description"} and "type" in items:
        t = items["type"]
        types = t if isinstance(t, list) else [t]
        if set(types) <= _SIMPLE_ITEM_TYPES | {"null"}:
            return types
    return None


def _sub_errors(schema, x, root, path, depth):
    errs = []
    _validate(schema, x, root, path, errs, depth + 1)
    return errs


def _branches(results):
    parts = []
    for i, r in enumerate(results):
        parts.append(f"[{i}] {r[0]}" + (f" (+{len(r) - 1} more)" if len(r) > 1 else ""))
    s = "; ".join(parts)
    return s if len(s) < 600 else s[:597] + "..."


# ----------------------------------------------------------------------------------------
# HTTP responses against the document

_METHODS = ("get", "put", "post", "delete", "options", "head", "patch", "trace")


def _deref(spec, node):
    seen = 0
    while isinstance(node, dict) and "$ref" in node:
        node = resolve_ref(spec, node["$ref"])
        seen += 1
        if seen > 20:
            raise KeyError("reference cycle")
    return node


def _path_param_patterns(spec, path_item):
    """{name: pattern} of the path parameters of a path item (its own and its operations')."""
    out = {}
    lists = [path_item.get("parameters") or []]
    lists += [(op or {}).get("parameters") or [] for m, op in path_item.items()
              if m in _METHODS and isinstance(op, dict)]
    for params in lists:
        for p in params:
            try:
                p = _deref(spec, p)
                sch = _deref(spec, p.get("schema") or {})
            except KeyError:
                continue
            if isinstance(p, dict) and p.get("in") == "path" and isinstance(sch, dict) \
                    and isinstance(sch.get("pattern"), str):
                out[p.get("name")] = sch["pattern"]
    return out


def _template_match(spec, template, path_item, path):
    """Whether a concrete path fills the template: one segment per {name}, matching the
    path parameter's schema pattern when it has one."""
    names = []
    rx = "^"
    for part in re.split(r"(\{[^}]+\})", template):
        if part.startswith("{") and part.endswith("}"):
            rx += "([^/]+)"
            names.append(part[1:-1])
        else:
            rx += re.escape(part)
    m = re.match(rx + "$", path)
    if not m:
        return False
    patterns = _path_param_patterns(spec, path_item or {})
    return all(re.search(patterns[n], v) for n, v in zip(names, m.groups()) if n in patterns)


def find_route(spec, path):
    """The path template of spec['paths'] that a concrete request path (no query string)
    belongs to, or None for an unknown route. A segment fills a {param} only when it
    matches the parameter's schema pattern: an id that is not 32 lowercase hex characters
    ("zz", "..%2f..") is no route, answered 404 like any unknown path (docs/http.md).
    Literal templates win over templated ones."""
    path = path.split("?", 1)[0]
    best = None
    for template, item in (spec.get("paths") or {}).items():
        if template == path:
            return template
        if best is None and "{" in template and _template_match(spec, template, item, path):
            best = template
    return best


def _media_base(ct):
    return ct.split(";", 1)[0].strip().lower() if ct else ""


def _media_params(ct):
    out = {}
    for part in ct.split(";")[1:]:
        if "=" in part:
            k, v = part.split("=", 1)
            out[k.strip().lower()] = v.strip().strip('"')
    return out


def _find_media(content, content_type):
    """The key of content (a Media Types map) matching the response's Content-Type: the
    base type must be equal (or match a 'type/*' key); parameters given on the key
    (e.g. 'text/plain; version=0.0.4') must be present with that value."""
    base = _media_base(content_type)
    params = _media_params(content_type or "")
    candidates = []
    for key in content:
        kb = _media_base(key)
        if kb == base or (kb.endswith("/*") and base.startswith(kb[:-1])) or kb == "*/*":
            want = _media_params(key)
            if all(params.get(k) == v for k, v in want.items()):
                candidates.append(key)
    candidates.sort(key=lambda k: ("*" in k, -len(k)))
    return candidates[0] if candidates else None


def _is_json_media(ct):
    b = _media_base(ct)
    return b == "application/json" or b.endswith("+json")


def _lookup_response(responses, status):
    s = str(status)
    if s in responses:
        return responses[s]
    if f"{s[0]}XX" in responses:
        return responses[f"{s[0]}XX"]
    return responses.get("default")


def _header_value_errors(spec, name, header, value):
    schema = header.get("schema", {})
    sch = _deref(spec, schema) if isinstance(schema, dict) else schema
    x = value
    types = sch.get("type") if isinstance(sch, dict) else None
    types = types if isinstance(types, list) else [types] if types else []
    if "integer" in types or "number" in types:
        try:
            x = int(value) if re.match(r"^-?[0-9]+$", value.strip()) else float(value)
        except ValueError:
            return [f"header {name}: {value!r} is not a number"]
    return [f"header {name}: {e[2:]}" if e.startswith("$:") else f"header {name}: {e}"
            for e in validate(schema, x, spec)]


def validate_response(spec, method, path_template, status, content_type, body_json,
                      headers=None):
    """Errors (a list of strings; [] when it matches) of one HTTP response against spec.

    spec           the document, as load_spec("proto/openapi.yaml") returns it
    method         "GET", "POST", ... (any case); HEAD is checked as the path's GET
                   without a body
    path_template  the key of spec["paths"] ("/v1/jobs/{id}"; find_route() maps a concrete
                   path to it), or None for a request to an unknown route
    status         the HTTP status code (int)
    content_type   the response's Content-Type header value, or None when it had none
    body_json      the body parsed as JSON when the media type is JSON (application/json,
                   application/problem+json); None for other or empty bodies (OBJ, PLY,
                   metrics text, 204): those are checked for their media type only
    headers        optional response headers: a dict, an http.client HTTPMessage
                   (resp.headers / resp.msg) or a list of (name, value) pairs such as
                   resp.getheaders(); names in any case. When given, every header the document
                   marks required must be present and every documented header present
                   must match its schema (Retry-After an integer, Location a job path...).
                   Omit it to check the body only.

    Which response: the operation (path, method) in spec and its response for the status
    (exact code, then "4XX"-style, then "default"). Requests to an unknown route, and
    methods a route does not have, are checked against the document-level
    "x-meshd-routing-responses": an unknown route must be 404 not-found; a method the
    route lacks 405 method-not-allowed (or 401 unauthorized on a route that needs a
    token). Beyond the
    schema, a problem+json body's "status" member must equal the HTTP status.
    """
    errs = []
    method = method.lower()
    paths = spec.get("paths") or {}
    op = None
    head = False
    if path_template is not None:
        if path_template not in paths:
            return [f"path {path_template!r} is not in the document (use find_route())"]
        item = paths[path_template] or {}
        op = item.get(method)
        if op is None and method == "head" and item.get("get") is not None:
            op, head = item["get"], True   # HEAD is GET without the body
    where = f"{method.upper()} {path_template or '<unknown route>'} -> {status}"
    if op is not None:
        responses = op.get("responses") or {}
    else:
        responses = spec.get("x-meshd-routing-responses") or {}
        if path_template is None:
            allowed = ["404"]
            why = "an unknown route must answer 404"
        else:
            public = any(isinstance(o, dict) and o.get("security") == []
                         for m, o in item.items() if m in _METHODS and m != "options")
            allowed = ["405"] if public else ["401", "405"]
            why = (f"the document has no {method.upper()} on {path_template}: a method a "
                   f"route does not have answers {' or '.join(allowed)}")
        if str(status) not in allowed:
            return [f"{where}: {why}"]
    resp = _lookup_response(responses, status)
    if resp is None:
        return [f"{where}: status {status} is not documented (documented: "
                f"{', '.join(str(k) for k in responses)})"]
    try:
        resp = _deref(spec, resp)
    except KeyError as e:
        return [f"{where}: {e.args[0]}"]

    content = resp.get("content") or {}
    if not content:
        if content_type and body_json is not None:
            errs.append(f"{where}: the document says no body, got {content_type}")
    elif not content_type:
        errs.append(f"{where}: no Content-Type; expected one of {', '.join(content)}")
    else:
        key = _find_media(content, content_type)
        if key is None:
            errs.append(f"{where}: Content-Type {content_type!r} is not one of "
                        f"{', '.join(content)}")
        else:
            media = content[key] or {}
            if head:
                pass   # no body to check
            elif _is_json_media(content_type):
                if body_json is None:
                    errs.append(f"{where}: a {key} body was expected (body_json is None)")
                elif "schema" in media:
                    errs.extend(f"{where}: {e}" for e in validate(media["schema"], body_json, spec))
                if _media_base(content_type) == "application/problem+json" and \
                        isinstance(body_json, dict) and "status" in body_json and \
                        not json_equal(body_json["status"], status):
                    errs.append(f"{where}: problem status {body_json['status']!r} is not "
                                f"the HTTP status {status}")

    if headers is not None:
        items = headers.items() if hasattr(headers, "items") else headers
        got = {}
        for k, v in items:
            got.setdefault(k.lower(), v)
        for name, h in (resp.get("headers") or {}).items():
            try:
                h = _deref(spec, h)
            except KeyError as e:
                errs.append(f"{where}: {e.args[0]}")
                continue
            value = got.get(name.lower())
            if value is None:
                if h.get("required"):
                    errs.append(f"{where}: missing header {name}")
                continue
            errs.extend(f"{where}: {e}" for e in _header_value_errors(spec, name, h, value))
    return errs


# ----------------------------------------------------------------------------------------
# unit tests (python3 tests/api/schema.py)

def _selftest():
    results = {"passed": 0, "failed": 0}

    def check(name, cond, detail=""):
        if cond:
            results["passed"] += 1
        else:
            results["failed"] += 1
            print(f"FAIL {name} {detail}")

    def eq(name, got, want):
        check(name, json_equal(got, want) and _same_types(got, want),
              f"\n  got  {got!r}\n  want {want!r}")

    def raises(name, text, fragment):
        try:
            load_yaml(text)
        except YamlError as e:
            check(name, fragment in str(e), f"(message {e})")
            return
        check(name, False, "(no error)")

    # --- YAML: scalars
    eq("yaml scalars", load_yaml(
        "a: 1\nb: -2\nc: 1.5\nd: 1e-3\ne: true\nf: false\ng: null\nh: ~\ni:\n"
        "j: hello world\nk: '1'\nl: \"x\\ty\\u00e9\"\nm: 'it''s'\nn: .inf\no: 0x1f\n"
        "p: 3.1.0\nq: \"#/components/schemas/A\"\nr: a:b\ns: http://x/y\n"),
       {"a": 1, "b": -2, "c": 1.5, "d": 0.001, "e": True, "f": False, "g": None, "h": None,
        "i": None, "j": "hello world", "k": "1", "l": "x\ty\u00e9", "m": "it's",
        "n": math.inf, "o": 31, "p": "3.1.0", "q": "#/components/schemas/A", "r": "a:b",
        "s": "http://x/y"})
    eq("yaml int keys stay ints, quoted keys strings", load_yaml("200: a\n'201': b\n"),
       {200: "a", "201": "b"})
    # --- YAML: nesting
    eq("yaml nested", load_yaml(
        "# comment\nroot:\n  child:\n    leaf: 1 # trailing\n  list:\n    - a\n    - b\n"
        "  same_col:\n  - x\n  - y\n  items:\n    - name: p\n      type: integer\n"
        "    - name: q\n      nested:\n        - - 1\n          - 2\n"),
       {"root": {"child": {"leaf": 1}, "list": ["a", "b"], "same_col": ["x", "y"],
                 "items": [{"name": "p", "type": "integer"},
                           {"name": "q", "nested": [[1, 2]]}]}})
    eq("yaml top-level sequence", load_yaml("- 1\n-\n  a: b\n- - c\n"),
       [1, {"a": "b"}, ["c"]])
    eq("yaml '---' start", load_yaml("---\na: 1\n"), {"a": 1})
    eq("yaml empty", load_yaml("\n# only a comment\n"), None)
    # --- YAML: flow collections
    eq("yaml flow", load_yaml(
        "a: [1, two, \"th,ree\", 'f]our']\nb: {}\nc: []\nd: {x: 1, 'y': [true, null]}\n"
        "e: [\n  a,\n  b,\n]\nf: [{bearer: []}]\n"),
       {"a": [1, "two", "th,ree", "f]our"], "b": {}, "c": [], "d": {"x": 1, "y": [True, None]},
        "e": ["a", "b"], "f": [{"bearer": []}]})
    # --- YAML: block scalars
    eq("yaml literal", load_yaml("a: |\n  line 1\n    indented\n  line 3\nb: 2\n"),
       {"a": "line 1\n  indented\nline 3\n", "b": 2})
    eq("yaml folded strip", load_yaml("a: >-\n  one\n  two\n\n  three\nb: x\n"),
       {"a": "one two\nthree", "b": "x"})
    eq("yaml folded keeps # inside", load_yaml("a: >-\n  x # not a comment\n"),
       {"a": "x # not a comment"})
    eq("yaml keep chomping", load_yaml("a: >+\n  x\n\n"), {"a": "x\n\n"})
    eq("yaml literal keep", load_yaml("a: |+\n  x\n\n\nb: 1\n"), {"a": "x\n\n\n", "b": 1})
    eq("yaml literal strip", load_yaml("- |-\n  a\n  b\n- c\n"), ["a\nb", "c"])
    eq("yaml hash inside quotes", load_yaml("a: 'x # y'\nb: \"#z\"\nc: x#y\n"),
       {"a": "x # y", "b": "#z", "c": "x#y"})
    # --- YAML: refusals
    raises("yaml anchor", "a: &x 1\n", "anchors")
    raises("yaml alias", "a: *x\n", "aliases")
    raises("yaml tag", "a: !!str 1\n", "tags")
    raises("yaml two documents", "a: 1\n---\nb: 2\n", "more than one document")
    raises("yaml duplicate key", "a: 1\na: 2\n", "duplicate key")
    raises("yaml plain with colon", "a: b: c\n", "cannot contain ': '")
    raises("yaml bad indentation", "a:\n    b: 1\n  c: 2\n", "indentation")
    raises("yaml tab", "a:\n\tb: 1\n", "tab")
    raises("yaml unterminated", "a: \"abc\n", "unterminated")
    raises("yaml complex key", "? a\n", "")
    raises("yaml line number", "a: 1\nb: 2\nc: &y 3\n", "line 3")

    # --- validator
    root = {"components": {"schemas": {
        "Id": {"type": "string", "pattern": "^[0-9a-f]{4}$"},
        "Thing": {"type": "object", "required": ["id", "n"], "additionalProperties": False,
                  "properties": {"id": {"$ref": "#/components/schemas/Id"},
                                 "n": {"type": "integer", "minimum": 0, "maximum": 10},
                                 "tag": {"type": ["string", "null"], "enum": ["a", "b", None]},
                                 "v": {"type": "array", "items": {"type": "number"},
                                       "minItems": 3, "maxItems": 3},
                                 "k": {"const": "fixed"}}}}}}
    ref = {"$ref": "#/components/schemas/Thing"}
    good = {"id": "00af", "n": 3, "tag": None, "v": [0, 1.5, -2], "k": "fixed"}
    eq("validate good", validate(ref, good, root), [])
    eq("validate integer-valued float", validate(ref, dict(good, n=3.0), root), [])

    def fails(name, schema, value, fragment, r=None):
        e = validate(schema, value, r)
        check(name, e and any(fragment in s for s in e), f"(errors {e})")

    fails("validate missing", ref, {"id": "00af"}, "missing required member 'n'", root)
    fails("validate extra", ref, dict(good, zz=1), "unexpected member 'zz'", root)
    fails("validate pattern", ref, dict(good, id="XYZ1"), "does not match", root)
    fails("validate type", ref, dict(good, n="3"), "expected integer, got string", root)
    fails("validate bool is not integer", ref, dict(good, n=True), "expected integer", root)
    fails("validate non-integral", ref, dict(good, n=2.5), "expected integer", root)
    fails("validate maximum", ref, dict(good, n=11), "maximum", root)
    fails("validate minimum", ref, dict(good, n=-1), "minimum", root)
    fails("validate enum", ref, dict(good, tag="c"), "not one of", root)
    fails("validate minItems", ref, dict(good, v=[1, 2]), "fewer than 3", root)
    fails("validate maxItems", ref, dict(good, v=[1, 2, 3, 4]), "more than 3", root)
    fails("validate items", ref, dict(good, v=[1, None, 3]), "$.v[1]: expected number", root)
    fails("validate const", ref, dict(good, k="other"), "is not", root)
    fails("validate bad ref", {"$ref": "#/components/schemas/Nope"}, 1, "unresolvable", root)
    eq("validate type list with null", validate({"type": ["integer", "null"]}, None), [])
    fails("validate type list", {"type": ["integer", "null"]}, "x", "expected integer or null")
    eq("validate const true vs 1", validate({"const": True}, True), [])
    fails("validate const true is not 1", {"const": True}, 1, "is not")
    fails("validate enum 1 is not true", {"enum": [1]}, True, "not one of")
    one = {"oneOf": [{"type": "integer"}, {"type": "number", "minimum": 0}]}
    eq("validate oneOf one branch", validate(one, 1.5), [])
    eq("validate oneOf other branch", validate(one, -2), [])
    fails("validate oneOf two branches", one, 2, "more than one of oneOf")
    fails("validate oneOf none", one, "x", "none of oneOf")
    anyof = {"anyOf": [{"type": "string"}, {"type": "null"}]}
    eq("validate anyOf", validate(anyof, None), [])
    fails("validate anyOf none", anyof, 3, "none of anyOf")
    allof = {"allOf": [{"required": ["a"]}, {"properties": {"a": {"enum": [1, 2]}}}]}
    eq("validate allOf", validate(allof, {"a": 2}), [])
    fails("validate allOf", allof, {"a": 3}, "not one of")
    fails("validate not", {"not": {"type": "null"}}, None, "must not match")
    eq("validate additionalProperties schema",
       validate({"additionalProperties": {"type": ["number", "string", "null"]}},
                {"a": 1, "b": "x", "c": None}), [])
    fails("validate additionalProperties schema", {"additionalProperties": {"type": "number"}},
          {"a": True}, "$.a: expected number")
    eq("validate boolean schema true", validate(True, {"x": 1}), [])
    fails("validate exclusiveMinimum", {"exclusiveMinimum": 0}, 0, "not more than")
    fails("validate uniqueItems", {"uniqueItems": True}, [1, 2, 1.0], "duplicate")
    fails("validate maxLength", {"maxLength": 2}, "abc", "longer")
    mesh_schema = {"x-meshd-invariant": "json-mesh"}
    good_mesh = {"vertex_count": 3, "face_count": 1, "vertices": [0] * 9, "faces": [0, 1, 2],
                 "fields": {"n": {"dims": 3, "data": [0] * 9}}}
    eq("invariant json-mesh good", validate(mesh_schema, good_mesh), [])
    fails("invariant json-mesh vertices", mesh_schema, dict(good_mesh, vertices=[0] * 8),
          "has 8 numbers, expected 9")
    fails("invariant json-mesh face index", mesh_schema, dict(good_mesh, faces=[0, 1, 3]),
          "outside [0, 3)")
    fails("invariant json-mesh field", mesh_schema,
          dict(good_mesh, fields={"n": {"dims": 1, "data": [0] * 9}}), "expected dims x vertex_count = 3")
    fails("invariant job", {"x-meshd-invariant": ["job"]},
          {"created_at": "2026-01-01T00:00:01.000Z", "started_at": "2026-01-01T00:00:00.000Z"},
          "is after")
    param_schema = {"x-meshd-invariant": "operation-param"}
    eq("invariant param good", validate(param_schema, {"default": 2, "minimum": 1, "maximum": 4}), [])
    fails("invariant param range", param_schema, {"default": 5, "minimum": 1, "maximum": 4},
          "more than the maximum")
    fails("invariant param enum", param_schema, {"default": "x", "enum": ["a", "b"]},
          "not one of its choices")
    fails("invariant unknown", {"x-meshd-invariant": "nope"}, 1, "unknown x-meshd-invariant")
    eq("json_equal", [json_equal(1, 1.0), json_equal(True, 1), json_equal({"a": [1]}, {"a": [1.0]}),
                      json_equal("1", 1)], [True, False, True, False])

    # --- validate_response on a small document written in the subset
    spec = load_yaml(_SELFTEST_SPEC)
    eq("find_route literal", find_route(spec, "/v1/things"), "/v1/things")
    eq("find_route template", find_route(spec, "/v1/things/0123?x=1"), "/v1/things/{id}")
    eq("find_route bad id is no route", find_route(spec, "/v1/things/..%2F"), None)
    eq("find_route id pattern", find_route(spec, "/v1/things/01234"), None)
    eq("find_route unknown", find_route(spec, "/v1/nothing"), None)
    eq("find_route deeper unknown", find_route(spec, "/v1/things/0123/x"), None)
    vr = validate_response
    eq("response good", vr(spec, "GET", "/v1/things/{id}", 200, "application/json; charset=utf-8",
                           {"id": "0123", "n": 1}, {"Cache-Control": "no-store"}), [])
    eq("response good, headers not checked", vr(spec, "get", "/v1/things/{id}", 200,
                                                "application/json", {"id": "0123", "n": 1}), [])

    def rfails(name, fragment, *args, **kw):
        e = vr(spec, *args, **kw)
        check(name, e and any(fragment in s for s in e), f"(errors {e})")

    rfails("response body", "missing required member 'n'",
           "GET", "/v1/things/{id}", 200, "application/json", {"id": "0123"})
    rfails("response undocumented status", "status 418 is not documented",
           "GET", "/v1/things/{id}", 418, "application/json", {})
    rfails("response wrong media type", "is not one of",
           "GET", "/v1/things/{id}", 200, "text/html", None)
    rfails("response missing header", "missing header Cache-Control",
           "GET", "/v1/things/{id}", 200, "application/json", {"id": "0123", "n": 1}, headers={})
    rfails("response header schema", "header Cache-Control",
           "GET", "/v1/things/{id}", 200, "application/json", {"id": "0123", "n": 1},
           headers={"cache-control": "max-age=1"})
    problem = {"type": "urn:x:not-found", "title": "No such thing", "status": 404, "detail": "d"}
    eq("response problem", vr(spec, "GET", "/v1/things/{id}", 404, "application/problem+json",
                              problem), [])
    rfails("response problem status mismatch", "is not the HTTP status",
           "GET", "/v1/things/{id}", 404, "application/problem+json", dict(problem, status=400))
    rfails("response problem type", "not one of",
           "GET", "/v1/things/{id}", 404, "application/problem+json", dict(problem, type="urn:x:y"))
    eq("response 202 with integer header", vr(spec, "POST", "/v1/things", 202, None, None,
                                              {"Retry-After": "5"}), [])
    rfails("response integer header", "not a number",
           "POST", "/v1/things", 202, None, None, headers=[("retry-after", "soon")])
    rfails("response integer header minimum", "less than the minimum",
           "POST", "/v1/things", 202, None, None, headers=[("Retry-After", "0")])
    rfails("response body where none documented", "no body",
           "POST", "/v1/things", 202, "application/json", {"a": 1})
    eq("response text media params", vr(spec, "GET", "/v1/things", 200,
                                        "text/plain; version=0.0.4; charset=utf-8", None), [])
    rfails("response text media param missing", "is not one of",
           "GET", "/v1/things", 200, "text/plain", None)
    eq("response 4XX range", vr(spec, "GET", "/v1/things", 499, None, None), [])
    eq("response 405 routing", vr(spec, "PUT", "/v1/things", 405, "application/problem+json",
                                  dict(problem, status=405)), [])
    rfails("response undocumented method", "no PUT on /v1/things",
           "PUT", "/v1/things", 200, "application/json", {})
    eq("response 401 for a method a secured route lacks",
       vr(spec, "PUT", "/v1/things", 401, "application/problem+json", dict(problem, status=401)), [])
    rfails("response 401 not on a public route", "answers 405",
           "PUT", "/v1/open", 401, "application/problem+json", dict(problem, status=401))
    eq("response HEAD like GET", vr(spec, "HEAD", "/v1/things/{id}", 200, "application/json",
                                    None, {"Cache-Control": "no-store"}), [])
    import email.message
    msg = email.message.Message()
    msg["Cache-Control"] = "no-store"
    eq("response headers as HTTPMessage", vr(spec, "GET", "/v1/things/{id}", 200,
                                             "application/json", {"id": "0123", "n": 1}, msg), [])
    eq("response unknown route 404", vr(spec, "GET", None, 404, "application/problem+json",
                                        problem), [])
    rfails("response unknown route not 404", "unknown route must answer 404",
           "GET", None, 200, "application/json", {})
    rfails("response unknown template", "not in the document", "GET", "/v1/x", 200, None, None)

    # --- the real document, when present: it loads, and agrees with PyYAML if installed
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    doc = os.path.join(here, "..", "..", "proto", "openapi.yaml")
    if os.path.exists(doc):
        try:
            real = load_spec(doc)
            check("proto/openapi.yaml loads", isinstance(real, dict))
        except YamlError as e:
            check("proto/openapi.yaml loads", False, str(e))
            real = None
        try:
            import yaml   # optional cross-check only; never required
        except ImportError:
            yaml = None
        if yaml is not None and real is not None:
            with open(doc, encoding="utf-8") as f:
                theirs = yaml.safe_load(f)
            check("proto/openapi.yaml: same as PyYAML reads it", _deep_same(real, theirs),
                  "(" + _first_difference(real, theirs) + ")")

    print(f"schema: {results['passed']} passed, {results['failed']} failed")
    return results["failed"] == 0


def _same_types(a, b):
    if isinstance(a, dict) and isinstance(b, dict):
        return all(type(k1) is type(k2) for k1, k2 in zip(sorted(a, key=str), sorted(b, key=str))) \
            and all(_same_types(a[k], b[k]) for k in a if k in b)
    if isinstance(a, list) and isinstance(b, list):
        return all(_same_types(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b)


def _deep_same(a, b):
    return _first_difference(a, b) == ""


def _first_difference(a, b, path="$"):
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} {_short(a)} vs {type(b).__name__} {_short(b)}"
    if isinstance(a, dict):
        if list(a) != list(b):
            return f"{path}: keys {list(a)[:8]} vs {list(b)[:8]}"
        for k in a:
            d = _first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return ""
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} items vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = _first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return ""
    if isinstance(a, float) and math.isnan(a) and math.isnan(b):
        return ""
    return "" if a == b else f"{path}: {_short(a)} vs {_short(b)}"


_SELFTEST_SPEC = """\
openapi: "3.1.0"
x-meshd-routing-responses:
  '405':
    description: no such method
    content:
      application/problem+json:
        schema:
          $ref: "#/components/schemas/Problem"
  '404':
    $ref: "#/components/responses/NotFound"
  '401':
    description: no token
    content:
      application/problem+json:
        schema:
          $ref: "#/components/schemas/Problem"
paths:
  /v1/things:
    get:
      responses:
        '200':
          description: metrics-like text
          content:
            "text/plain; version=0.0.4":
              schema:
                type: string
        4XX:
          description: any client error
    post:
      responses:
        '202':
          description: accepted
          headers:
            Retry-After:
              required: true
              schema:
                type: integer
                minimum: 1
  /v1/open:
    get:
      security: []
      responses:
        '200':
          description: no token needed
  "/v1/things/{id}":
    parameters:
      - name: id
        in: path
        required: true
        schema:
          type: string
          pattern: "^[0-9a-f]{4}$"
    get:
      responses:
        '200':
          description: the thing
          headers:
            Cache-Control:
              $ref: "#/components/headers/NoStore"
          content:
            application/json:
              schema:
                type: object
                required: [id, n]
                properties:
                  id: {type: string}
                  n: {type: integer}
        '404':
          $ref: "#/components/responses/NotFound"
components:
  headers:
    NoStore:
      required: true
      schema:
        const: no-store
  responses:
    NotFound:
      description: no such thing
      content:
        application/problem+json:
          schema:
            allOf:
              - $ref: "#/components/schemas/Problem"
              - properties:
                  type:
                    enum: ["urn:x:not-found"]
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail]
      properties:
        type: {type: string}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
"""

if __name__ == "__main__":
    sys.exit(0 if _selftest() else 1)
