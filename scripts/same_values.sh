#!/usr/bin/env bash
# Runs the fixture pipeline with two `met` binaries (e.g. before and after a refactor) and
# says whether they give the same values: prep bundles (byte for byte), and to 1e-4 relative a
# short training run (dropout and augmentation off: deterministic), the eval JSON of the
# trained model (minus timings) and predict's labels.json with probabilities.
#
#   scripts/same_values.sh OLD_MET NEW_MET [SET]     SET: a fixtures/meshcnn set (coseg_vases)
set -euo pipefail
old=$1 new=$2 set=${3:-coseg_vases}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export CANDLE_NUM_THREADS=1 RAYON_NUM_THREADS=1
mesh=$(ls "$root/fixtures/meshcnn/$set/test/"*.obj | head -1)
echo '{"dropout": 0.0}' > "$work/no_dropout.json"
for who in old new; do
  met=${!who}
  d=$work/$who
  "$met" prep "$root/fixtures/meshcnn/$set" -o "$d/prep" >/dev/null 2>&1
  # (a binary from before mesh-parallel training has no -j)
  jobs=(); "$met" train --help | grep -q -- '--jobs' && jobs=(-j 1)
  "$met" train --data "$d/prep" --out "$d/run" --epochs 2 --batch-size 2 --micro-batch 1 \
    --lr 5e-4 --seed 3 --no-augment --config "$work/no_dropout.json" "${jobs[@]}" >/dev/null 2>&1
  "$met" eval --data "$d/prep" --model "$d/run" 2>/dev/null |
    python3 -c 'import json,sys; d=json.load(sys.stdin); d.pop("meshes_per_second",None); [d.pop(k,None) for k in ("model","data")]; print(json.dumps(d,sort_keys=True))' > "$d/eval.json"
  "$met" predict "$mesh" --model "$d/run" -o "$d/labels.json" --probabilities >/dev/null 2>&1
done
status=0
same() { if cmp -s "$1" "$2"; then echo "same: $3"; else echo "DIFFERENT: $3"; status=1; fi; }
# Bundles: every tensor byte for byte and the metadata as a map (safetensors writes the
# metadata map in hash order, so the files themselves differ run to run).
python3 - "$work" <<'PY' || status=1
import json, struct, sys, pathlib
work = pathlib.Path(sys.argv[1])
def load(p):
    b = p.read_bytes(); n = struct.unpack("<Q", b[:8])[0]; h = json.loads(b[8:8 + n])
    meta = h.pop("__metadata__", {})
    return meta, {k: (v["dtype"], v["shape"], b[8 + n + v["data_offsets"][0]:8 + n + v["data_offsets"][1]]) for k, v in h.items()}
ok = True
for p in sorted((work / "old/prep").rglob("*.safetensors")):
    rel = p.relative_to(work / "old/prep")
    same = load(p) == load(work / "new/prep" / rel)
    ok &= same
    print(f"{'same' if same else 'DIFFERENT'}: bundle {rel}")
sys.exit(0 if ok else 1)
PY
# Training, eval and predict go through float sums whose order may change (fused kernels,
# mesh-parallel gradient sums): compared as numbers, to 1e-4 relative.
python3 - "$work" <<'PY' || status=1
import json, sys
work = sys.argv[1]
def leaves(x, path=""):
    if isinstance(x, dict):
        for k in sorted(x): yield from leaves(x[k], f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x): yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, x
def compare(what, a, b, tol=1e-4):
    la, lb = list(leaves(a)), list(leaves(b))
    if [p for p, _ in la] != [p for p, _ in lb]:
        print(f"DIFFERENT: {what} (structure)"); return False
    worst = 0.0
    for (p, x), (_, y) in zip(la, lb):
        if isinstance(x, (int, float)) and isinstance(y, (int, float)) and not isinstance(x, bool):
            worst = max(worst, abs(x - y) / max(1.0, abs(x), abs(y)))
        elif x != y:
            print(f"DIFFERENT: {what} at {p}: {x!r} vs {y!r}"); return False
    ok = worst <= tol
    print(f"{'same' if ok else 'DIFFERENT'}: {what} (largest relative difference {worst:.2e})")
    return ok
def lines(p): return [json.loads(l) for l in open(p)]
def losses(p): return [{k: m[k] for k in ("epoch", "step", "train_loss", "train_accuracy")} for m in lines(p)]
ok = compare("training losses and accuracies per epoch", losses(f"{work}/old/run/metrics.jsonl"), losses(f"{work}/new/run/metrics.jsonl"))
ok &= compare("eval JSON", json.load(open(f"{work}/old/eval.json")), json.load(open(f"{work}/new/eval.json")))
ok &= compare("predict labels.json with probabilities", json.load(open(f"{work}/old/labels.json")), json.load(open(f"{work}/new/labels.json")))
sys.exit(0 if ok else 1)
PY
exit $status
