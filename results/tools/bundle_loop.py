#!/usr/bin/env python3
"""Loop subdivision (smooth, 4x the faces a level) of each met bundle's mesh, each new face
labelled as its parent, written in met's generic layout (OUT_DIR/<stem>.obj + <stem>.txt): a
stand-in for a dense scan of the same body, which `met prep` (or `met predict`) then
re-tessellates with its edge collapse (results/human_seg/tessellation_validation.txt).
Plain Python (no numpy): results/run.sh calls it; met itself does not need it.
Usage: bundle_loop.py LEVELS OUT_DIR BUNDLE..."""
import os, sys
sys.path.insert(0, os.path.dirname(__file__))
from bundle_subdivide import main  # noqa

def loop(verts, faces, labels):
    edge_opp = {}
    nbrs = [set() for _ in verts]
    for a, b, c in faces:
        for u, v, w in ((a, b, c), (b, c, a), (c, a, b)):
            edge_opp.setdefault((min(u, v), max(u, v)), []).append(w)
            nbrs[u].add(v); nbrs[v].add(u)
    boundary = set()
    for (u, v), opp in edge_opp.items():
        if len(opp) != 2:
            boundary.add(u); boundary.add(v)
    new = []
    for i, p in enumerate(verts):
        n = len(nbrs[i])
        if i in boundary or n < 3:
            new.append(p); continue
        beta = 3 / 16 if n == 3 else 3 / (8 * n)
        s = [sum(verts[j][k] for j in nbrs[i]) for k in range(3)]
        new.append(tuple((1 - n * beta) * p[k] + beta * s[k] for k in range(3)))
    mid = {}
    for (u, v), opp in edge_opp.items():
        if len(opp) == 2:
            c, d = opp
            q = tuple(3 / 8 * (verts[u][k] + verts[v][k]) + 1 / 8 * (verts[c][k] + verts[d][k]) for k in range(3))
        else:
            q = tuple((verts[u][k] + verts[v][k]) / 2 for k in range(3))
        new.append(q); mid[(u, v)] = len(new) - 1
    m = lambda u, v: mid[(min(u, v), max(u, v))]
    nf, nl = [], []
    for (a, b, c), l in zip(faces, labels):
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        nf += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]; nl += [l] * 4
    return new, nf, nl

if __name__ == "__main__":
    main(loop, sys.argv[1:])
