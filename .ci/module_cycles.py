#!/usr/bin/env python3
"""Fail when a module of a crate imports another that imports it back, directly or round a
loop (issue 26), or when a source file is longer than the house allows.

For each crate given (its root file, lib.rs or main.rs), the module tree is read from the
`mod NAME;` declarations (modules under `#[cfg(test)]` are tests, not part of the house), and
every path a module names — `use crate::a::b`, `crate::a::b::f()`, `super::x`, `self::x`, a
child's name — is resolved to the module that defines it, following `pub use` re-exports. An
edge A -> B is "A uses something of B"; a module's own children and ancestors count like any
other module (a parent re-exporting a child that uses the parent is a loop). Comments and
strings are stripped first. Prints every loop (Tarjan's strongly connected components) and
every file over the limit, and exits 1 if there is any.

Usage: module_cycles.py [--max-lines N] CRATE_ROOT...
"""

import re
import sys
from pathlib import Path

MOD_DECL = re.compile(r"((?:#\[[^\]]*\]\s*)*)(?:pub(?:\([^)]*\))?\s+)?mod\s+([a-z_][a-z0-9_]*)\s*;")
USE_STMT = re.compile(r"\b(pub(?:\([^)]*\))?\s+)?use\s+([^;]+);", re.S)
PATH = re.compile(r"\b(crate|super|self|[a-z_][a-z0-9_]*)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")


def strip(text):
    """The code without comments, strings and char literals (lengths kept for nothing)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]):
            hashes = re.match(r'r(#*)"', text[i:]).group(1)
            end = text.find('"' + hashes, i + 2 + len(hashes))
            i = n if end < 0 else end + 1 + len(hashes)
            out.append('""')
        elif c == '"':
            i += 1
            while i < n and text[i] != '"':
                i += 2 if text[i] == "\\" else 1
            i += 1
            out.append('""')
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4]):
            i = text.index("'", i + 1 + (text[i + 1] == "\\")) + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def drop_inline_test_modules(code):
    """Remove `#[cfg(test)] mod NAME { ... }` blocks (tests are not part of the house)."""
    while True:
        m = re.search(r"#\[cfg\(test\)\]\s*(?:pub\s+)?mod\s+\w+\s*\{", code)
        if not m:
            return code
        depth, i = 1, m.end()
        while i < len(code) and depth:
            depth += {"{": 1, "}": -1}.get(code[i], 0)
            i += 1
        code = code[:m.start()] + code[i:]


class Crate:
    def __init__(self, root):
        self.root = Path(root)
        self.files = {}  # module path (tuple) -> file
        self.code = {}
        self.load((), self.root)

    def load(self, path, file):
        self.files[path] = file
        code = drop_inline_test_modules(strip(file.read_text()))
        self.code[path] = code
        is_dir_owner = file.name in ("lib.rs", "main.rs", "mod.rs")
        base = file.parent if is_dir_owner else file.parent / file.stem
        for m in MOD_DECL.finditer(code):
            attrs, name = m.group(1), m.group(2)
            if "cfg(test)" in attrs.replace(" ", ""):
                continue
            child = base / f"{name}.rs"
            if not child.exists():
                child = base / name / "mod.rs"
            if child.exists():
                self.load(path + (name,), child)

    def exports(self, module):
        """Names `module` re-exports with `pub use`: name -> the path it stands for."""
        out = {}
        for m in USE_STMT.finditer(self.code[module]):
            if not m.group(1):
                continue
            for full, alias in expand_use(m.group(2)):
                out[alias] = full
        return out

    def resolve(self, module, segments, depth=0):
        """The module that defines what `segments` (a path named in `module`) names."""
        if not segments or depth > 8:
            return None
        head, rest = segments[0], segments[1:]
        if head == "crate":
            at = ()
        elif head == "self":
            at = module
        elif head == "super":
            at = module[:-1] if module else None
        elif module + (head,) in self.files:
            at = module + (head,)
        else:
            return None  # another crate, std, or a local name
        if at is None:
            return None
        while rest and rest[0] == "super":
            at, rest = at[:-1], rest[1:]
        while rest and at + (rest[0],) in self.files:
            at, rest = at + (rest[0],), rest[1:]
        if rest:
            target = self.exports(at).get(rest[0])
            if target is not None:
                # A re-export stands for its target: another module, or another crate's item.
                return self.resolve(at, target.split("::"), depth + 1)
        return at

    def edges(self):
        out = {m: set() for m in self.files}
        for module, code in self.code.items():
            names = []
            for m in USE_STMT.finditer(code):
                names += [full for full, _ in expand_use(m.group(2))]
            body = USE_STMT.sub(" ", code)
            names += [m.group(1) + m.group(2) for m in PATH.finditer(body)]
            for name in names:
                target = self.resolve(module, name.split("::"))
                if target is not None and target != module:
                    out[module].add(target)
        return out


def expand_use(tree):
    """`a::{b, c::{d as e}}` -> [("a::b", "b"), ("a::c::d", "e")]."""
    tree = re.sub(r"\s+", "", tree)
    out = []

    def walk(prefix, t):
        parts, depth, cur = [], 0, ""
        for ch in t:
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
                continue
            depth += {"{": 1, "}": -1}.get(ch, 0)
            cur += ch
        parts.append(cur)
        for p in filter(None, parts):
            if "{" in p:
                head, inner = p.split("{", 1)
                walk(prefix + head, inner[:-1])
            else:
                full, _, alias = p.partition("as")
                full = prefix + full
                if full.endswith("::self"):
                    full = full[: -len("::self")]
                out.append((full, alias or full.split("::")[-1]))

    walk("", tree)
    return out


def cycles(edges):
    index, low, on, stack, found, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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
                found.append(comp)

    sys.setrecursionlimit(10000)
    for v in edges:
        if v not in index:
            visit(v)
    return found


def main(argv):
    max_lines = None
    if argv[:1] == ["--max-lines"]:
        max_lines, argv = int(argv[1]), argv[2:]
    bad = 0
    for root in argv:
        crate = Crate(root)
        name = "::".join
        for comp in cycles(crate.edges()):
            bad += 1
            members = ", ".join(name(("crate",) + m) for m in sorted(comp))
            print(f"{root}: modules import each other in a loop: {members}")
            e = crate.edges()
            for a in sorted(comp):
                for b in sorted(e[a] & set(comp)):
                    print(f"    {name(('crate',) + a)} -> {name(('crate',) + b)}")
        if max_lines:
            for f in crate.files.values():
                n = len(f.read_text().splitlines())
                if n > max_lines:
                    bad += 1
                    print(f"{f}: {n} lines (at most {max_lines}: one idea per file)")
        print(f"{root}: {len(crate.files)} modules checked")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
