#!/usr/bin/env python3
"""Find include cycles between the modules of engine/ and server/.

A module is a .h with its .c/.cc (server/jobs.h + server/jobs.c); module A depends on
module B when A's header or source has #include "B.h". A cycle means the modules cannot
be layered (http needs jobs and jobs needs http). Includes are resolved against the
including file's folder, then engine/ (the -I of the build); system headers and
generated ones (problems_json.h) are not modules and are skipped.

Usage: tools/include_cycles.py [DIR...]   (default: engine server)
Prints each cycle and exits 1 when there is one, else prints nothing and exits 0."""
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
SOURCES = ('.h', '.c', '.cc')


def modules(dirs):
    """{module: [files]} for every source under dirs (module = path without extension)."""
    mods = {}
    for top in dirs:
        for root, _, files in os.walk(top):
            for f in sorted(files):
                if f.endswith(SOURCES):
                    path = os.path.join(root, f)
                    mods.setdefault(os.path.splitext(path)[0], []).append(path)
    return mods


def graph(mods):
    edges = {m: set() for m in mods}
    for m, files in mods.items():
        for path in files:
            with open(path, encoding='utf-8', errors='replace') as fh:
                for inc in INCLUDE.findall(fh.read()):
                    for base in (os.path.dirname(path), 'engine'):
                        dep = os.path.splitext(os.path.normpath(os.path.join(base, inc)))[0]
                        if dep in mods:
                            if dep != m:
                                edges[m].add(dep)
                            break
    return edges


def cycles(edges):
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def main():
    dirs = sys.argv[1:] or ['engine', 'server']
    edges = graph(modules(dirs))
    found = cycles(edges)
    for comp in found:
        inside = set(comp)
        links = ['%s -> %s' % (a, b) for a in comp for b in sorted(edges[a]) if b in inside]
        print('include cycle among %s: %s' % (', '.join(comp), '; '.join(links)))
    return 1 if found else 0


if __name__ == '__main__':
    sys.exit(main())
