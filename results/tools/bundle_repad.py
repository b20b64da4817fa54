#!/usr/bin/env python3
"""Re-pad met bundles (safetensors) to N rows, so that bundles prepared with a smaller
--max-faces (which pads to it) batch with default ones: zero features and area, -1 neighbors,
cluster and labels, 0 valid; vertices, faces and metadata untouched.
Usage: bundle_repad.py N SRC_DIR DST_DIR (every *.safetensors under SRC_DIR)."""
import json, os, struct, sys

FILL = {"features": b"\0", "area": b"\0", "valid": b"\0",
        "neighbors": b"\xff", "cluster": b"\xff", "labels": b"\xff"}
SIZE = {"F32": 4, "I64": 8, "U8": 1}

def repad(src, dst, n_new):
    raw = open(src, "rb").read()
    hlen = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + hlen])
    data = raw[8 + hlen:]
    meta = header.pop("__metadata__", None)
    out, parts, off = {}, [], 0
    for name, t in sorted(header.items(), key=lambda kv: kv[1]["data_offsets"][0]):
        a, b = t["data_offsets"]
        blob = data[a:b]
        shape = list(t["shape"])
        if name in FILL:
            n_old = shape[0]
            assert n_old <= n_new, (src, name, n_old)
            row = SIZE[t["dtype"]] * (1 if len(shape) == 1 else shape[1])
            blob = blob + FILL[name] * (row * (n_new - n_old))
            shape[0] = n_new
        out[name] = {"dtype": t["dtype"], "shape": shape, "data_offsets": [off, off + len(blob)]}
        parts.append(blob)
        off += len(blob)
    if meta is not None:
        out["__metadata__"] = meta
    h = json.dumps(out, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(parts))
    os.replace(tmp, dst)

n, src_dir, dst_dir = int(sys.argv[1]), sys.argv[2], sys.argv[3]
count = 0
for root, _, files in os.walk(src_dir):
    for fn in files:
        if fn.endswith(".safetensors"):
            rel = os.path.relpath(os.path.join(root, fn), src_dir)
            os.makedirs(os.path.dirname(os.path.join(dst_dir, rel)), exist_ok=True)
            repad(os.path.join(root, fn), os.path.join(dst_dir, rel), n)
            count += 1
print(count, "bundles")
