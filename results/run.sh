#!/usr/bin/env bash
# Reproduces every row of the README's results table and the four built-in models, with the
# exact commands that made them (release build; one thread per run, as they were trained).
#
#   results/run.sh [DATA] [WORK]     DATA: the MeshCNN sets (default ../shared/data)
#                                    WORK: prepared data and run folders (default ./work)
#
# The training commands are the runs as they happened, interruptions included: chairs was
# stopped, resumed once with the defaults of an earlier `met` (--lr 5e-5, batch 12:
# `--resume` did not yet keep the run's own values) and resumed again with the run's values.
# `--stop-at` replays each stop exactly. Every choice (preset, rotation, lr, epochs) was fixed
# before training or read off the validation split; the test split was scored once at the end.
set -euo pipefail
DATA=${1:-../shared/data}
WORK=${2:-work}
MET=${MET:-target/release/met}
# The random streams of training changed with mesh-parallel steps (49c8ec2: every mesh's
# augmentation and dropout draws come from (seed, epoch, step, mesh)). The runs marked OLD
# below were trained by met binaries built between 64ffa39 and bf98b56 (training code as at
# fea6c00; that the random draws did not change over that range was not checked) and replay
# only with a binary from before 49c8ec2:
#   git worktree add ../met-fea6c00 fea6c00 && (cd ../met-fea6c00 && cargo build --release)
#   MET_OLD=../met-fea6c00/target/release/met results/run.sh
# The others were trained by met at 9795a4b (any later binary gives the same numbers,
# whatever -j is, as tests/train_parallel.rs checks).
MET_OLD=${MET_OLD:-$MET}
export CANDLE_NUM_THREADS=1 RAYON_NUM_THREADS=1
cargo build --release
mkdir -p "$WORK"

train() { # set, then flags
  local set=$1; shift
  "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/$set" "$@"
}
train_old() { # the same with met at fea6c00
  local set=$1; shift
  "$MET_OLD" train --data "$WORK/prep/$set" --out "$WORK/runs/$set" "$@"
}
base=(--preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed 0)

for set in coseg_chairs coseg_vases coseg_aliens human_seg; do
  "$MET" prep "$DATA/$set" -o "$WORK/prep/$set"
done

train_old coseg_chairs "${base[@]}" --rotate up --epochs 25 --stop-at 6
train_old coseg_chairs --resume --epochs 20 --lr 5e-5 --batch-size 12 --micro-batch 2 --stop-at 10
train_old coseg_chairs --resume --epochs 18 --lr 5e-4 --batch-size 4 --micro-batch 2

train_old coseg_vases "${base[@]}" --rotate up --epochs 15
# Validation accuracy was still rising at epoch 15 (93.2%): 10 more epochs, cosine restarted.
train_old coseg_vases --resume --epochs 25

# (An earlier 18-epoch run, 90.5% validation and 87.8% test, was the built-in model before.)
train coseg_aliens "${base[@]}" --rotate up --epochs 40

# human_seg files use several up axes (y, z, SCAPE x): a random signed axis as up plus a
# heading. (A first run with --rotate so3 reached 76.2% validation after 6 epochs against 86%
# for this one at the same point, and was stopped: see README "Results".)
train_old human_seg "${base[@]}" --rotate axes --epochs 12
# Validation accuracy was still rising (84.0%, train 85%: underfitting): 18 more epochs, the
# cosine schedule stretched to 30 (met at 9795a4b).
train human_seg --resume --epochs 30 -j 1

# Scores on the test split (as it is, and every test mesh turned by a random angle about y),
# metrics.jsonl, and the built-in models (f16, checked against f32 on the test split).
cargo build --release --example export_builtin
results/export.sh coseg_chairs chairs "COSEG chairs (large set): back, seat, legs" back,seat,legs 18 "see results/run.sh (coseg_chairs)" "$WORK"
results/export.sh coseg_vases vases "COSEG vases (large set): four parts, top to bottom" - 25 "see results/run.sh (coseg_vases)" "$WORK"
results/export.sh coseg_aliens aliens "COSEG tele-aliens: four parts" - 18 "see results/run.sh (coseg_aliens)" "$WORK"
results/export.sh human_seg human "Human bodies (Maron et al. 2017): eight parts" "head,hand,lower arm,upper arm,torso,upper leg,lower leg,foot" 12 "see results/run.sh (human_seg)" "$WORK"
