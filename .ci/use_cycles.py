#!/usr/bin/env python3
"""Finds circular `use` between the files of each crate (issue 26): a file that names an
item of another file of its crate (`use crate::a::b`, `use super::x`, `self::`, or such a
path inline) depends on it; `mod x;` alone is no dependency. Prints each cycle and exits 1
when there is one. Module paths are resolved to the deepest file that exists."""
import re
import sys
from pathlib import Path

root = Path(sys.argv[1] if len(sys.argv) > 1 else ".")


def crates():
    for toml in root.rglob("Cargo.toml"):
        if any(p in ("target", "fuzz", ".git") for p in toml.parts):
            continue
        src = toml.parent / "src"
        if src.is_dir():
            yield src


def module_of(src: Path, f: Path) -> tuple:
    rel = f.relative_to(src).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    if parts[:1] == ["bin"]:
        return None
    return tuple(parts)


def strip_comments(text: str) -> str:
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r'"(\\.|[^"\\])*"', '""', text)
    return text


cycles = []
for src in crates():
    files = {}
    for f in src.rglob("*.rs"):
        m = module_of(src, f)
        if m is not None:
            files[m] = f
    graph = {m: set() for m in files}
    for m, f in files.items():
        text = strip_comments(f.read_text())
        # an inline `#[cfg(test)] mod tests { ... }` is the file's tests, not its library code
        text = re.sub(r"#\[cfg\(test\)\]\s*mod\s+tests\s*\{.*", "", text, flags=re.S)
        for path in re.findall(r"\b((?:crate|super|self)(?:::(?:\w+|\{|\*))+)", text):
            path = path.replace("::{", "").replace("::*", "")
            segs = path.split("::")
            if segs[0] == "crate":
                base = ()
            elif segs[0] == "self":
                base = m
            else:  # super::super::x: one module up per `super`
                base = m[: max(len(m) - segs.count("super"), 0)]
            rest = [s for s in segs[1:] if s != "super"]
            # `{` groups: take only the leading plain segments
            target = base
            for s in rest:
                if (target + (s,)) in files:
                    target = target + (s,)
                else:
                    break
            if target != m and target in files:
                graph[m].add(target)
    # strongly connected components (Tarjan): each one of more than one file is a circle
    index, low, on, st, counter = {}, {}, set(), [], [0]

    def strong(u):
        index[u] = low[u] = counter[0]
        counter[0] += 1
        st.append(u)
        on.add(u)
        for v in sorted(graph[u]):
            if v not in index:
                strong(v)
                low[u] = min(low[u], low[v])
            elif v in on:
                low[u] = min(low[u], index[v])
        if low[u] == index[u]:
            comp = []
            while True:
                w = st.pop()
                on.discard(w)
                comp.append(w)
                if w == u:
                    break
            if len(comp) > 1:
                cycles.append((src, sorted(comp)))

    sys.setrecursionlimit(10000)
    for u in sorted(graph):
        if u not in index:
            strong(u)

for src, cyc in cycles:
    names = " <-> ".join(str(Path(*c)) if c else "lib" for c in cyc)
    print(f"{src.parent}: files that use each other: {names}")
if cycles:
    sys.exit(1)
print(f"no circular use between files ({sum(1 for _ in crates())} crates)")
