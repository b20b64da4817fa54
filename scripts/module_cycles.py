#!/usr/bin/env python3
"""Module dependency check: which top-level modules of src/ refer to which (`crate::X` paths,
`use crate::{X, ..}` lists and `super::` from a submodule do not cross top-level modules), and
whether any two depend on each other, directly or through others. Exit 1 on a cycle.

    python3 scripts/module_cycles.py          # prints the graph in dependency order
"""
import os, re, sys

SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")


def top_modules():
    mods = {}
    for name in os.listdir(SRC):
        path = os.path.join(SRC, name)
        if name.endswith(".rs") and name != "lib.rs":
            mods[name[:-3]] = [path]
        elif os.path.isdir(path):
            mods[name] = [os.path.join(dp, f) for dp, _, fs in os.walk(path) for f in fs if f.endswith(".rs")]
    return mods


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def deps(files, names):
    out = set()
    for f in files:
        text = strip_comments(open(f).read())
        out |= set(re.findall(r"\bcrate::(\w+)", text))
        for group in re.findall(r"\bcrate::\{([^}]*)\}", text):
            out |= {w.split("::")[0].strip() for w in group.split(",")}
    return {d for d in out if d in names}


def main():
    mods = top_modules()
    graph = {m: sorted(deps(fs, mods) - {m}) for m, fs in mods.items()}
    order, state, cycles = [], {}, []

    def visit(m, stack):
        if state.get(m) == 2:
            return
        if state.get(m) == 1:
            cycles.append(stack[stack.index(m):] + [m])
            return
        state[m] = 1
        for d in graph[m]:
            visit(d, stack + [m])
        state[m] = 2
        order.append(m)

    for m in sorted(graph):
        visit(m, [])
    for m in order:
        print(f"{m:10s} -> {', '.join(graph[m]) or '-'}")
    if cycles:
        for c in cycles:
            print("cycle: " + " -> ".join(c), file=sys.stderr)
        return 1
    print(f"{len(graph)} modules, no cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main())
