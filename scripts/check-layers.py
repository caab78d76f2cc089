#!/usr/bin/env python3
"""Checks the layering of crates/sitstand-core/src (issue 27).

A module is the first path segment under src/ (`src/io/scenario/ddp.rs` is in
`io`, `src/outcome.rs` is `outcome`). An import of module B by module A is any
`crate::B` path in A's code (in `use` items, `use crate::{B::..}` groups and
paths written inline; comments are ignored, doc links too).

Four rules, and the script exits 1 when any is broken:
1. No cycle between modules: the import graph is a DAG, so every layer can be
   read alone, bottom up.
2. The low layers import nothing from the layers that describe scenes, methods,
   studies or reports: `io`, `model`, `dynamics`, `ocp`, `solvers` (and the
   other foundations listed in LOW) import none of HIGH.
3. The upper layers are ordered (UPPER): devices < problems < strategies <
   methods < studies < pipelines; none imports one above it.
4. No method imports another: the submodules of `methods` are peers.

Usage: scripts/check-layers.py [--graph] [src-dir]
(--graph prints every edge with the files that make it).
"""

import os
import re
import sys

# the foundations: they may import each other (without cycles), nothing above
LOW = [
    "error", "scalar", "math", "splines", "integrators", "sampling", "spatial",
    "spatial3d", "model", "papers", "dynamics", "planning", "ocp", "solvers", "io",
]
# what describes a scene, a method, a study, an outcome or a report
HIGH = [
    "scene", "devices", "problems", "strategies", "methods", "pipelines",
    "studies", "outcome", "output", "report", "control", "analysis", "fuzz",
]
# further imports a foundation must not make: io reads and validates, it builds
# no problem, plans nothing and runs no solver (issue 27)
ALSO_FORBIDDEN = {"io": ["ocp", "solvers", "planning"]}
# the upper layers in order: a scene's parts, the problems built from them, the
# strategies the methods share, the methods, the studies over methods, the entry
# point; each imports only what lies below it
UPPER = ["devices", "problems", "strategies", "methods", "studies", "pipelines"]
# modules whose submodules are peers that must not import each other: no method
# imports another (issue 27)
PEERS = ["methods"]


def modules(src):
    tops = set()
    for f in os.listdir(src):
        if f.endswith(".rs") and f != "lib.rs":
            tops.add(f[:-3])
        elif os.path.isdir(os.path.join(src, f)):
            tops.add(f)
    return tops


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def group_items(body):
    """The first segment of each item of a `{a::b, c, d::{e, f}}` group."""
    depth, cur, items = 0, "", []
    for c in body:
        if c == "{":
            depth += 1
        elif c == "}":
            depth -= 1
        if c == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += c
    items.append(cur)
    for it in items:
        m = re.match(r"\s*(\w+)", it)
        if m:
            yield m.group(1)


def edges(src):
    tops = modules(src)
    out = {}
    for dirpath, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            path = os.path.join(dirpath, f)
            rel = os.path.relpath(path, src)
            top = rel.split(os.sep)[0].removesuffix(".rs")
            if top == "lib":
                continue
            text = strip_comments(open(path, encoding="utf-8").read())
            found = set(re.findall(r"crate::(\w+)", text))
            for m in re.finditer(r"crate::\{(.*?)\};", text, flags=re.S):
                found.update(group_items(m.group(1)))
            for t in found:
                if t in tops and t != top:
                    out.setdefault(top, {}).setdefault(t, set()).add(rel)
    return tops, out


def peer_edges(src, parent):
    """Imports between the submodules of `parent` (`crate::parent::b`, or
    `super::b` from a file directly in `parent/`)."""
    root = os.path.join(src, parent)
    peers = {f.removesuffix(".rs") for f in os.listdir(root)
             if f != "mod.rs" and (f.endswith(".rs") or os.path.isdir(os.path.join(root, f)))}
    found = {}
    for dirpath, _, files in os.walk(root):
        for f in files:
            if not f.endswith(".rs") or (dirpath == root and f == "mod.rs"):
                continue
            path = os.path.join(dirpath, f)
            rel = os.path.relpath(path, root)
            me = rel.split(os.sep)[0].removesuffix(".rs")
            text = strip_comments(open(path, encoding="utf-8").read())
            names = set(re.findall(rf"crate::{parent}::(\w+)", text))
            if dirpath == root:
                names.update(re.findall(r"super::(\w+)", text))
            for b in names:
                if b in peers and b != me:
                    found.setdefault((me, b), []).append(os.path.join(parent, rel))
    return [(a, b, sorted(v)) for (a, b), v in sorted(found.items())]


def cycles(tops, out):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in out.get(v, {}):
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
                comps.append(sorted(comp))

    for v in sorted(tops):
        if v not in index:
            visit(v)
    return comps


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    src = args[0] if args else os.path.join(
        os.path.dirname(__file__), "..", "crates", "sitstand-core", "src")
    tops, out = edges(src)
    if "--graph" in sys.argv:
        for a in sorted(out):
            for b in sorted(out[a]):
                print(f"{a} -> {b}: {', '.join(sorted(out[a][b]))}")
    bad = False
    for comp in cycles(tops, out):
        bad = True
        print("cycle between modules: " + ", ".join(comp))
        for a in comp:
            for b in comp:
                if b in out.get(a, {}):
                    print(f"  {a} -> {b}: {', '.join(sorted(out[a][b]))}")
    for a in LOW:
        for b in HIGH + ALSO_FORBIDDEN.get(a, []):
            if b in out.get(a, {}):
                bad = True
                print(f"layer broken: {a} (a foundation) imports {b}: "
                      + ", ".join(sorted(out[a][b])))
    for i, a in enumerate(UPPER):
        for b in UPPER[i + 1:]:
            if b in out.get(a, {}):
                bad = True
                print(f"layer broken: {a} imports {b}, which lies above it: "
                      + ", ".join(sorted(out[a][b])))
    for parent in PEERS:
        for a, b, files in peer_edges(src, parent):
            bad = True
            print(f"{parent}::{a} imports its peer {parent}::{b}: " + ", ".join(files))
    unknown = sorted(t for t in tops if t not in LOW and t not in HIGH)
    if unknown:
        bad = True
        print("modules in no layer (add them to LOW or HIGH): " + ", ".join(unknown))
    if not bad:
        print(f"layers ok: {len(tops)} modules, no cycle, foundations import nothing above "
              "them, devices < problems < strategies < methods < studies < pipelines, "
              "no method imports another")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
