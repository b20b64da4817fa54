#!/usr/bin/env bash
# Reproduces every row of the README's results table and the four built-in models, with the
# exact commands that made them (release build; one thread per run, as they were trained).
#
#   results/run.sh [DATA] [WORK]     DATA: the MeshCNN sets (default ../shared/data)
#                                    WORK: prepared data and run folders (default ./work)
#
# The training commands are the runs as they happened, interruptions included: chairs and
# human were stopped, resumed once with the defaults of an earlier `met` (--lr 5e-5, batch 12:
# `--resume` did not yet keep the run's own values) and resumed again with the run's values.
# `--stop-at` replays each stop exactly. Every choice (preset, rotation, lr, epochs) was fixed
# before training or read off the validation split; the test split was scored once at the end.
set -euo pipefail
DATA=${1:-../shared/data}
WORK=${2:-work}
MET=${MET:-target/release/met}
export CANDLE_NUM_THREADS=1 RAYON_NUM_THREADS=1
cargo build --release
mkdir -p "$WORK"

train() { # set, then flags
  local set=$1; shift
  "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/$set" "$@"
}
base=(--preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed 0)

for set in coseg_chairs coseg_vases coseg_aliens human_seg; do
  "$MET" prep "$DATA/$set" -o "$WORK/prep/$set"
done

train coseg_chairs "${base[@]}" --rotate up --epochs 25 --stop-at 6
train coseg_chairs --resume --epochs 20 --lr 5e-5 --batch-size 12 --micro-batch 2 --stop-at 10
train coseg_chairs --resume --epochs 18 --lr 5e-4 --batch-size 4 --micro-batch 2

train coseg_vases "${base[@]}" --rotate up --epochs 15

train coseg_aliens "${base[@]}" --rotate up --epochs 18

train human_seg "${base[@]}" --rotate so3 --epochs 30 --stop-at 3
train human_seg --resume --epochs 20 --lr 5e-5 --batch-size 12 --micro-batch 2 --stop-at 5
train human_seg --resume --epochs 14 --lr 5e-4 --batch-size 4 --micro-batch 2

# Scores: the test split as it is, and every test mesh turned by a random angle about y.
for set in coseg_chairs coseg_vases coseg_aliens human_seg; do
  mkdir -p "results/$set"
  "$MET" eval --data "$WORK/prep/$set" --model "$WORK/runs/$set" > "results/$set/eval.json"
  "$MET" eval --data "$WORK/prep/$set" --model "$WORK/runs/$set" --turn > "results/$set/eval_turned.json"
  cp "$WORK/runs/$set/metrics.jsonl" "results/$set/metrics.jsonl"
done
