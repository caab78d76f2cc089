#!/usr/bin/env python3
"""Lists every function in crates/*/src longer than a limit (default 100 lines),
and every file longer than 800 lines (issue 27).

A function is counted as the whole `fn` item, from the line holding `fn` to the
line holding its closing brace, both included. Comments, strings and character
literals are blanked before braces are matched, so a `{` in a doc comment or a
format string does not shift the count. Functions inside an `impl` are named
`Type::name`. Exits 1 when any function is over the limit, so CI can run it.

Usage: scripts/long-functions.py [--limit N] [--file-limit N] [--all] [path ...]
(default paths: crates/*/src; --all lists every function, longest first).
"""

import argparse
import pathlib
import re
import sys


def blank(src: str) -> str:
    """The source with comments, strings and char literals replaced by spaces
    (newlines kept, so line numbers still hold)."""
    out = []
    i, n = 0, len(src)

    def keep_lines(text):
        return "".join(c if c == "\n" else " " for c in text)

    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            out.append(keep_lines(src[i:j]))
            i = j
        elif src.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if src.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif src.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append(keep_lines(src[i:j]))
            i = j
        elif (m := re.compile(r'b?r(#*)"').match(src, i)) and (
            i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")
        ):
            close = '"' + m.group(1)
            j = src.find(close, m.end())
            j = n if j < 0 else j + len(close)
            out.append(keep_lines(src[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            out.append(keep_lines(src[i : j + 1]))
            i = j + 1
        elif c == "'":
            # A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            m = re.compile(r"'(\\u\{[0-9a-fA-F]+\}|\\.|[^\\'])'").match(src, i)
            if m:
                out.append(" " * (m.end() - i))
                i = m.end()
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def matching(code: str, open_at: int) -> int:
    """Index of the brace closing the one at `open_at`."""
    depth = 0
    for j in range(open_at, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def body_open(code: str, start: int):
    """Index of the `{` opening the item body after `start`, or None when a `;`
    comes first (a trait method or extern declaration without a body)."""
    depth = 0  # parentheses, brackets and angle-free nesting of the signature
    for j in range(start, len(code)):
        c = code[j]
        if c in "([":
            depth += 1
        elif c in ")]":
            depth -= 1
        elif depth == 0 and c == ";":
            return None
        elif depth == 0 and c == "{":
            return j
    return None


FN = re.compile(r"\bfn\s+([A-Za-z_][A-Za-z0-9_]*)")
IMPL = re.compile(r"\bimpl\b")


def impl_name(header: str) -> str:
    """The self type of an `impl` header: `impl<T> Tr<T> for Foo<T>` gives Foo."""
    header = re.sub(r"^impl\s*", "", header.strip())
    if header.startswith("<"):  # skip the impl's own generics
        depth = 0
        for k, c in enumerate(header):
            depth += c == "<"
            depth -= c == ">"
            if depth == 0:
                header = header[k + 1 :]
                break
    header = re.split(r"\bwhere\b", header)[0]
    header = re.split(r"\bfor\b", header)[-1].strip()
    m = re.match(r"[&\w:]+", header)
    return m.group(0).split("::")[-1] if m else "?"


def functions(path: pathlib.Path):
    """(line, name, length in lines) for every function with a body in a file."""
    code = blank(path.read_text())
    line_at = lambda k: code.count("\n", 0, k) + 1  # noqa: E731
    impls = []
    for m in IMPL.finditer(code):
        ob = body_open(code, m.end())
        if ob is not None:
            impls.append((ob, matching(code, ob), impl_name(code[m.start() : ob])))
    for m in FN.finditer(code):
        ob = body_open(code, m.end())
        if ob is None:
            continue
        close = matching(code, ob)
        first, last = line_at(m.start()), line_at(close)
        owner = [name for (a, b, name) in impls if a < m.start() < b]
        name = f"{owner[-1]}::{m.group(1)}" if owner else m.group(1)
        yield first, name, last - first + 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=int, default=100)
    ap.add_argument(
        "--file-limit", type=int, default=800, help="longest file allowed (lines)"
    )
    ap.add_argument("--all", action="store_true", help="list every function")
    ap.add_argument("paths", nargs="*")
    args = ap.parse_args()
    root = pathlib.Path(__file__).resolve().parent.parent
    paths = [pathlib.Path(p) for p in args.paths] or sorted(root.glob("crates/*/src"))
    files = []
    for p in paths:
        files += sorted(p.rglob("*.rs")) if p.is_dir() else [p]
    rows = []
    for f in files:
        rel = f.resolve().relative_to(root) if f.resolve().is_relative_to(root) else f
        for line, name, length in functions(f):
            rows.append((length, f"{rel}:{line}", name))
    rows.sort(key=lambda r: (-r[0], r[1]))
    over = [r for r in rows if r[0] > args.limit]
    for length, where, name in rows if args.all else over:
        print(f"{length:5d}  {where}  {name}")
    long_files = []
    for f in files:
        n = len(f.read_text(encoding="utf-8").splitlines())
        if n > args.file_limit:
            rel = f.resolve().relative_to(root) if f.resolve().is_relative_to(root) else f
            long_files.append((n, rel))
    for n, rel in sorted(long_files, reverse=True):
        print(f"{n:5d}  {rel}  (file)")
    if not args.all:
        print(f"{len(over)} function(s) over {args.limit} lines and "
              f"{len(long_files)} file(s) over {args.file_limit} lines in {len(files)} files")
    return 1 if over or long_files else 0


if __name__ == "__main__":
    sys.exit(main())
