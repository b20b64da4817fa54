#!/usr/bin/env python3
"""Each met bundle's mesh (its standardised vertices, faces and face labels) midpoint-subdivided
LEVELS times (4^LEVELS faces a face, labels by parent), written in met's generic layout
(OUT_DIR/<stem>.obj + <stem>.txt). `read` parses a bundle with the standard library alone.
Usage: bundle_subdivide.py LEVELS OUT_DIR BUNDLE..."""
import json, os, struct, sys, array

def read(path):
    raw = open(path, "rb").read()
    h = struct.unpack("<Q", raw[:8])[0]
    head = json.loads(raw[8:8 + h]); data = raw[8 + h:]
    def get(name, code):
        a, b = head[name]["data_offsets"]; arr = array.array(code); arr.frombytes(data[a:b]); return arr, head[name]["shape"]
    v, vs = get("vertices", "f"); f, fs = get("faces", "q"); l, _ = get("labels", "q")
    verts = [tuple(v[3 * i:3 * i + 3]) for i in range(vs[0])]
    faces = [tuple(f[3 * i:3 * i + 3]) for i in range(fs[0])]
    return verts, faces, list(l[:fs[0]])

def subdivide(verts, faces, labels):
    verts = list(verts); mid = {}; nf = []; nl = []
    def m(a, b):
        k = (min(a, b), max(a, b))
        if k not in mid:
            p, q = verts[a], verts[b]; verts.append(tuple((p[i] + q[i]) / 2 for i in range(3))); mid[k] = len(verts) - 1
        return mid[k]
    for (a, b, c), l in zip(faces, labels):
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        nf += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]; nl += [l] * 4
    return verts, nf, nl

def main(step, argv):
    """argv = LEVELS OUT_DIR BUNDLE...: each bundle's mesh through `step` LEVELS times, written
    as OUT_DIR/<stem>.obj and <stem>.txt (one 0-based label a face)."""
    levels, out = int(argv[0]), argv[1]
    os.makedirs(out, exist_ok=True)
    for p in argv[2:]:
        v, f, l = read(p)
        for _ in range(levels):
            v, f, l = step(v, f, l)
        stem = os.path.basename(p)[:-len(".safetensors")]
        with open(os.path.join(out, stem + ".obj"), "w") as o:
            o.write("".join("v %.7f %.7f %.7f\n" % x for x in v))
            o.write("".join("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in f))
        with open(os.path.join(out, stem + ".txt"), "w") as o:
            o.write("".join("%d\n" % x for x in l))
    print(len(argv) - 2, "meshes,", len(f), "faces in the last")

if __name__ == "__main__":
    main(subdivide, sys.argv[1:])
