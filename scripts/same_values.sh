#!/usr/bin/env bash
# Runs the fixture pipeline with two `met` binaries (e.g. before and after a refactor) and
# says whether they give the same values: prep bundles (every tensor, byte for byte), a short
# training run (dropout and augmentation off, one thread: deterministic), eval JSON (minus
# timings) and predict's labels.json/probabilities.
#
#   scripts/same_values.sh OLD_MET NEW_MET [SET]     SET: a fixtures/meshcnn set (coseg_vases)
set -euo pipefail
old=$1 new=$2 set=${3:-coseg_vases}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export CANDLE_NUM_THREADS=1 RAYON_NUM_THREADS=1
mesh=$(ls "$root/fixtures/meshcnn/$set/test/"*.obj | head -1)
for who in old new; do
  met=${!who}
  d=$work/$who
  "$met" prep "$root/fixtures/meshcnn/$set" -o "$d/prep" >/dev/null 2>&1
  "$met" train --data "$d/prep" --out "$d/run" --epochs 2 --batch-size 2 --micro-batch 1 \
    --lr 5e-4 --seed 3 --no-augment --config '{"dropout": 0.0}' -j 1 >/dev/null 2>&1 ||
  "$met" train --data "$d/prep" --out "$d/run" --epochs 2 --batch-size 2 --micro-batch 1 \
    --lr 5e-4 --seed 3 --no-augment --config '{"dropout": 0.0}' >/dev/null 2>&1
  "$met" eval --data "$d/prep" --model "$d/run" 2>/dev/null |
    python3 -c 'import json,sys; d=json.load(sys.stdin); d.pop("meshes_per_second",None); [d.pop(k,None) for k in ("model","data")]; print(json.dumps(d,sort_keys=True))' > "$d/eval.json"
  "$met" predict "$mesh" --model "$d/run" -o "$d/labels.json" --probabilities >/dev/null 2>&1
  cut -d, -f1-3 "$d/run/metrics.jsonl" > "$d/losses.txt"
done
status=0
same() { if cmp -s "$1" "$2"; then echo "same: $3"; else echo "DIFFERENT: $3"; status=1; fi; }
for b in $(cd "$work/old/prep" && find . -name '*.safetensors' | sort); do
  same "$work/old/prep/$b" "$work/new/prep/$b" "bundle $b"
done
same "$work/old/losses.txt" "$work/new/losses.txt" "training losses (metrics.jsonl epoch, step, train_loss)"
same "$work/old/run/best/model.safetensors" "$work/new/run/best/model.safetensors" "trained weights"
same "$work/old/eval.json" "$work/new/eval.json" "eval JSON"
same "$work/old/labels.json" "$work/new/labels.json" "predict labels.json with probabilities"
exit $status
