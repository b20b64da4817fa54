#!/usr/bin/env bash
# Reproduces every row of the README's results table and the four built-in models, with the
# exact commands that made them (release build; one thread per run, as they were trained).
#
#   results/run.sh [DATA] [WORK]     DATA: the MeshCNN sets (default ../shared/data)
#                                    WORK: prepared data and run folders (default ./work)
#
# The training commands are the runs as they happened, interruptions included (`--stop-at`
# replays each stop exactly). Every choice (preset, rotation, lr, epochs) was fixed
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
# The runs marked 9795a4b were trained by met at that commit; they replay with any binary up
# to b6d2995, the parent of dc0dc37 (whatever -j is, as tests/train_parallel.rs checks). From
# dc0dc37 on, products run gemm's AVX-512 kernels where the CPU has them, whose rounding
# differs: the same commands give slightly different runs there, and on CPUs without AVX-512.
# The runs marked LONG were trained by met at 71c5927 on this project's AVX-512 machine.
# The runs marked STRETCH were trained by met at 82fe05e (chairs: 29a2dc2, the same training
# code) on the same machine.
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

for set in coseg_chairs coseg_vases coseg_aliens; do
  "$MET" prep "$DATA/$set" -o "$WORK/prep/$set"
done

# human_seg files use several up axes: its FAUST, MIT and Adobe training meshes are y-up, its 71
# SCAPE training meshes x-up, its SHREC test meshes y-up (12) or z-up (6). The SCAPE training
# files are turned y-up ((x, y, z) -> (-y, x, z), a rotation: no mirror) in a copy of the set
# whose other files are links to the originals, so the test split is the original files.
yup=$WORK/data/human_seg
mkdir -p "$yup/train"
for x in test seg sseg classes.txt; do ln -sfn "$(realpath "$DATA/human_seg/$x")" "$yup/$x"; done
for f in "$DATA"/human_seg/train/*.obj; do
  name=$(basename "$f")
  case $name in
    scape__*) awk '$1 == "v" { y = $3; if (substr(y, 1, 1) == "-") y = substr(y, 2); else y = "-" y
                               printf "v %s %s %s\n", y, $2, $4; next } { print }' "$f" > "$yup/train/$name" ;;
    *) ln -sfn "$(realpath "$f")" "$yup/train/$name" ;;
  esac
done
"$MET" prep "$yup" -o "$WORK/prep/human_seg"

# LONG: 80 epochs in one cosine schedule (-j 2, ~11 s an epoch). The built-in model before was
# an 18-epoch run (98.35% validation, 98.69% test), stopped and resumed twice:
#   train_old coseg_chairs "${base[@]}" --rotate up --epochs 25 --stop-at 6
#   train_old coseg_chairs --resume --epochs 20 --lr 5e-5 --batch-size 12 --micro-batch 2 --stop-at 10
#   train_old coseg_chairs --resume --epochs 18 --lr 5e-4 --batch-size 4 --micro-batch 2
# STRETCH: the same with --stretch 0.15 (met at 29a2dc2, -j 2, alone, ~12 s an epoch), chosen
# on validation: 99.11% (best epoch 34) against 99.07% (epoch 62) for the run without it
# (LONG; this line without --stretch), which scored higher on test (99.53% against 99.37%).
train coseg_chairs "${base[@]}" --rotate up --stretch 0.15 --epochs 80

# STRETCH: 150 epochs in one cosine schedule with --stretch 0.15, chosen on validation: 95.94%
# (best epoch 81) against 94.84% (epoch 97) for the same run without it (LONG, -j 1, two runs
# side by side, ~16 s an epoch; this line without --stretch), which was the built-in model
# before and scored higher on test (96.68% against 95.44%; 15 validation meshes decide
# between runs this close). The built-in model before that was a 25-epoch run (93.64%
# validation, 94.00% test): `train_old coseg_vases "${base[@]}" --rotate up --epochs 15`,
# then `--resume --epochs 25`.
train coseg_vases "${base[@]}" --rotate up --stretch 0.15 --epochs 150

# FINER CLUSTERS (session 20, met at 0ab0176, -j 1, two runs side by side, ~30 s an epoch):
# the run above on data prepared with --lambda 4 (round(V / 4) Ward clusters a mesh, twice
# DESIGN.md's), chosen on validation with a rule fixed first (0.3 points above the built-in):
# 96.57% (best epoch 44) against 95.94%; mean of epochs 101-150 95.50% against 95.18%. It holds
# out the same 15 meshes as the run above (its state.json's list, as a split `val` of its own),
# so the two train on the same 237. Test: 96.41% against 95.44%. --lambda 16 (stopped at epoch
# 56): 95.40% (epoch 31); --lambda 2 (150 epochs, resumed once): 96.36% (47), not chosen.
# results/coseg_lambda_validation.txt.
val_split() { # prepared data, run whose validation meshes to use, output, N more (seed 8), all|held-out
  # Writes a manifest whose split `val` is the run's validation meshes plus N more training
  # meshes; the training split keeps them all (all) or the others (held-out).
  python3 - "$1" "$2/best/state.json" "$3" "$4" "$5" <<'PY'
import json, os, random, sys
src, state, out, more, train_on = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5]
m = json.load(open(src + '/manifest.json'))
val = [v.replace('.obj', '.safetensors') for v in json.load(open(state))['validation']]
if more:
    rest = sorted(p for p in m['splits']['train'] if p not in val)
    val = sorted(val + random.Random(8).sample(rest, more))
ab = lambda p: os.path.join(os.path.realpath(src), p)
train = [p for p in m['splits']['train'] if train_on == 'all' or p not in val]
m['splits'] = {'train': [ab(p) for p in train], 'val': [ab(p) for p in val],
               'test': [ab(p) for p in m['splits']['test']]}
os.makedirs(out, exist_ok=True); json.dump(m, open(out + '/manifest.json', 'w'))
PY
}
fixed_val() { val_split "$1" "$2" "$3" 0 held-out; } # data, run, output: hold out the run's validation meshes
"$MET" prep "$DATA/coseg_vases" -o "$WORK/prep/coseg_vases_l4" --lambda 4
fixed_val "$WORK/prep/coseg_vases_l4" "$WORK/runs/coseg_vases" "$WORK/prep/coseg_vases_l4_fv"
"$MET" train --data "$WORK/prep/coseg_vases_l4_fv" --out "$WORK/runs/coseg_vases_l4" "${base[@]}" \
  --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1
# A SECOND SEED (session 21, met at ef9728d, -j 1, beside another run, ~30 s an epoch): the same
# with --seed 1 (best 96.13%, epoch 56), and the mean of the two as the vases built-in, chosen on
# validation with a rule fixed first (0.3 points over the single model, 96.87%): 96.89%. Test:
# 97.02% against 96.41%. results/coseg_tta_validation.txt.
base1=(--preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed 1)
"$MET" train --data "$WORK/prep/coseg_vases_l4_fv" --out "$WORK/runs/coseg_vases_l4_s1" "${base1[@]}" \
  --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1
target/release/examples/make_ensemble --out "$WORK/runs/coseg_vases_l4_pair/ensemble" \
  "$WORK/runs/coseg_vases_l4/best" "$WORK/runs/coseg_vases_l4_s1/best"
cp "$WORK/runs/coseg_vases_l4/metrics.jsonl" "$WORK/runs/coseg_vases_l4_pair/metrics.jsonl"   # member 0's, for export.sh
# SEEDS 2 AND 3 as third and fourth members (session 25, met at 2c22915, -j 1, beside up to four
# runs, ~42 s an epoch), not chosen: best/ alone 96.32% (epoch 83) and 95.84% (73); with the
# built-in pair (the new members in Q8_0, as they would ship) 96.72%, 96.54%, both 96.70%,
# against the pair's 96.89% (the rule, fixed first: 0.3 points above).
# results/coseg_vases/seeds_validation.txt.
#   for s in 2 3; do
#     "$MET" train --data "$WORK/prep/coseg_vases_l4_fv" --out "$WORK/runs/coseg_vases_l4_s$s" \
#       "${base1[@]:0:10}" --seed $s --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1
#     target/release/examples/export_builtin --run "$WORK/runs/coseg_vases_l4_s$s/best" --name v$s \
#       --data-set coseg_vases --description - --eval results/coseg_vases/eval.json --epochs 150 \
#       --preset small --command - --data "$WORK/prep/coseg_vases_l4" --storage q8 --out "$WORK/q8/vases_s$s"
#   done
#   target/release/examples/make_ensemble --out "$WORK/runs/vases_quad" models/vases/0 models/vases/1 \
#     "$WORK/q8/vases_s2" "$WORK/q8/vases_s3"          (and the two trios likewise)
#   "$MET" eval --data "$WORK/prep/coseg_vases_l4_fv" --split val --model "$WORK/runs/vases_quad"
# The same on aliens (stopped at epoch 111 of 150) and chairs (80 epochs), not chosen: aliens
# 97.59% with --smooth 64 --smooth-crease 0.1 against 98.77%, chairs 98.78% against 99.11%:
#   for set in coseg_aliens coseg_chairs; do        (once each set's shipped run is trained)
#     "$MET" prep "$DATA/$set" -o "$WORK/prep/${set}_l4" --lambda 4
#     fixed_val "$WORK/prep/${set}_l4" "$WORK/runs/$set" "$WORK/prep/${set}_l4_fv"
#     "$MET" train --data "$WORK/prep/${set}_l4_fv" --out "$WORK/runs/${set}_l4" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1      (chairs: --epochs 80)
#   done

# STRETCH: 150 epochs in one cosine schedule with per-axis random scaling (--stretch 0.15),
# chosen on validation: 97.66% (best epoch 100) against 97.16% (epoch 32) for the same run
# without it, which was the built-in model before (LONG, 92.72% test; this line without
# --stretch). Earlier built-ins: a 40-epoch run by met at 9795a4b (94.14% validation, 92.34%
# test) and an 18-epoch run (90.5% validation, 87.8% test).
train coseg_aliens "${base[@]}" --rotate up --stretch 0.15 --epochs 150

# HEAT KERNEL SIGNATURES, CHOSEN ON A LARGER VALIDATION SPLIT (session 23, met at 0ec505b, -j 1,
# two to four runs side by side, ~18-48 s an epoch). The 10 validation meshes of the run above
# scored 97-99% while its test meshes scored 93%: too few to choose by. V40 = those 10 plus 30
# more of the training split (seed 8, bigger_val below), 129 left to train on. On V40, with
# --smooth 64 --smooth-crease 0.1, best/ and last/ (epoch 150): the shipped recipe (A) 95.51% /
# 95.41%; the same on data with 16 heat-kernel-signature columns (E, `met prep --hks 16`) 98.33%
# / 98.09%.
# The rule, fixed before the runs (/work/s23/rule.txt): a candidate is chosen if it beats A by
# 0.5 points for best/ and for last/; then its last/ ships, trained on all 169 training meshes
# (every_mesh: the old 10 stay listed as `val` but are trained on), if its last/ is within
# 0.3 points of its best/. E was chosen (+2.82 / +2.68; last/ 0.24 under best/), so the aliens
# built-in is the run below, last/: test 93.34% -> 97.11%. Dropout 0.3 (B) was stopped at epoch
# 90 (below A at 86 of its 90 epochs) to free a core, and can not be chosen.
# results/coseg_aliens/v40_validation.txt.
bigger_val() { val_split "$1" "$2" "$3" "${4:-30}" held-out; } # data, run, output[, N]: N (30) more held out
every_mesh() { val_split "$1" "$2" "$3" 0 all; } # data, run, output: the run's validation meshes, trained on too
"$MET" prep "$DATA/coseg_aliens" -o "$WORK/prep/coseg_aliens_h16" --hks 16
#   v40=(--rotate up --stretch 0.15 --epochs 150 --val-split val -j 1)
#   bigger_val "$WORK/prep/coseg_aliens" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_v40"
#   bigger_val "$WORK/prep/coseg_aliens_h16" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_h16_v40"
#   "$MET" train --data "$WORK/prep/coseg_aliens_v40" --out "$WORK/runs/coseg_aliens_v40" "${base[@]}" "${v40[@]}"
#   "$MET" train --data "$WORK/prep/coseg_aliens_h16_v40" --out "$WORK/runs/coseg_aliens_h16_v40" "${base[@]}" "${v40[@]}"
#   "$MET" train --data "$WORK/prep/coseg_aliens_v40" --out "$WORK/runs/coseg_aliens_v40_d3" "${base[@]}" "${v40[@]}" \
#     --config '{"dropout": 0.3}' --stop-at 90
#   "$MET" eval --data "$WORK/prep/coseg_aliens_h16_v40" --split val --model "$WORK/runs/coseg_aliens_h16_v40/last" \
#     --smooth 64 --smooth-crease 0.1                        (best/ likewise; and the v40 run on its data)
# Session 24 (met at 0ec505b, -j 1): E's recipe on data prepared with --eigenvectors 32 --hks 16 (G),
# not chosen: 98.50% / 98.41% smoothed against E's 98.33% / 98.09% (the same rule: 0.5 points):
#   "$MET" prep "$DATA/coseg_aliens" -o "$WORK/prep/coseg_aliens_e32_h16" --eigenvectors 32 --hks 16
#   bigger_val "$WORK/prep/coseg_aliens_e32_h16" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_e32_h16_v40"
#   "$MET" train --data "$WORK/prep/coseg_aliens_e32_h16_v40" --out "$WORK/runs/coseg_aliens_e32_h16_v40" "${base[@]}" "${v40[@]}"
# and both again with --seed 1 (a measurement of the seed spread: E 97.93% / 97.88%, G 97.60% / 97.13%):
#   "$MET" train --data "$WORK/prep/coseg_aliens_h16_v40" --out "$WORK/runs/coseg_aliens_h16_v40_s1" "${base1[@]}" "${v40[@]}"
#   "$MET" train --data "$WORK/prep/coseg_aliens_e32_h16_v40" --out "$WORK/runs/coseg_aliens_e32_h16_v40_s1" "${base1[@]}" "${v40[@]}"
every_mesh "$WORK/prep/coseg_aliens_h16" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_h16_all"
"$MET" train --data "$WORK/prep/coseg_aliens_h16_all" --out "$WORK/runs/coseg_aliens_h16_all" "${base[@]}" \
  --rotate up --stretch 0.15 --epochs 150 --val-split val -j 2

# HEAT KERNEL SIGNATURES ON VASES, JUDGED ON 60 VALIDATION MESHES (sessions 23-24, met at 0ec505b,
# -j 1, the two side by side, ~21-28 s an epoch; both stopped once and resumed with --resume), not
# chosen: V60 = the vases pair's 15 validation meshes plus 45 more of the training split (seed 8),
# 192 left to train on. Member 0's recipe on V60, best/ and last/ (one heading, no smoothing): as
# shipped (lambda 4) 95.34% / 95.09%, with --hks 16 95.22% / 95.16%; the rule, fixed first, asked
# 0.5 points for both. results/coseg_vases/v60_validation.txt.
#   v60=(--rotate up --stretch 0.15 --epochs 150 --val-split val -j 1)
#   "$MET" prep "$DATA/coseg_vases" -o "$WORK/prep/coseg_vases_l4_h16" --lambda 4 --hks 16
#   bigger_val "$WORK/prep/coseg_vases_l4" "$WORK/runs/coseg_vases_l4" "$WORK/prep/coseg_vases_l4_v60" 45
#   bigger_val "$WORK/prep/coseg_vases_l4_h16" "$WORK/runs/coseg_vases_l4" "$WORK/prep/coseg_vases_l4_h16_v60" 45
#   "$MET" train --data "$WORK/prep/coseg_vases_l4_v60" --out "$WORK/runs/coseg_vases_l4_v60" "${base[@]}" "${v60[@]}"
#   "$MET" train --data "$WORK/prep/coseg_vases_l4_h16_v60" --out "$WORK/runs/coseg_vases_l4_h16_v60" "${base[@]}" "${v60[@]}"
#   "$MET" eval --data "$WORK/prep/coseg_vases_l4_h16_v60" --split val --model "$WORK/runs/coseg_vases_l4_h16_v60/last"
#                                                            (best/ likewise; and the other run on its data)

# HEAT KERNEL SIGNATURES ON CHAIRS, JUDGED ON 60 VALIDATION MESHES (session 24, met at 0ec505b,
# -j 1, the two side by side, ~28-63 s an epoch), not chosen: V60c = the shipped chairs run's 20
# validation meshes plus 40 more of the training split (seed 8), 277 left to train on. The shipped
# chairs recipe on V60c, best/ and last/ (no flags): as shipped 99.20% / 99.15%, with --hks 16
# 99.22% / 99.19%; the rule, fixed first, asked 0.3 points for both.
# results/coseg_chairs/v60_validation.txt.
#   v60c=(--rotate up --stretch 0.15 --epochs 80 --val-split val -j 1)
#   "$MET" prep "$DATA/coseg_chairs" -o "$WORK/prep/coseg_chairs_h16" --hks 16
#   bigger_val "$WORK/prep/coseg_chairs" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_v60" 40
#   bigger_val "$WORK/prep/coseg_chairs_h16" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_h16_v60" 40
#   "$MET" train --data "$WORK/prep/coseg_chairs_v60" --out "$WORK/runs/coseg_chairs_v60" "${base[@]}" "${v60c[@]}"
#   "$MET" train --data "$WORK/prep/coseg_chairs_h16_v60" --out "$WORK/runs/coseg_chairs_h16_v60" "${base[@]}" "${v60c[@]}"
#   "$MET" eval --data "$WORK/prep/coseg_chairs_h16_v60" --split val --model "$WORK/runs/coseg_chairs_h16_v60/last"
#                                                            (best/ likewise; and the other run on its data)

# DROPOUT 0.3 on vases and aliens (the human set's choice, below; met at c761642, -j 1, the two
# side by side, ~13-20 s an epoch), not chosen on validation: aliens 97.51% (epoch 95) against
# 97.66%, vases 95.36% (92) against 95.94%. Ensembles of each with the run above
# (examples/make_ensemble): aliens 97.77%, vases 95.81%; the aliens pair's 0.11 points (on
# 10 meshes) did not make it the built-in, whose weights would take the repository's past
# the 40 MB budget (results/human_seg/best held the human pair in f32 for the f16 test then).
# Chairs the same (80 epochs, -j 2, alone, ~11 s an epoch): 98.87% (epoch 65) against 99.11%;
# with the run above, 99.02%.
#   for set in coseg_chairs coseg_vases coseg_aliens; do
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_d3" "${base[@]}" --rotate up \
#       --stretch 0.15 --epochs 150 --config '{"dropout": 0.3}' -j 1 &
#   done; wait

# 32 EIGENVECTORS on aliens (the human set's choice, below; met at edb5ed7, -j 2, alone, ~8 s
# an epoch), not chosen on validation: best 96.41% (epoch 110), 97.69% with --smooth 64
# --smooth-crease 0.1, against 97.66% / 98.77% for the run above; below it at every fifth
# epoch from 15 on:
#   "$MET" prep "$DATA/coseg_aliens" -o "$WORK/prep/coseg_aliens_e32" --eigenvectors 32
#   "$MET" train --data "$WORK/prep/coseg_aliens_e32" --out "$WORK/runs/coseg_aliens_e32" "${base[@]}" \
#     --rotate up --stretch 0.15 --epochs 150 -j 2

# SECOND SEEDS AND 32 EIGENVECTORS on vases and aliens (met at e716db0, -j 1, two or three
# runs side by side, ~14-22 s an epoch). Each set's validation meshes fixed to those the
# shipped run held out (seed 0; listed in its state.json), as a split of their own, so that a
# seed-1 run holds out the same meshes and can join the shipped run in an ensemble:
#   python3 - "$WORK/prep/$set" "$WORK/runs/$set/best/state.json" "$WORK/prep/${set}_fv" <<'EOF'
#   import json, os, sys
#   src, state, out = sys.argv[1:4]
#   m = json.load(open(src + '/manifest.json'))
#   val = [v.replace('.obj', '.safetensors') for v in json.load(open(state))['validation']]
#   ab = lambda p: os.path.join(os.path.realpath(src), p)
#   m['splits'] = {'train': [ab(p) for p in m['splits']['train'] if p not in val],
#                  'val': [ab(p) for p in val], 'test': [ab(p) for p in m['splits']['test']]}
#   os.makedirs(out, exist_ok=True); json.dump(m, open(out + '/manifest.json', 'w'))
#   EOF
#   fv=(--rotate up --stretch 0.15 --epochs 150 -j 1 --val-split val)      (base1: below)
#   "$MET" train --data "$WORK/prep/coseg_vases_fv" "${base1[@]}" "${fv[@]}" --out "$WORK/runs/coseg_vases_s1"
#   "$MET" train --data "$WORK/prep/coseg_aliens_fv" "${base1[@]}" "${fv[@]}" --out "$WORK/runs/coseg_aliens_s1"
#   (vases with 32 eigenvectors: prep as for aliens above into coseg_vases_e32, its _fv split
#   made the same way, then "${base[@]}" "${fv[@]}" --out "$WORK/runs/coseg_vases_e32")
#   target/release/examples/make_ensemble --out "$WORK/runs/coseg_vases_pair" \
#     "$WORK/runs/coseg_vases/best" "$WORK/runs/coseg_vases_s1/best"     (aliens likewise)
# The rule, fixed before looking: a candidate replaces the shipped model if it beats it by 0.3
# points on validation with the shipped flags. vases (95.94%, one heading, no smoothing):
# seed 1 94.65% (epoch 60), the pair 95.73%, 32 eigenvectors 95.70% (epoch 35). Not chosen.
# aliens (98.77% with --smooth 64 --smooth-crease 0.1; 97.66% without): seed 1 97.48% (epoch
# 74; 96.67% without), the pair 98.63% (97.86%). Not chosen.
# LEARNING RATE on vases (same runs, seed 0, --epochs 120): --lr 1e-3 best 95.06% (epoch 56;
# stopped at 85), --lr 2.5e-4 best 94.86% (epoch 24; stopped at 100, 93.6% from epoch 60 on),
# against 95.94% for 5e-4. Not chosen:
#   "$MET" train --data "$WORK/prep/coseg_vases_fv" "${base[@]/5e-4/1e-3}" "${fv[@]/150/120}" --out "$WORK/runs/coseg_vases_lr1e-3"
# The wider model of the human set below (d_t 192, d_p 384; met at e716db0, -j 1, ~27 s an
# epoch beside the human runs) on vases, seed 0: best 95.69% (epoch 97 of 150; mean of epochs
# 100-150 95.23% against 95.19% for the shipped run). Not chosen:
#   "$MET" train --data "$WORK/prep/coseg_vases_fv" "${base[@]}" "${fv[@]}" \
#     --config '{"d_t": 192, "d_p": 384}' --out "$WORK/runs/coseg_vases_wide"
# Four headings (`--headings 4`) instead of one: vases 95.84% (8: 95.82%), aliens 98.29%
# against 98.77%; not chosen either.

# UPRIGHT: the y-up copy, rotated about the up axis only, with per-axis random scaling
# (--stretch 0.15), 100 epochs in one cosine schedule (met at 82fe05e, -j 1, beside two or
# three other runs). It is used with `--up auto` (the six signed axes tried, the most
# confident labelling kept), the built-in model's default, so its test score is taken that
# way. Chosen on validation (with --up auto, as is and with every validation mesh turned to a
# random signed axis) over
#   - the same run without --stretch (met at 5d70c8c): 93.99% / 94.01% against 94.21% /
#     94.24% (its test score, 72.90%, was taken before this run ended: the built-in model of
#     9b613db);
#   - the built-in model before them, `--rotate axes` on the original files: 87.75% / 87.79%
#     (53.42% test), trained by
#       train_old human_seg "${base[@]}" --rotate axes --epochs 12
#       train human_seg --resume --epochs 30 -j 1      (met at 9795a4b)
#   (the whole 100-epoch run, best validation epoch 78: 94.17% validation, 70.95% test; the
#   built-in model of 3d9b932: this line without --stop-at)
#
# HELD-OUT PEOPLE: that validation split holds meshes of the training subjects, so it could
# not see what the test split (other people, in other poses) asks. The Adobe characters (41
# meshes, one per person, toon and game figures among them) are held out as validation
# instead (examples/split_family, met train --val-split) to choose the recipe (met at
# b670b72, -j 1, two runs side by side):
cargo build --release --example split_family
target/release/examples/split_family --data "$WORK/prep/human_seg" --out "$WORK/prep/human_fd" \
  --prefix adobe__ --name val_adobe
fd=(--data "$WORK/prep/human_fd" --val-split val_adobe "${base[@]}" --rotate up -j 1)
"$MET" train "${fd[@]}" --epochs 100 --stretch 0.15 --out "$WORK/runs/human_fd_a"
#   81.64% at epoch 37, then down to 78.07% at epoch 78 and 78.24% at 100: after epoch ~40
#   the model learns the training people, not people.
#   --warp 0.2 (smooth random bends; stopped after 37 epochs, 3-5 points below at every
#   epoch from 17 on: best 77.24%) and --stretch 0.3 (stopped after 64 epochs, best 80.25% at
#   31) did not beat it:
#   "$MET" train "${fd[@]}" --epochs 100 --stretch 0.15 --warp 0.2 --out "$WORK/runs/human_fd_b"
#   "$MET" train "${fd[@]}" --epochs 100 --stretch 0.3 --out "$WORK/runs/human_fd_c"
#   Nor did shorter cosine schedules (met at 248b5ba): --epochs 25, best 78.84% (epoch 14);
#   --epochs 40, best 79.47% (epoch 20):
#   "$MET" train "${fd[@]}" --epochs 25 --stretch 0.15 --out "$WORK/runs/human_fd_e25"
#   Nor did weight averaging: the same run again (met at 20af904, stopped and resumed after
#   every epoch to copy its model, as --keep-epochs now does; the validation score of every
#   epoch to 50 equal to human_fd_a's); the mean of epochs 30..45 (average_checkpoints) scored
#   80.19%, and every other window of epochs 10..49 tried 79.71-80.19%, above the mean epoch
#   (~79.5% over 30..49) but below the best (81.64%). Picking the best epoch on half of the 41
#   meshes gave 81.35% on the other half (2000 random halves), the mean of 30..45 80.15%:
"$MET" train "${fd[@]}" --epochs 100 --stretch 0.15 --stop-at 50 --keep-epochs --out "$WORK/runs/human_fd_swa"
#   cargo build --release --example average_checkpoints
#   target/release/examples/average_checkpoints --out "$WORK/runs/human_fd_swa/swa_30_45" "$WORK"/runs/human_fd_swa/epochs/0{30..45}
#   With --up auto on val_adobe the epoch-37 model stood 3 of the 41 upside down (77.75%);
#   --up-score shares (confidence less the distance of the class shares of the area from the
#   training meshes') stood 1 (80.92%), and was chosen. --headings 4: 77.67% / 80.83%.
# So the built-in model of the session before was the same run as above stopped at epoch 37
# (its first 37 epochs are those of the 100-epoch run, bit for bit), kept as its last/
# checkpoint (CHECKPOINT=last), 92.91% on the old validation split (with --up auto
# --headings 4 --up-score shares), 77.23% on test:
#   train human_seg "${base[@]}" --rotate up --stretch 0.15 --epochs 100 --stop-at 37 -j 1
#
# DROPOUT (met at 734c7da and 58533e0, -j 1, two or three runs side by side, ~31-45 s an epoch): the same
# schedule with more regularisation, 50-60 epochs each, on val_adobe (best epoch; mean of
# epochs 30-50):
fdk=("${fd[@]}" --epochs 100 --stretch 0.15 --keep-epochs)
"$MET" train "${fdk[@]}" --config '{"dropout": 0.3}' --stop-at 50 --out "$WORK/runs/human_fd_d3"
#   82.72% (epoch 45; 82.76% with --up auto --headings 4 --up-score shares, 82.67-82.75%
#   with --turn axes, turn seeds 0-2, against 80.61-80.64% for epoch 37 above); mean 80.17%
#   against 79.48% for dropout 0.1 above. Not chosen:
#   "$MET" train "${fdk[@]}" --weight-decay 0.1 --stop-at 50 --out "$WORK/runs/human_fd_wd1"
#     82.70% (45), mean 79.08%
#   "$MET" train "${fdk[@]}" --config '{"dropout": 0.5}' --stop-at 60 --out "$WORK/runs/human_fd_d5"
#     stopped at 29: best 75.49% (27), 3-7 points below dropout 0.3 from epoch 20 on
#   "$MET" prep "$yup" -o "$WORK/prep/human_e8" --eigenvectors 8, split_family into
#   "$WORK/prep/human_e8_fd" as above, then
#   "$MET" train "${fdk[@]/human_fd/human_e8_fd}" --config '{"dropout": 0.3}' --stop-at 60 --out "$WORK/runs/human_fd_d3e8"
#     stopped at 47: best 79.66% (43), mean of 30-47 77.48%
#   The mean of the models of epochs 30-50 of the dropout 0.3 run (average_checkpoints):
#   81.31% (35-50: 81.35%), below its best epoch.
# ENSEMBLE (met at this commit): the mean of the class probabilities of two models of the
# recipes above (examples/make_ensemble, src/ensemble.rs) beat the better of them on the
# held-out people wherever it was tried: dropout 0.3 epoch 45 with dropout 0.1 epoch 37
# 84.01% (against 82.72% and 81.64% alone; 84.02% with --up auto --headings 4 --up-score
# shares, 83.87-83.88% with --turn axes, turn seeds 0-1, against 82.76% / 82.67-82.75% for
# the dropout 0.3 model alone); other pairs of epochs 83.22-83.62%, 0.5-2.6 points above
# their better member; adding the weight-decay run's epoch 45 as a third member: 84.00%:
cargo build --release --example make_ensemble
target/release/examples/make_ensemble --out "$WORK/runs/human_fd_ens" \
  "$WORK/runs/human_fd_d3/epochs/045" "$WORK/runs/human_fd_swa/epochs/037"
#   On the COSEG sets the two runs of each (with and without --stretch, above) gave no such
#   gain on validation (aliens 97.66% against 97.66% and 97.16% alone; vases 95.61% against
#   95.94% and 94.84%; chairs 99.14% against 99.11% and 99.07%), so those stay single models.
# So the built-in model before was that ensemble trained on every training person: epoch 45
# of the dropout 0.3 recipe and epoch 37 of the dropout 0.1 one. On the old validation split:
# 93.14% (93.76% with --up auto --headings 4 --up-score shares), against 91.97% (92.50%) for
# the dropout 0.3 model alone, the built-in before it, whose test score was 70.36%. Its test
# score: 74.64% (75.81% with --smooth 8, SMOOTHING below):
#   train human_seg "${base[@]}" --rotate up --stretch 0.15 --config '{"dropout": 0.3}' --epochs 100 --stop-at 50 --keep-epochs -j 1
#   "$MET" train --data "$WORK/prep/human_seg" --out "$WORK/runs/human_seg_d1" "${base[@]}" --rotate up --stretch 0.15 --epochs 100 --stop-at 37 -j 1
#   target/release/examples/make_ensemble --out "$WORK/runs/human_seg/ensemble" \
#     "$WORK/runs/human_seg/epochs/045" "$WORK/runs/human_seg_d1/last"
#
# (The runs of SEEDS and 32 EIGENVECTORS were trained by met at edb5ed7, whose training code
# is that of 22191d0 and later: src/smooth.rs changed only eval and predict.)
# SEEDS: the dropout 0.3 recipe with --seed 1 (met at edb5ed7, -j 1, alone, ~31 s an epoch) on
# val_adobe: best 77.90% (epoch 29), mean of epochs 30-50 75.15%, against 82.72% / 80.17%
# for seed 0: the seed moves a run by several points, more than most recipe changes above.
# Its epoch 29 with seed 0's epoch 45: 81.69%, below the pair above. Not chosen:
#   "$MET" train --data "$WORK/prep/human_fd" --val-split val_adobe "${base1[@]}" --rotate up -j 1 \
#     --epochs 100 --stretch 0.15 --keep-epochs --config '{"dropout": 0.3}' --stop-at 50 \
#     --out "$WORK/runs/human_fd_d3s1"        (base1: below)
#
# 32 EIGENVECTORS (met at edb5ed7, -j 1, two runs side by side, ~37 s an epoch): the same set
# prepared with --eigenvectors 32 (16 before; 8 scored lower, above), held-out people as above,
# the dropout 0.3 recipe with seeds 0 and 1: best 82.80% (epoch 43) and 82.57% (38), mean of
# epochs 30-50 79.77% and 79.50%: the two seeds' means 2 points above those of 16 eigenvectors
# (80.17%, 75.15%), far less apart. The pair of their best epochs: 84.33% with the shipped
# flags (85.45% with --smooth 8), against 84.02% (84.88%) for the pair above; fixed-epoch pairs
# 43+43 83.93% (84.97%), 45+45 82.48% (82.50%), 48+48 82.53% (83.99%).
"$MET" prep "$yup" -o "$WORK/prep/human_e32" --eigenvectors 32
target/release/examples/split_family --data "$WORK/prep/human_e32" --out "$WORK/prep/human_e32_fd" \
  --prefix adobe__ --name val_adobe
e32=(--rotate up --stretch 0.15 --config '{"dropout": 0.3}' --epochs 100 -j 1)
e32fd=(--data "$WORK/prep/human_e32_fd" --val-split val_adobe "${e32[@]}" --keep-epochs --stop-at 50)
"$MET" train "${e32fd[@]}" "${base[@]}" --out "$WORK/runs/human_e32_fd_s0"
"$MET" train "${e32fd[@]}" "${base1[@]}" --out "$WORK/runs/human_e32_fd_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_e32_fd_ens" \
  "$WORK/runs/human_e32_fd_s0/epochs/043" "$WORK/runs/human_e32_fd_s1/epochs/038"
# So the built-in model is that pair trained on every training person (met at edb5ed7, -j 1,
# side by side, ~33 s an epoch), each stopped at its seed's best epoch; on their old
# validation splits (6% of the set, each seed its own) 92.19% and 91.49% alone:
"$MET" train --data "$WORK/prep/human_e32" --out "$WORK/runs/human_seg_e32" "${base[@]}" "${e32[@]}" --stop-at 43
"$MET" train --data "$WORK/prep/human_e32" --out "$WORK/runs/human_seg_e32_s1" "${base1[@]}" "${e32[@]}" --stop-at 38
target/release/examples/make_ensemble --out "$WORK/runs/human_seg_e32/ensemble" \
  "$WORK/runs/human_seg_e32/last" "$WORK/runs/human_seg_e32_s1/last"

# FOUR SEEDS (met at e716db0, -j 1, two runs side by side, ~33 s an epoch): seeds 2 and 3 of
# the same recipe on val_adobe: best 82.21% (epoch 50) and 81.09% (47), mean of epochs 30-50
# 79.46% and 76.13%. The rule, fixed before looking: four members replace the pair if they
# beat it by 0.3 points with the shipped flags. The four best epochs: 85.45% (84.58% without
# --smooth), against 85.45% (84.33%) for the pair. Not chosen:
#   base2=("${base1[@]:0:10}" --seed 2); base3=("${base1[@]:0:10}" --seed 3)
#   "$MET" train "${e32fd[@]}" "${base2[@]}" --out "$WORK/runs/human_e32_fd_s2"
#   "$MET" train "${e32fd[@]}" "${base3[@]}" --out "$WORK/runs/human_e32_fd_s3"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_e32_fd_quad" \
#     "$WORK/runs/human_e32_fd_s0/epochs/043" "$WORK/runs/human_e32_fd_s1/epochs/038" \
#     "$WORK/runs/human_e32_fd_s2/epochs/050" "$WORK/runs/human_e32_fd_s3/epochs/047"
#
# A WIDER MEMBER (met at e716db0, -j 1, two runs side by side, ~55 s an epoch): the same recipe
# with d_t 192 and d_p 384 (4.74 M parameters, 2.2x the small preset's), and with 6 layers
# (3.43 M), seed 0, on val_adobe. Wider: best 84.53% (epoch 49), mean of epochs 30-49 82.5%,
# against 82.80% and 79.77% for the small preset; 6 layers: mean of epochs 20-31 76.9% against
# 80.3% for the wider run, stopped at epoch 31. The rule, fixed before looking: a candidate
# replaces the shipped pair if it beats it by 0.3 points with the shipped flags (85.45%); the
# best epoch of the wider run alone 85.95%, with the pair's seed-0 member 86.37%, with both
# members of the pair **86.59%** (86.49% with --turn axes; with seed 2 or seed 3 in place of
# seed 1: 86.02%, 86.04%), so the built-in human is those three:
wide=(--config '{"dropout": 0.3, "d_t": 192, "d_p": 384}')
e32w=(--rotate up --stretch 0.15 --epochs 100 -j 1)
"$MET" train --data "$WORK/prep/human_e32_fd" --val-split val_adobe "${e32w[@]}" "${base[@]}" \
  "${wide[@]}" --keep-epochs --stop-at 50 --out "$WORK/runs/human_e32_fd_wide"
#   "$MET" train ... "${base[@]}" --config '{"dropout": 0.3, "layers": 6}' (the deeper run)
target/release/examples/make_ensemble --out "$WORK/runs/human_e32_fd_wide3" \
  "$WORK/runs/human_e32_fd_wide/epochs/049" "$WORK/runs/human_e32_fd_s0/epochs/043" \
  "$WORK/runs/human_e32_fd_s1/epochs/038"
# trained on every training person (met at e716db0, -j 1, beside the vases run below):
"$MET" train --data "$WORK/prep/human_e32" --out "$WORK/runs/human_seg_wide" "${base[@]}" \
  "${e32w[@]}" "${wide[@]}" --stop-at 49
target/release/examples/make_ensemble --out "$WORK/runs/human_seg_wide/ensemble" \
  "$WORK/runs/human_seg_wide/last" "$WORK/runs/human_seg_e32/last" "$WORK/runs/human_seg_e32_s1/last"
#
# A LONGER WIDER MEMBER (met at 84df38c on an AMD EPYC without AVX-512, -j 1, the two side by
# side, ~80-105 s an epoch), not chosen: the wider run again, on val_adobe and on every training
# person, past epoch 49 of its 100 (stopped at 63 and 62). Its rounding differs from the shipped
# run's, so this is a replica, not a continuation: its epoch 49 scored 84.50% on val_adobe as
# trained (84.53% before) but 82.53% with the shipped flags (3 of 41 not stood +y), against 85.95%
# for the shipped member's counterpart. Epochs 50-63: mean 84.01% as trained (37-49: 83.47%),
# 83.01% with the shipped flags, best 84.92% (epoch 57). The rule written first (a later epoch
# if the 50-63 mean beats 37-49 by 0.3 and its best beats this run's epoch 49 by 0.3) passed, but
# it measured against this replica's epoch 49, not the shipped member: the best later epoch is
# 1.03 points below the shipped member's counterpart, and the three-member ensemble could not be
# re-scored (the small members' val_adobe runs were not at hand), so member 0 stays. Every
# figure: results/human_seg/wide_longer_validation.txt.
#   "$MET" train --data "$WORK/prep/human_e32_fd" --val-split val_adobe "${e32w[@]}" "${base[@]}" \
#     "${wide[@]}" --keep-epochs --stop-at 75 --out "$WORK/runs/human_e32_fd_wide_long"   (stopped at 63)
#   "$MET" train --data "$WORK/prep/human_e32" "${e32w[@]}" "${base[@]}" "${wide[@]}" \
#     --keep-epochs --stop-at 75 --out "$WORK/runs/human_seg_wide_long"                    (stopped at 62)
#   for e in $(seq 49 63); do "$MET" eval --data "$WORK/prep/human_e32_fd" --split val_adobe \
#     --model "$WORK/runs/human_e32_fd_wide_long/epochs/0$e" --up auto --headings 4 --up-score shares --smooth 8; done
#
# PRINCIPAL AXES AS WAYS UP (met at f8899da): `--up auto` also tries both ends of each principal
# axis of the surface 15 degrees or more from every file axis (`--up axes`: the six alone).
# Chosen on val_adobe with the trio's counterparts (replicas trained at 3661fe7 on this CPU: the
# wider member's epoch 49 of the run above, and the small members again, stopped at 43 and 38),
# the shipped flags, a rule fixed first: no loss over 0.2 points as given and with --turn axes,
# a gain of 1 point or more with --turn any. Trio 83.13 / 83.08 with both, 82.78 (auto) against
# 68.80 (axes) with --turn any: adopted; every figure in results/human_seg/principal_axes_validation.txt.
#   "$MET" train "${e32fd[@]/--keep-epochs}" "${base[@]}" --stop-at 43 --out "$WORK/runs/human_e32_fd_s0"
#   "$MET" train "${e32fd[@]/--keep-epochs}" "${base1[@]}" --stop-at 38 --out "$WORK/runs/human_e32_fd_s1"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_e32_fd_trio" \
#     "$WORK/runs/human_e32_fd_wide/epochs/049" "$WORK/runs/human_e32_fd_s0/last" "$WORK/runs/human_e32_fd_s1/last"
#   for turn in none axes any; do for up in axes auto; do t=(); [ $turn != none ] && t=(--turn $turn --turn-seed 0)
#     "$MET" eval --data "$WORK/prep/human_e32_fd" --split val_adobe --model "$WORK/runs/human_e32_fd_trio" \
#       --up $up --headings 4 --up-score shares --smooth 8 "${t[@]}"; done; done
# The test split then (the built-in model and its default flags; results/human_seg/eval*.json;
# the export below scores the f32 run folder, which was not at hand this time; its f16 copy
# gives the same labels on 99.99% of faces, and with --up axes the built-in scored 80.79%, as
# the f32 ensemble did):
#   "$MET" eval --model human --data "$WORK/prep/human_e32"               # 82.63% (axes: 80.79%)
#   "$MET" eval --model human --data "$WORK/prep/human_e32" --turn        # 82.60%
#   "$MET" eval --model human --data "$WORK/prep/human_e32" --turn any    # 82.47% (axes: 68.95%)
#
# HEAT KERNEL SIGNATURE (met at d989cc0, -j 1, two runs side by side, ~45-80 s an epoch, on an
# AMD EPYC without AVX-512): `met prep --hks 16` adds each face's heat kernel signature at 16
# time scales (src/features/hks.rs), which depends on the connectivity alone: a body sitting
# has the signature of the same body standing. The seed-0 and seed-1 recipes above on it, on
# val_adobe, against their replicas without it (trained at 3661fe7 on the same CPU, below):
# as trained, 84-87% at every epoch from 5 on, against 58-81% (mean of epochs 30-43: 86.17%
# against 78.67%; seed 1, 30-38: 86.65% against 78.40%). With the shipped flags, and with
# every mesh turned to a random axis (--turn axes) or by a uniform rotation (--turn any):
# seed 0 alone 85.99 / 85.99 / 86.38; in the trio in place of seed 0 87.31 / 87.29 / 86.97; in
# place of both small members 87.91 / 87.89 / 87.65, against 83.13 / 83.08 / 82.78 for the
# trio without it. The rule, fixed first: the best mean of the three that beats the trio's by
# 0.3 points; so the built-in is the wider member with both small recipes on HKS data.
# Every figure, the rules, and --tilt 30 (stopped at epoch 17, 5-10 points below at every
# epoch from 4 on): results/human_seg/hks_validation.txt.
"$MET" prep "$yup" -o "$WORK/prep/human_e32_h16" --eigenvectors 32 --hks 16
target/release/examples/split_family --data "$WORK/prep/human_e32_h16" --out "$WORK/prep/human_e32_h16_fd" \
  --prefix adobe__ --name val_adobe
e32hfd=(--data "$WORK/prep/human_e32_h16_fd" --val-split val_adobe "${e32[@]}")
"$MET" train "${e32hfd[@]}" "${base[@]}" --stop-at 43 --out "$WORK/runs/human_e32h16_fd_s0"
"$MET" train "${e32hfd[@]}" "${base1[@]}" --stop-at 38 --out "$WORK/runs/human_e32h16_fd_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_e32h16_fd_trio" \
  "$WORK/runs/human_e32_fd_wide/epochs/049" "$WORK/runs/human_e32h16_fd_s0/last" "$WORK/runs/human_e32h16_fd_s1/last"
#   (scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_e32_h16_fd"; the
#   wider member reads the 44 columns before the signature's)
#   "$MET" train "${e32fd[@]/--keep-epochs}" "${base[@]}" --tilt 30 --stop-at 43 --out "$WORK/runs/human_e32_fd_s0_tilt30"   (stopped at 17)
# trained on every training person (met at d989cc0, side by side), with the shipped wider member:
"$MET" train --data "$WORK/prep/human_e32_h16" "${base[@]}" "${e32[@]}" --stop-at 43 --out "$WORK/runs/human_seg_e32h16"
"$MET" train --data "$WORK/prep/human_e32_h16" "${base1[@]}" "${e32[@]}" --stop-at 38 --out "$WORK/runs/human_seg_e32h16_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_seg_hks/ensemble" \
  "$WORK/runs/human_seg_wide/last" "$WORK/runs/human_seg_e32h16/last" "$WORK/runs/human_seg_e32h16_s1/last"
cp "$WORK/runs/human_seg_wide/metrics.jsonl" "$WORK/runs/human_seg_hks/metrics.jsonl"   # member 0's, for export.sh
#
# THE SIGNATURE OVER 128 EIGENPAIRS (session 27, met at 1ab3367 / 4e7d0f7, -j 1, two runs side by
# side, ~25-85 s an epoch, on an AMD EPYC without AVX-512): `met prep --hks-basis 128` sums the
# signature over the 128 smallest eigenpairs instead of the 32 eigenvectors' (finer detail, same
# columns; the 44 before it unchanged). The two small recipes on it (H0, H1) against replicas of
# the shipped trio trained here (W, S0, S1), on val_adobe with the shipped flags as given / --turn
# axes / --turn any (--turn-seed 0): W + S0 + S1 87.53 / 87.51 / 87.41 (mean 87.48), W + H0 + H1
# 88.04 / 88.04 / 87.79 (87.96). The rule, fixed first: 0.3 points on the mean; adopted, so the
# built-in's small members are the two recipes on that data trained on every training person
# (F0, F1), beside the shipped wider member. An intrinsic member (--config '{"dropout": 0.3,
# "skip_columns": 12}': no coordinates or normal) was stopped at epoch 13, 5 points below the
# seed-0 recipe as trained. Every figure: results/human_seg/hks_basis_validation.txt.
"$MET" prep "$yup" -o "$WORK/prep/human_e32_h16_b128" --eigenvectors 32 --hks 16 --hks-basis 128
target/release/examples/split_family --data "$WORK/prep/human_e32_h16_b128" --out "$WORK/prep/human_e32_h16_b128_fd" \
  --prefix adobe__ --name val_adobe
e32bfd=(--data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe "${e32[@]}")
"$MET" train "${e32bfd[@]}" "${base[@]}" --stop-at 43 --out "$WORK/runs/human_b128_fd_s0"    # H0
"$MET" train "${e32bfd[@]}" "${base1[@]}" --stop-at 38 --out "$WORK/runs/human_b128_fd_s1"   # H1
#   (W, S0 and S1: the human_e32_fd_wide, human_e32h16_fd_s0 and human_e32h16_fd_s1 lines above, again)
#   target/release/examples/make_ensemble --out "$WORK/runs/human_b128_fd_trio" "$WORK/runs/human_e32_fd_wide/last" \
#     "$WORK/runs/human_b128_fd_s0/last" "$WORK/runs/human_b128_fd_s1/last"
#   (scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_e32_h16_b128_fd")
#   "$MET" train "${e32hfd[@]}" "${base[@]}" --config '{"dropout": 0.3, "skip_columns": 12}' --stop-at 43 \
#     --out "$WORK/runs/human_intrinsic_fd"                                                  # I0, stopped at 13
# F0 was stopped after epoch 23 and resumed with -j 2 (--resume --stop-at 43 -j 2), which gives the same run:
"$MET" train --data "$WORK/prep/human_e32_h16_b128" "${base[@]}" "${e32[@]}" --stop-at 43 --out "$WORK/runs/human_seg_b128"
"$MET" train --data "$WORK/prep/human_e32_h16_b128" "${base1[@]}" "${e32[@]}" --stop-at 38 --out "$WORK/runs/human_seg_b128_s1"
mkdir -p "$WORK/runs/human_b128"
target/release/examples/make_ensemble --out "$WORK/runs/human_b128/ensemble" \
  "$WORK/runs/human_seg_wide/last" "$WORK/runs/human_seg_b128/last" "$WORK/runs/human_seg_b128_s1/last"
cp "$WORK/runs/human_seg_wide/metrics.jsonl" "$WORK/runs/human_b128/metrics.jsonl"   # member 0's, for export.sh
#
# 64 EIGENVECTORS AND THE SHAPE DIAMETER for the two small members (session 32, met at ba65bf9 /
# 2eaca34, -j 1, side by side, ~60-75 s an epoch), neither chosen: the members' recipe on data
# with 64 eigenvectors (stopped at epochs 22 and 23, below their replicas as trained), and on the
# shipped data with the shape diameter appended (examples/append_sdf; `met prep --sdf` writes the
# same column): the trio with the wide replica 87.54 / 87.56 / 87.48 against 88.38 / 88.34 / 88.14
# (the rule: 0.3 points above the mean). Every figure: results/human_seg/sdf_validation.txt.
#   "$MET" prep "$yup" -o "$WORK/prep/human_e64" --eigenvectors 64 --hks 16 --hks-basis 128
#   target/release/examples/split_family --data "$WORK/prep/human_e64" --out "$WORK/prep/human_e64_fd" \
#     --prefix adobe__ --name val_adobe
#   "$MET" train --data "$WORK/prep/human_e64_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" --stop-at 43 \
#     --out "$WORK/runs/human_e64_fd_s0"      # stopped at 22
#   "$MET" train --data "$WORK/prep/human_e64_fd" --val-split val_adobe "${e32[@]}" "${base1[@]}" --stop-at 38 \
#     --out "$WORK/runs/human_e64_fd_s1"      # stopped at 23
#   target/release/examples/append_sdf --data "$WORK/prep/human_e32_h16_b128" --out "$WORK/prep/human_sdf"
#   target/release/examples/split_family --data "$WORK/prep/human_sdf" --out "$WORK/prep/human_sdf_fd" \
#     --prefix adobe__ --name val_adobe
#   "$MET" train --data "$WORK/prep/human_sdf_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" --stop-at 43 \
#     --out "$WORK/runs/human_sdf_fd_s0"
#   "$MET" train --data "$WORK/prep/human_sdf_fd" --val-split val_adobe "${e32[@]}" "${base1[@]}" --stop-at 38 \
#     --out "$WORK/runs/human_sdf_fd_s1"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_sdf_fd_trio" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_sdf_fd_s0/last" "$WORK/runs/human_sdf_fd_s1/last"
#   (scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_sdf_fd")
#
# MIRRORING AND A GEOMETRIC SIGNATURE for the two small members (session 34, met at 3e3bf32 /
# 70cd9d3, -j 1, side by side, ~35-50 s an epoch), neither chosen: `--mirror` (stopped at epoch 27,
# within a few tenths of the replicas as trained) and a heat kernel signature over the cotangent
# Laplacian appended after the shipped columns (examples/append_geo_hks): the trio with the wide
# replica 86.05 / 86.06 / 86.33 against 88.38 / 88.34 / 88.14. Every figure and command:
# results/human_seg/mirror_geo_hks_validation.txt.
#   "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" \
#     --mirror --stop-at 43 --out "$WORK/runs/human_mirror_fd_s0"      # stopped at 27
#   "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe "${e32[@]}" "${base1[@]}" \
#     --mirror --stop-at 38 --out "$WORK/runs/human_mirror_fd_s1"      # stopped at 27
#   cargo build --release --example append_geo_hks
#   target/release/examples/append_geo_hks --data "$WORK/prep/human_e32_h16_b128" --out "$WORK/prep/human_geo"
#   target/release/examples/split_family --data "$WORK/prep/human_geo" --out "$WORK/prep/human_geo_fd" \
#     --prefix adobe__ --name val_adobe
#   "$MET" train --data "$WORK/prep/human_geo_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" --stop-at 43 \
#     --out "$WORK/runs/human_geo_fd_s0"
#   "$MET" train --data "$WORK/prep/human_geo_fd" --val-split val_adobe "${e32[@]}" "${base1[@]}" --stop-at 38 \
#     --out "$WORK/runs/human_geo_fd_s1"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_geo_fd_trio" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_geo_fd_s0/last" "$WORK/runs/human_geo_fd_s1/last"
#   (scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_geo_fd")
#   Label smoothing (rule L1): 88.25 / 88.24 / 88.06, not chosen:
#   "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" \
#     --label-smoothing 0.1 --stop-at 43 --out "$WORK/runs/human_ls_fd_s0"
#   "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe "${e32[@]}" "${base1[@]}" \
#     --label-smoothing 0.1 --stop-at 38 --out "$WORK/runs/human_ls_fd_s1"
#
# INTRINSIC MEMBERS (rule X1, session 35, met at 5aae1a4, -j 1, side by side, ~44 s an epoch), not
# chosen: the small seed-0 recipe reading no coordinates or normal (skip_columns 12: eigenvectors
# and signature; 44: the signature alone) as a fourth member beside the trio's replicas: 87.91 and
# 87.84 (mean of as given, --turn axes, --turn any), both 85.21, against 88.29. Every figure:
# results/human_seg/intrinsic_validation.txt.
#   for k in 12 44; do
#     "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe --rotate up --stretch 0.15 \
#       --epochs 100 -j 1 "${base[@]}" --config "{\"dropout\": 0.3, \"skip_columns\": $k}" --stop-at 43 \
#       --out "$WORK/runs/human_skip${k}_fd_s0"
#   done
#   target/release/examples/make_ensemble --out "$WORK/runs/human_skip12_quartet" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_b128_fd_s0/last" "$WORK/runs/human_b128_fd_s1/last" "$WORK/runs/human_skip12_fd_s0/last"
#   (scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_e32_h16_b128_fd")
#
# A WIDE MEMBER ON THE 128-PAIR SIGNATURE as a fourth member (rule X2, session 35, met at 5aae1a4,
# -j 1, ~95-115 s an epoch) and PERSON-BALANCED DRAWS for the two small members (rule B1, met at
# 9188adc, `met train --groups`), neither chosen: trio + WH 87.71 / 87.70 / 87.48, hw + B0 + B1
# 88.20 / 88.20 / 88.03, against 88.38 / 88.34 / 88.14. Every figure:
# results/human_seg/wide_signature_member_validation.txt and results/human_seg/groups_validation.txt.
#   "$MET" train --data "$WORK/prep/human_e32_h16_b128_fd" --val-split val_adobe --rotate up --stretch 0.15 \
#     --epochs 100 -j 1 "${base[@]}" "${wide[@]}" --stop-at 49 --out "$WORK/runs/human_wide_b128_fd"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_x2_quartet" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_b128_fd_s0/last" "$WORK/runs/human_b128_fd_s1/last" "$WORK/runs/human_wide_b128_fd/last"
#   person_groups "$yup" > "$WORK/human_groups.json"     (person_groups: below)
#   "$MET" train "${e32bfd[@]}" "${base[@]}" --groups "$WORK/human_groups.json" --group-cap 10 --stop-at 43 \
#     --out "$WORK/runs/human_groups_fd_s0"
#   "$MET" train "${e32bfd[@]}" "${base1[@]}" --groups "$WORK/human_groups.json" --group-cap 10 --stop-at 38 \
#     --out "$WORK/runs/human_groups_fd_s1"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_b1_trio" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_groups_fd_s0/last" "$WORK/runs/human_groups_fd_s1/last"
#   (each scored as the PRINCIPAL AXES loop above, with --data "$WORK/prep/human_e32_h16_b128_fd")
# The human_seg person groups, as JSON for --groups: FAUST by person (tr_reg_000-009 one person,
# ...), SCAPE one person, MIT by animation sequence, each Adobe character alone. $1: the data folder.
person_groups() {
  local f n g sep=
  printf '{'
  for f in "$1"/train/*.obj; do
    n=$(basename "$f" .obj)
    case $n in
      faust__tr_reg_*) g=faust_${n:14:2};;
      scape__*) g=scape;;
      MIT_animation__meshes_*) g=${n#MIT_animation__meshes_}; g=mit_${g%%__*};;
      *) g=$n;;
    esac
    printf '%s"train/%s.obj": "%s"' "$sep" "$n" "$g"; sep=', '
  done
  echo '}'
}
#
# AREA STANDARDISATION AND A SPLIT OF UNSEEN POSES (rule P1, session 36, met at e9fa2a1, -j 1, the
# two runs side by side, ~23 s an epoch alone on the core), not chosen: `met prep --standardise
# area` (new: centred on the area-weighted centroid, scaled by the radius of the sphere of equal
# area, which a bending body keeps) against the shipped bbox frame, the small seed-0 member on
# each, holding out val_adobe and val_pose (three whole MIT sequences; pose_split below). val_pose
# mean of epochs 30/35/40/43 with the shipped flags 92.45 against 92.22 (the rule: 0.5 above),
# val_adobe as trained 86.98 against 87.27. Every figure: results/human_seg/standardise_validation.txt.
#   "$MET" prep "$yup" -o "$WORK/prep/human_e32_h16_b128_area" --eigenvectors 32 --hks 16 --hks-basis 128 --standardise area
#   pose_split "$WORK/prep/human_e32_h16_b128" "$WORK/prep/human_b128_pose"
#   pose_split "$WORK/prep/human_e32_h16_b128_area" "$WORK/prep/human_b128_area_pose"
#   for d in b128 b128_area; do
#     "$MET" train --data "$WORK/prep/human_${d}_pose" --val-split val_adobe "${e32[@]}" "${base[@]}" \
#       --keep-epochs --stop-at 43 --out "$WORK/runs/human_${d}_pose_s0"
#     for ep in 030 035 040 043; do
#       "$MET" eval --data "$WORK/prep/human_${d}_pose" --split val_pose --model "$WORK/runs/human_${d}_pose_s0/epochs/$ep" \
#         --up auto --headings 4 --up-score shares --smooth 8 --smooth-crease 0.3 --cut 0.25
#     done
#   done
# pose_split DATA OUT: a manifest whose training split leaves out the 41 Adobe characters
# (split val_adobe: unseen people, one rest pose each) and three whole MIT sequences (split
# val_pose: crane, squat1, squat2, 68 meshes: poses no training mesh takes; bent knees, one leg).
pose_split() {
  python3 - "$1" "$2" <<'PY'
import json, os, sys
src, out = sys.argv[1], sys.argv[2]
m = json.load(open(src + '/manifest.json'))
ab = lambda p: os.path.join(os.path.realpath(src), p)
name = lambda p: os.path.basename(p)
pose = ('MIT_animation__meshes_crane__', 'MIT_animation__meshes_squat1__', 'MIT_animation__meshes_squat2__')
train = m['splits']['train']
m['splits'] = {
    'train': [ab(p) for p in train if not name(p).startswith(('adobe__',) + pose)],
    'val_adobe': [ab(p) for p in train if name(p).startswith('adobe__')],
    'val_pose': [ab(p) for p in train if name(p).startswith(pose)],
    'test': [ab(p) for p in m['splits']['test']],
}
os.makedirs(out, exist_ok=True)
assert not os.path.exists(out + '/manifest.json')
json.dump(m, open(out + '/manifest.json', 'w'), indent=1)
print(out, {k: len(v) for k, v in m['splits'].items()})
PY
}
#
# COARSER CLUSTERS AND HEIGHT VIEWS (rules L1 and S1, session 36, met at e9fa2a1 / 8116f12, -j 1),
# not chosen: --lambda 16 for the small seed-0 member (85.30 as trained, epochs 30-43, against
# 87.09; results/human_seg/lambda_validation.txt), and the replica trio with --stretches 3
# (87.98 / 87.95 / 87.76 against 88.38 / 88.34 / 88.14; results/human_seg/stretch_views_validation.txt).
#   "$MET" prep "$yup" -o "$WORK/prep/human_b128_l16" --eigenvectors 32 --hks 16 --hks-basis 128 --lambda 16
#   target/release/examples/split_family --data "$WORK/prep/human_b128_l16" --out "$WORK/prep/human_b128_l16_fd" \
#     --split train --prefix adobe__ --name val_adobe
#   "$MET" train --data "$WORK/prep/human_b128_l16_fd" --val-split val_adobe "${e32[@]}" "${base[@]}" --keep-epochs \
#     --stop-at 43 --out "$WORK/runs/human_b128_l16_fd_s0"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_val_trio" "$WORK/runs/human_e32_fd_wide/epochs/049" \
#     "$WORK/runs/human_b128_fd_s0/last" "$WORK/runs/human_b128_fd_s1/last"
#   "$MET" eval --data "$WORK/prep/human_e32_h16_b128_fd" --split val_adobe --model "$WORK/runs/human_val_trio" \
#     --up auto --headings 4 --up-score shares --smooth 8 --smooth-crease 0.3 --cut 0.25 --stretches 3   (and --turn axes / any --turn-seed 0)
#
# THE WIDER MEMBER ON HKS DATA (met at d952aee, -j 1, side by side, ~70-110 s an epoch), not
# chosen: the wider recipe above on human_e32_h16_fd (val_adobe) and human_e32_h16, stopped at
# 49 as shipped. As trained it beats its replica without the signature (val_adobe, mean of
# epochs 30-49: see results/human_seg/hks_validation.txt), but in the trio in place of the
# wider replica the shipped flags give 84.31 / 84.32 / 84.42 against C3's 87.91 / 87.89 / 87.65
# (the rule: 0.3 points above): --up auto stood 6 of the 41 people on a wrong axis.
#   wideh=(--rotate up --stretch 0.15 --epochs 100 -j 1 "${wide[@]}" --stop-at 49)
#   "$MET" train "${e32hfd[@]:0:4}" "${wideh[@]}" "${base[@]}" --out "$WORK/runs/human_wide_h16_fd"
#   "$MET" train --data "$WORK/prep/human_e32_h16" "${wideh[@]}" "${base[@]}" --out "$WORK/runs/human_seg_wide_h16"
#   target/release/examples/make_ensemble --out "$WORK/runs/human_wide_h16_trio" \
#     "$WORK/runs/human_wide_h16_fd/last" "$WORK/runs/human_e32h16_fd_s0/last" "$WORK/runs/human_e32h16_fd_s1/last"
#
# HEAT KERNEL SIGNATURE on aliens (met at d989cc0, -j 1, beside the human runs, ~20-30 s an
# epoch), not chosen: the shipped recipe on data prepared with --hks 16, 100 epochs (150
# shipped), the same 10 validation meshes (the built-in scores 98.77% / 97.67% unsmoothed on
# them, as shipped): best 96.53% (epoch 54), 97.39% with --smooth 64 --smooth-crease 0.1,
# against 98.77% (the rule: 0.3 points above). Vases the same way (stopped at epoch 15, then
# resumed to 100 with met at d952aee, beside the human runs, ~35 s an epoch; the same 15
# validation meshes, on which the built-in scores its 95.94%): best 95.58% (epoch 34), last
# 95.28%, against 95.94% + 0.3. Not chosen either.
#   for set in coseg_aliens coseg_vases; do
#     "$MET" prep "$DATA/$set" -o "$WORK/prep/${set}_h16" --hks 16
#     "$MET" train --data "$WORK/prep/${set}_h16" --out "$WORK/runs/${set}_h16" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 100 -j 1
#   done
#
# AUGMENTATION RANGE on the COSEG sets (met at c807c43, -j 1, two runs side by side, ~17-22 s
# an epoch on an AMD EPYC without AVX-512), not chosen: each set's shipped recipe and epochs
# with --warp 0.1 added, and with --stretch 0.3 instead of 0.15, the same validation meshes
# (the rule: the best epoch 0.3 points above the built-in with its shipped flags). vases 95.22%
# (warp) and 95.36% (stretch 0.3) against 95.94%; aliens 98.10% and 98.33% smoothed against
# 98.77%; chairs 99.24% and 99.29% against 99.11%, and 98.61% with both (-j 2, alone).
# Every figure and the rules: results/coseg_augment_validation.txt.
#   for set in coseg_vases coseg_aliens coseg_chairs; do
#     epochs=150; [ $set = coseg_chairs ] && epochs=80
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_warp" "${base[@]}" \
#       --rotate up --stretch 0.15 --warp 0.1 --epochs $epochs -j 1
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_s30" "${base[@]}" \
#       --rotate up --stretch 0.3 --epochs $epochs -j 1
#   done
#   "$MET" train --data "$WORK/prep/coseg_chairs" --out "$WORK/runs/coseg_chairs_s30w" "${base[@]}" \
#     --rotate up --stretch 0.3 --warp 0.1 --epochs 80 -j 2
#
# VERTEX JITTER (session 22, met at eef7240, -j 1, two or three runs side by side, ~25-50 s an
# epoch), not chosen anywhere: each set's shipped recipe with --jitter 0.1 (Gaussian noise of
# 0.1 mean edge lengths per vertex coordinate) on the shipped validation meshes, rules fixed
# first (0.3 points over the shipped model; human: +1.0 on both of session 21's measures).
# vases 95.29% (bar 96.87), aliens 97.37% smoothed (99.07), chairs 98.44% (99.41); human
# seed-0 HKS member, epoch 43 with the shipped flags 85.70% (86.99), mean of epochs 30-43 as
# trained 86.41% (87.17). Every figure and the commands: results/jitter_validation.txt.
#
# WEIGHT AVERAGING, A HALF-WIDTH MODEL, WEIGHT DECAY 0.1 on the COSEG sets (met at c807c43,
# -j 1, two runs side by side; chairs -j 2 alone), not chosen: the shipped recipe rerun with
# --keep-epochs, and the means of its epochs 51-150, 76-150 and 51-100 (chairs 27-80, 41-80,
# 27-53) scored on the same validation meshes: vases 94.74 / 95.03 / 94.42, aliens
# (smoothed) 97.96 / 97.85 / 98.00, chairs 98.62 / 98.60 / 98.46, each below the rerun's own best epoch (95.27, 98.33,
# 98.73) and the built-in (95.94, 98.77, 99.11). Half the widths (d_t 64, d_p 128): vases
# 94.43, aliens 97.37. --weight-decay 0.1: vases 94.89, aliens 98.64. Every figure and the
# rules: results/coseg_swa_validation.txt.
#   for set in coseg_vases coseg_aliens coseg_chairs; do
#     epochs=150; [ $set = coseg_chairs ] && epochs=80
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_swa" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs $epochs --keep-epochs -j 1     (chairs ran -j 2)
#   done
#   target/release/examples/average_checkpoints --out "$WORK/avg/coseg_vases_A" \
#     "$WORK/runs/coseg_vases_swa/epochs/"{051..150}
#   "$MET" train --data "$WORK/prep/coseg_vases" --out "$WORK/runs/coseg_vases_half" "${base[@]}" \
#     --rotate up --stretch 0.15 --epochs 150 --config '{"d_t": 64, "d_p": 128}' -j 1
#   "$MET" train --data "$WORK/prep/coseg_vases" --out "$WORK/runs/coseg_vases_wd01" "${base[@]}" \
#     --rotate up --stretch 0.15 --epochs 150 --weight-decay 0.1 -j 1      (aliens likewise)
#
# EIGENVECTOR SIGN AVERAGING on the COSEG sets (session 17), not chosen: each built-in scored on
# its validation meshes with its shipped flags and --sign-flips K (the mean over K sign
# patterns of the eigenvector columns): vases 95.94 / 95.90 / 95.88 / 95.92 for K = 1 / 2 / 4
# / 8, aliens 98.77 / 98.69 / 98.69 / 98.69, chairs 99.11 / 99.09 / 99.09 (K = 1 / 2 / 4);
# the rule asked for 0.3 points. results/coseg_eigenvectors_validation.txt. (Each _fv split
# made from the shipped run's state.json as under SECOND SEEDS above, chairs' too.)
#   for k in 1 2 4 8; do
#     "$MET" eval --data "$WORK/prep/coseg_vases_fv" --split val --model vases --sign-flips $k
#     "$MET" eval --data "$WORK/prep/coseg_aliens_fv" --split val --model aliens --sign-flips $k
#     "$MET" eval --data "$WORK/prep/coseg_chairs_fv" --split val --model chairs --sign-flips $k
#   done
#
# 8 EIGENVECTORS on vases and aliens (session 17, met at c39dad5, -j 1, two runs side by side),
# not chosen: the shipped recipe on data prepared with --eigenvectors 8, the same validation
# meshes (the rule: the best epoch 0.3 points above the built-in with the shipped flags):
# vases 95.15% (epoch 46) against 95.94%, aliens 98.25% smoothed (96.95% as trained, epoch
# 85) against 98.77%. results/coseg_eigenvectors_validation.txt.
#   for set in coseg_vases coseg_aliens; do
#     "$MET" prep "$DATA/$set" -o "$WORK/prep/${set}_e8" --eigenvectors 8
#     "$MET" train --data "$WORK/prep/${set}_e8" --out "$WORK/runs/${set}_e8" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 150 -j 1
#   done
#
# 250 EPOCHS on vases and aliens (session 17, met at c39dad5, -j 1, two runs side by side), not
# chosen: the shipped recipe with --epochs 250 (150 shipped), the same validation meshes:
# vases 95.55% (epoch 97) against 95.94%, aliens 98.56% smoothed (97.49% as trained, epoch
# 104) against 98.77% (the rule: 0.3 points above). results/coseg_eigenvectors_validation.txt.
#   for set in coseg_vases coseg_aliens; do
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_ep250" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 250 -j 1
#   done
#
# LABEL SMOOTHING on the COSEG sets (session 18, met at 14ae779, -j 1, vases and aliens side by
# side), not chosen: each set's shipped recipe with --label-smoothing 0.1, the same validation
# meshes: vases 95.76% (epoch 65) against 95.94%, aliens 97.90% smoothed (97.02% as trained,
# epoch 88) against 98.77%, chairs 98.78% (epoch 42) against 99.11% (the rule: 0.3 points
# above). results/coseg_label_smoothing_validation.txt.
#   for set in coseg_vases coseg_aliens; do
#     "$MET" train --data "$WORK/prep/$set" --out "$WORK/runs/${set}_ls01" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 150 --label-smoothing 0.1 -j 1
#   done
#   "$MET" train --data "$WORK/prep/coseg_chairs" --out "$WORK/runs/coseg_chairs_ls01" "${base[@]}" \
#     --rotate up --stretch 0.15 --epochs 80 --label-smoothing 0.1 -j 1
#
# THE PAPER PRESET AND DISTILLATION on vases (session 19, met at 0788a6c, -j 2, alone), not
# chosen: the paper preset at lr 2e-4 (60 epochs, stopped after 50) 95.23% (epoch 33), a
# born-again student (--teacher vases --distill 0.5 --distill-temperature 2, the shipped recipe
# otherwise) 95.20% (epoch 97), against 95.94% (the rule: 0.3 points above).
# results/coseg_vases_paper_distill_validation.txt.
#   "$MET" train --data "$WORK/prep/coseg_vases" --out "$WORK/runs/coseg_vases_paper" \
#     --preset paper --lr 2e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed 0 \
#     --rotate up --stretch 0.15 --epochs 60 -j 2
#   "$MET" train --data "$WORK/prep/coseg_vases" --out "$WORK/runs/coseg_vases_kd_self" "${base[@]}" \
#     --rotate up --stretch 0.15 --epochs 150 -j 2 --teacher vases --distill 0.5 --distill-temperature 2
#
# LAMBDA 4 ON HUMAN (session 21, met at ef9728d, -j 1, beside another run, ~56-70 s an epoch),
# not chosen: the seed-0 HKS member's val run above on data prepared with --lambda 4 too. Rule
# fixed first: 1 point over the recorded lambda-8 run, with the shipped flags and as trained.
# Epoch 43 with the shipped flags 84.80% against 85.99%; mean of epochs 30-43 as trained 86.56%
# against 86.17%. results/human_seg/lambda_validation.txt has the commands and every epoch.
#
# VIEW AVERAGING on the COSEG built-ins (session 21): --headings 4 / 8 at test time, not chosen
# (vases 96.78% against 96.57%, chairs 99.16% against 99.11%, aliens 98.29% against 98.77%);
# two-run ensembles with the label-smoothing runs neither. results/coseg_tta_validation.txt.
#
# SMOOTHING (met at 22191d0, chosen with the human pair of 16 eigenvectors, the built-in then;
# the 32-eigenvector pair above gains as much, 84.33% -> 85.45%): the class probabilities smoothed over
# each mesh before the labels are read off (`--smooth K`, `--smooth-crease S`), on validation
# only, for K in 0 1 2 4 8 16 32 64 and S none, 1, 0.3, 0.1, 0.03
# (results/smoothing_validation.txt has every figure):
#   for k in 0 1 2 4 8 16 32 64; do
#     "$MET" eval --data "$WORK/prep/human_fd" --split val_adobe --model "$WORK/runs/human_fd_ens" \
#       --headings 4 --smooth $k              # and --smooth-crease S; likewise each COSEG run on
#   done                                      # its validation meshes (a split of them, as
#                                             # examples/split_family makes), one heading
# The rule, fixed before looking: a set smooths by default where the best setting beats no
# smoothing by 0.3 points or more on validation, for each model tried. human: K 8, no crease
# weights: 84.02% -> 84.88% on the held-out people (84.77% with --up auto --turn axes, against
# 83.88%), 93.21% -> 93.74% on the old validation split. aliens: K 64, S 0.1: 97.66% -> 98.77%
# (the dropout 0.3 run: 97.51% -> 98.32%). vases (+0.13 and +0.20 at best) and chairs (+0.01
# and +0.04) keep K 0.
# Scores on the test split (as it is, and every test mesh turned by a random angle about y),
# metrics.jsonl, and the built-in models (f16, checked against f32 on the test split).
cargo build --release --example export_builtin
results/export.sh coseg_chairs chairs "COSEG chairs (large set): back, seat, legs" back,seat,legs 80 "see results/run.sh (coseg_chairs)" "$WORK"
# LABELS FROM A MINIMUM CUT (session 29, met --cut, src/graphcut.rs): the grid of rule G1 on each
# built-in's validation meshes (results/cut_validation.txt); vases adopted --smooth-crease 0.3 --cut 4
# (96.89% -> 97.29%), so its export below scores the test split with them (97.02% -> 97.55%). Session
# 29 scored models/vases itself (its f32 ensemble of session 21 was gone) and wrote the card's
# test figures and the two flags by hand; the weights did not change.
#   cut_grid() { # model data split flags...: the shipped flags, then --cut W over crease S
#     local model=$1 data=$2 split=$3; shift 3
#     "$MET" eval --model "$model" --data "$data" --split "$split" "$@"
#     for c in "" 0.3 0.1; do for w in 0.1 0.25 0.5 1 2 4; do
#       "$MET" eval --model "$model" --data "$data" --split "$split" "$@" ${c:+--smooth-crease $c} --cut $w
#     done; done; }
#   cut_grid chairs "$WORK/prep/coseg_chairs_fv" val
#   cut_grid vases "$WORK/prep/coseg_vases_l4_fv" val
#   cut_grid "$WORK/runs/human_b128_fd_trio" "$WORK/prep/human_e32_h16_b128_fd" val_adobe \
#     --up auto --headings 4 --up-score shares --smooth 8
#   (aliens: the crease set {0.1, 0.3, 0.03} in place of the shipped 0.1, with --smooth 64:)
#   for c in 0.1 0.3 0.03; do for w in 0.1 0.25 0.5 1 2 4; do
#     "$MET" eval --model "$WORK/runs/aliens_b128_v40_pair" --data "$WORK/prep/coseg_aliens_b128_v40" \
#       --split val --smooth 64 --smooth-crease $c --cut $w; done; done
#   Rule G2, aliens again on the shipped recipe's own V40 pair (session 25's E and E1, block "HEAT KERNEL
#   SIGNATURES ON ALIENS" above; replicas resumed to epoch 150 in session 29): the same aliens loop with
#   --model "$WORK/runs/aliens_v40_pair" (make_ensemble of the two last/): +0.22 at best, not adopted.
# CONCAVE BOUNDARIES AND HEAVIER CUTS (session 30, met at 5f15d9e, --cut-convex new): rule G3 on the same
# validation meshes as G1 (results/cut_validation.txt): W {8, 16, 32} at G1's creases, and
# --cut-convex F {0.5, 0.2, 0} x crease {0.3, 0.1} (aliens {0.1, 0.3, 0.03}) x W {0.5 .. 16}:
#   g3_grid() { # model data split flags...
#     local model=$1 data=$2 split=$3; shift 3
#     for c in 0 0.3 0.1; do for w in 8 16 32; do   # (aliens: c in 0.1 0.3 0.03)
#       "$MET" eval --model "$model" --data "$data" --split "$split" "$@" --smooth-crease $c --cut $w; done; done
#     for f in 0.5 0.2 0; do for c in 0.3 0.1; do for w in 0.5 1 2 4 8 16; do
#       "$MET" eval --model "$model" --data "$data" --split "$split" "$@" --smooth-crease $c --cut $w --cut-convex $f
#     done; done; done; }
#   g3_grid chairs "$WORK/prep/coseg_chairs_fv" val
#   g3_grid vases "$WORK/prep/coseg_vases_l4_fv" val
#   g3_grid "$WORK/runs/aliens_v40_pair" "$WORK/prep/coseg_aliens_h16_v40" val --smooth 64
#   (human: crease 0.3, W 0.25 0.5 1, each F, beside --up auto --headings 4 --up-score shares --smooth 8)
#   aliens adopted --cut 16 --cut-convex 0 (98.52% -> 99.35%; its export is below); chairs and human not.
# vases adopted --smooth-crease 0.1 --cut 8 --cut-convex 0.2 (97.29% -> 97.75%), so its export below
# scores the test split with them (97.55% -> 97.48%, turned 97.82% -> 98.03%); session 30 scored
# models/vases itself and wrote the card's figures and flags by hand, as session 29 did.
SMOOTH_CREASE=0.1 CUT=8 CUT_CONVEX=0.2 \
RUN=coseg_vases_l4_pair PREP=coseg_vases_l4 CHECKPOINT=ensemble PRESET="small (two seeds)" results/export.sh coseg_vases vases \
  "COSEG vases (large set): four parts, top to bottom; the mean of two models" - 150 "see results/run.sh (coseg_vases)" "$WORK"
cp "$WORK/runs/coseg_vases_l4_s1/metrics.jsonl" results/coseg_vases/metrics_member1.jsonl
# Member 1 of vases stays in f32, the reference tests/builtin_models.rs holds its f16 conversion
# to (the 40 MB budget has room for one small model in f32; until session 21 that was member 1
# of human, in results/human_seg/f32_member1):
cp "$WORK/runs/coseg_vases_l4_s1/best/model.safetensors" models/vases/1/model.safetensors
# REFIT ON EVERY TRAINING MESH (session 36, rule R1; met at e9fa2a1, -j 1, side by side): the
# two exports above are replaced by the same runs on all 337 / 252 training meshes, stopped at
# the epochs their validation chose, adopted before the test split was read (chairs 99.37% ->
# 98.43%, vases 97.48% -> 97.43%; results/refit_all_training.txt). Session 37, rule R3 (fixed on
# validation: on 60 held-out meshes the recipes' last epochs were as good as their middle ones):
# the same runs go on to their schedules' ends (R1's --stop-at 34 / 44 / 56 runs, continued with
# `--resume`, are these runs: tests/train_resume.rs holds a resumed run equal to an uninterrupted
# one), chairs 98.43% -> 99.41%, vases 97.43% -> 97.83%:
all_train() { # held-out manifest, output: the same with its val meshes trained on too
  python3 - "$1" "$2" <<'PY'
import json, os, sys
m = json.load(open(sys.argv[1] + '/manifest.json')); sp = m['splits']
m['splits'] = {'train': sorted(sp['train'] + sp['val']), 'val': sp['val'], 'test': sp['test']}
os.makedirs(sys.argv[2], exist_ok=True); json.dump(m, open(sys.argv[2] + '/manifest.json', 'w'))
PY
}
fixed_val "$WORK/prep/coseg_chairs" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_fv"
all_train "$WORK/prep/coseg_chairs_fv" "$WORK/prep/coseg_chairs_all"
all_train "$WORK/prep/coseg_vases_l4_fv" "$WORK/prep/coseg_vases_l4_all"
"$MET" train --data "$WORK/prep/coseg_chairs_all" --out "$WORK/runs/coseg_chairs_all" "${base[@]}" --rotate up \
  --stretch 0.15 --epochs 80 --val-split val -j 1
"$MET" train --data "$WORK/prep/coseg_vases_l4_all" --out "$WORK/runs/coseg_vases_all_s0" "${base[@]}" --rotate up \
  --stretch 0.15 --epochs 150 --val-split val -j 1
"$MET" train --data "$WORK/prep/coseg_vases_l4_all" --out "$WORK/runs/coseg_vases_all_s1" "${base1[@]}" --rotate up \
  --stretch 0.15 --epochs 150 --val-split val -j 1
target/release/examples/make_ensemble --out "$WORK/runs/coseg_vases_all_pair/ensemble" \
  "$WORK/runs/coseg_vases_all_s0/last" "$WORK/runs/coseg_vases_all_s1/last"
cp "$WORK/runs/coseg_vases_all_s0/metrics.jsonl" "$WORK/runs/coseg_vases_all_pair/metrics.jsonl"
RUN=coseg_chairs_all PREP=coseg_chairs CHECKPOINT=last results/export.sh coseg_chairs chairs \
  "COSEG chairs (large set): back, seat, legs; trained on every training mesh" back,seat,legs 80 "see results/run.sh (coseg_chairs)" "$WORK"
SMOOTH_CREASE=0.1 CUT=8 CUT_CONVEX=0.2 \
RUN=coseg_vases_all_pair PREP=coseg_vases_l4 CHECKPOINT=ensemble PRESET="small (two seeds)" results/export.sh coseg_vases vases \
  "COSEG vases (large set): four parts, top to bottom; the mean of two models, trained on every training mesh" - 150 "see results/run.sh (coseg_vases)" "$WORK"
cp "$WORK/runs/coseg_vases_all_s1/metrics.jsonl" results/coseg_vases/metrics_member1.jsonl
cp "$WORK/runs/coseg_vases_all_s1/last/model.safetensors" models/vases/1/model.safetensors
RUN=coseg_aliens_h16_all PREP=coseg_aliens_h16_all CHECKPOINT=last SMOOTH=64 SMOOTH_CREASE=0.1 results/export.sh coseg_aliens aliens \
  "COSEG tele-aliens: four parts; heat kernel signatures, trained on every training mesh" - 150 "see results/run.sh (coseg_aliens)" "$WORK"
# TWO SEEDS ON ALIENS (session 25, met at 2c22915, -j 1, beside up to four runs): E and E1
# above trained again on V40, and the mean of their last/ models, smoothed: 98.52% against
# 97.79% (E) and 97.87% (E1); the rule, fixed first: 0.3 points above both
# (results/coseg_aliens/v40_validation.txt). So the aliens built-in is the model exported above
# with the seed-1 recipe trained on all 169 as a second member, both in Q8_0 (the 40 MB budget):
#   "$MET" train --data "$WORK/prep/coseg_aliens_h16_v40" --out "$WORK/runs/coseg_aliens_h16_v40_s1" "${base1[@]}" "${v40[@]}"
#   target/release/examples/make_ensemble --out "$WORK/runs/aliens_v40_pair" \
#     "$WORK/runs/coseg_aliens_h16_v40/last" "$WORK/runs/coseg_aliens_h16_v40_s1/last"
#   "$MET" eval --data "$WORK/prep/coseg_aliens_h16_v40" --split val --model "$WORK/runs/aliens_v40_pair" \
#     --smooth 64 --smooth-crease 0.1
"$MET" train --data "$WORK/prep/coseg_aliens_h16_all" --out "$WORK/runs/coseg_aliens_h16_all_s1" "${base1[@]}" \
  --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1
for m in 0 1; do   # member 0: the f16 model exported above; member 1: the new run
  src=models/aliens; [ $m = 1 ] && src=$WORK/runs/coseg_aliens_h16_all_s1/last
  target/release/examples/export_builtin --run "$src" --name a$m --data-set coseg_aliens --description - \
    --eval results/coseg_aliens/eval.json --epochs 150 --preset small --command - \
    --data "$WORK/prep/coseg_aliens_h16_all" --storage q8 --out "$WORK/q8/aliens$m"
done
target/release/examples/make_ensemble --out "$WORK/runs/aliens_pair_q8" "$WORK/q8/aliens0" "$WORK/q8/aliens1"
target/release/examples/make_ensemble --out "$WORK/runs/aliens_pair_f32" models/aliens "$WORK/runs/coseg_aliens_h16_all_s1/last"
target/release/examples/label_agreement --a "$WORK/runs/aliens_pair_f32" --b "$WORK/runs/aliens_pair_q8" \
  --data "$WORK/prep/coseg_aliens_h16_all"                  # 0.99984: the card's q8_label_agreement
"$MET" eval --data "$WORK/prep/coseg_aliens_h16_all" --model "$WORK/runs/aliens_pair_q8" --smooth 64 --smooth-crease 0.1 \
  > results/coseg_aliens/eval.json                         # and --turn > eval_turned.json
cp "$WORK/runs/coseg_aliens_h16_all_s1/metrics.jsonl" results/coseg_aliens/metrics_member1.jsonl
#   models/aliens/ then holds 0/ and 1/ (config.json and model.safetensors of each Q8_0 export),
#   ensemble.json, and card.json with the new test figures, preset "small (two seeds)" and
#   q8_label_agreement (session 25 wrote it with a few lines of Python from those files).
# Since session 30 aliens also reads its labels off the cut, --cut 16 --cut-convex 0 (rule G3 above the vases
# export: 98.52% -> 99.35% on V40), scored on the built-in itself and written into the card by hand:
"$MET" eval --data "$WORK/prep/coseg_aliens_h16" --model aliens --smooth 64 --smooth-crease 0.1 --cut 16 \
  --cut-convex 0 > results/coseg_aliens/eval.json           # 98.15%; with --turn up > eval_turned.json: 98.12%
# A THIRD ALIENS SEED (session 30, rule T1, met at 26b0eb6, -j 1, beside a full-data run and the G3
# evals, 15-38 s an epoch), not chosen: E's recipe with --seed 2 on V40, the trio with the pair's last/
# 98.45% against 98.52% (results/coseg_aliens/seed2_validation.txt):
#   "$MET" train --data "$WORK/prep/coseg_aliens_h16_v40" --out "$WORK/runs/coseg_aliens_h16_v40_s2" \
#     --preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed 2 "${v40[@]}"
#   target/release/examples/make_ensemble --out "$WORK/runs/aliens_v40_trio" "$WORK/runs/coseg_aliens_h16_v40/last" \
#     "$WORK/runs/coseg_aliens_h16_v40_s1/last" "$WORK/runs/coseg_aliens_h16_v40_s2/last"
#   "$MET" eval --data "$WORK/prep/coseg_aliens_h16_v40" --split val --model "$WORK/runs/aliens_v40_trio" \
#     --smooth 64 --smooth-crease 0.1
# THE SIGNATURE OVER 128 EIGENPAIRS ON ALIENS (session 28, met at 43cad31, -j 1, beside up to
# three runs, ~25-54 s an epoch), not chosen: E's and E1's recipes on data prepared with --hks 16
# --hks-basis 128, on the same T129/V40; the pair's last/ smoothed 98.20% against 98.52% for E + E1
# (the rule, fixed first: 0.3 points above it); alone 97.80% and 97.82% against 97.79% and 97.87%.
# results/coseg_aliens/v40_validation.txt (session 28).
#   "$MET" prep "$DATA/coseg_aliens" -o "$WORK/prep/coseg_aliens_b128" --hks 16 --hks-basis 128
#   bigger_val "$WORK/prep/coseg_aliens_b128" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_b128_v40"
#   "$MET" train --data "$WORK/prep/coseg_aliens_b128_v40" --out "$WORK/runs/coseg_aliens_b128_v40" "${base[@]}" "${v40[@]}"
#   "$MET" train --data "$WORK/prep/coseg_aliens_b128_v40" --out "$WORK/runs/coseg_aliens_b128_v40_s1" "${base1[@]}" "${v40[@]}"
#   target/release/examples/make_ensemble --out "$WORK/runs/aliens_b128_v40_pair" \
#     "$WORK/runs/coseg_aliens_b128_v40/last" "$WORK/runs/coseg_aliens_b128_v40_s1/last"
#   "$MET" eval --data "$WORK/prep/coseg_aliens_b128_v40" --split val --model "$WORK/runs/aliens_b128_v40_pair" \
#     --smooth 64 --smooth-crease 0.1
# The human model labels each mesh as the mean over 4 headings (HEADINGS=4, its default
# --headings): labels that do not depend on heading. On the old validation split, with the
# epoch-78 model and --up auto: 94.25% against 94.21% with 1 heading and 94.24% with 8; on
# val_adobe (above) 0.09 points lower than 1 heading.
# (session 27 made the ensemble with models/human/0, the f16 export of human_seg_wide/last, as
# member 0: its f32 weights were not at hand.)
# Since session 29 the human model also reads its labels off a minimum cut, --smooth-crease 0.3 --cut 0.25
# (rule G1 above the vases export: 88.04% -> 88.38% on held-out people; test 87.08% -> 87.33%); session
# 29 scored the f32 ensemble with them and wrote the card's test figures and the two flags by hand.
export_human() { # ensemble run, member 1's run, member 2's run, description: models/human, scored
  RUN=$1 PREP=human_e32_h16_b128 CHECKPOINT=ensemble UP=auto HEADINGS=4 UP_SCORE=shares SMOOTH=8 \
    SMOOTH_CREASE=0.3 CUT=0.25 \
    PRESET="small (one member d_t 192, d_p 384)" results/export.sh human_seg human "$4" \
    "head,hand,lower arm,upper arm,torso,upper leg,lower leg,foot" 49 "see results/run.sh (human_seg)" "$WORK"
  cp "$WORK/runs/$2/metrics.jsonl" results/human_seg/metrics_member1.jsonl
  cp "$WORK/runs/$3/metrics.jsonl" results/human_seg/metrics_member2.jsonl
  "$MET" eval --model "$WORK/runs/$1/ensemble" --data "$WORK/prep/human_e32_h16_b128" --up auto --headings 4 \
    --up-score shares --smooth 8 --smooth-crease 0.3 --cut 0.25 --turn any > results/human_seg/eval_any.json \
    2> results/human_seg/eval_any.txt
}
export_human human_b128 human_seg_b128 human_seg_b128_s1 \
  "Human bodies (Maron et al. 2017): eight parts; the mean of three models, two with heat kernel signatures"
# REFIT ON EVERY TRAINING MESH (session 36, rule R2; met at e9fa2a1, -j 1, side by side): the
# export above is replaced by the same three runs on all 381 training meshes (the runs above hold
# out met train's default 6%), adopted before the test split was read (87.33% -> 87.01%;
# results/refit_all_training.txt). all_train_adobe: every training mesh, the Adobe characters as
# split val too.
all_train_adobe() { # prepared data, output
  python3 - "$1" "$2" <<'PY'
import json, os, sys
src = sys.argv[1]; m = json.load(open(src + '/manifest.json'))
ab = lambda p: os.path.join(os.path.realpath(src), p); tr = m['splits']['train']
m['splits'] = {'train': [ab(p) for p in tr], 'test': [ab(p) for p in m['splits']['test']],
               'val': [ab(p) for p in tr if os.path.basename(p).startswith('adobe__')]}
os.makedirs(sys.argv[2], exist_ok=True); json.dump(m, open(sys.argv[2] + '/manifest.json', 'w'))
PY
}
all_train_adobe "$WORK/prep/human_e32" "$WORK/prep/human_e32_all"
all_train_adobe "$WORK/prep/human_e32_h16_b128" "$WORK/prep/human_b128_all"
"$MET" train --data "$WORK/prep/human_e32_all" --val-split val --out "$WORK/runs/human_all_wide" "${base[@]}" \
  "${e32w[@]}" "${wide[@]}" --stop-at 49
"$MET" train --data "$WORK/prep/human_b128_all" --val-split val "${base[@]}" "${e32[@]}" --stop-at 43 --out "$WORK/runs/human_all_s0"
"$MET" train --data "$WORK/prep/human_b128_all" --val-split val "${base1[@]}" "${e32[@]}" --stop-at 38 --out "$WORK/runs/human_all_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_all/ensemble" \
  "$WORK/runs/human_all_wide/last" "$WORK/runs/human_all_s0/last" "$WORK/runs/human_all_s1/last"
cp "$WORK/runs/human_all_wide/metrics.jsonl" "$WORK/runs/human_all/metrics.jsonl"
export_human human_all human_all_s0 human_all_s1 \
  "Human bodies (Maron et al. 2017): eight parts; the mean of three models, two with heat kernel signatures; trained on every training mesh"
# TESSELLATION (session 37, rule T2; met at e9fa2a1's code, -j 1, side by side): the replica
# small member scored 88.05% on val_adobe's files but 78.41% on the same bodies Loop-subdivided
# and re-tessellated by met prep's edge collapse, as met predict treats a scan: it had learnt
# MeshCNN's tessellation. So both small members train on each training body and two
# re-tessellated copies (Loop x2, then prepared at the default limits and at the files' size),
# the schedule and stops scaled to the same mesh draws (33 epochs of 1020 = 100 of 340). Adopted
# on val_adobe with the rule fixed first: the trio 88.29 -> 90.25 (mean of as given, --turn axes,
# --turn any), re-tessellated 78.66 -> 85.53 (results/human_seg/tessellation_validation.txt).
retess() { # prepared data, output: every training bundle Loop-subdivided twice, prepared two ways
  python3 - "$1" "${3:-train}" > "$2.list" <<'PY'
import json, os, sys
m = json.load(open(sys.argv[1] + '/manifest.json')); src = os.path.realpath(sys.argv[1])
print('\n'.join(os.path.join(src, p) for p in m['splits'][sys.argv[2]]))
PY
  xargs python3 results/tools/bundle_loop.py 2 "$2/src/${3:-train}" < "$2.list"
  seq 1 8 > "$2/src/classes.txt"
  "$MET" prep "$2/src" -o "$2/d" --eigenvectors 32 --hks 16 --hks-basis 128
  [ -n "${3:-}" ] && return   # a validation copy: the default limits only
  "$MET" prep "$2/src" -o "$2/m0" --eigenvectors 32 --hks 16 --hks-basis 128 --max-vertices 752 --max-faces 1500
  python3 results/tools/bundle_repad.py 2412 "$2/m0" "$2/m"   # N = 2412, to batch with the rest
}
with_copies() { # manifest dir, retess output, output: its training split plus their two copies
  python3 - "$@" <<'PY'
import json, os, sys
src, copies, out = sys.argv[1:4]
m = json.load(open(src + '/manifest.json')); base = os.path.realpath(src)
m['splits'] = {k: [os.path.join(base, p) for p in v] for k, v in m['splits'].items()}
names = set(os.path.basename(p) for p in m['splits']['train'])
for d in ('d', 'm'):
    dd = os.path.realpath(os.path.join(copies, d, 'train'))
    m['splits']['train'] += [os.path.join(dd, f) for f in sorted(os.listdir(dd)) if f in names]
os.makedirs(out, exist_ok=True); json.dump(m, open(out + '/manifest.json', 'w'))
PY
}
retess "$WORK/prep/human_e32_h16_b128" "$WORK/prep/human_retess"
with_copies "$WORK/prep/human_e32_h16_b128_fd" "$WORK/prep/human_retess" "$WORK/prep/human_b128_fd_rt"
rt=(--preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --rotate up --stretch 0.15
    --config '{"dropout": 0.3}' --epochs 33 -j 1)
"$MET" train --data "$WORK/prep/human_b128_fd_rt" --val-split val_adobe "${rt[@]}" --seed 0 --stop-at 14 --out "$WORK/runs/human_rt_fd_s0"
"$MET" train --data "$WORK/prep/human_b128_fd_rt" --val-split val_adobe "${rt[@]}" --seed 1 --stop-at 13 --out "$WORK/runs/human_rt_fd_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_rt_fd_trio" "$WORK/runs/human_e32_fd_wide/last" \
  "$WORK/runs/human_rt_fd_s0/last" "$WORK/runs/human_rt_fd_s1/last"
# Score A (val_adobe; likewise with the replica trio human_b128_fd_trio, and --turn axes / --turn
# any --turn-seed 0) and score B (val_adobe's bodies Loop x2, prepared at the default limits):
hf=(--up auto --headings 4 --up-score shares --smooth 8 --smooth-crease 0.3 --cut 0.25)
"$MET" eval --data "$WORK/prep/human_e32_h16_b128_fd" --split val_adobe --model "$WORK/runs/human_rt_fd_trio" "${hf[@]}"
retess "$WORK/prep/human_e32_h16_b128_fd" "$WORK/prep/human_val_retess" val_adobe
"$MET" eval --data "$WORK/prep/human_val_retess/d" --split val_adobe --model "$WORK/runs/human_rt_fd_trio" "${hf[@]}"
# Adopted: both small members the same way on every training mesh and their copies, beside the
# shipped wider member, replace the built-in's small members (the test split read once, after):
with_copies "$WORK/prep/human_b128_all" "$WORK/prep/human_retess" "$WORK/prep/human_b128_all_rt"
"$MET" train --data "$WORK/prep/human_b128_all_rt" --val-split val "${rt[@]}" --seed 0 --stop-at 14 --out "$WORK/runs/human_all_rt_s0"
"$MET" train --data "$WORK/prep/human_b128_all_rt" --val-split val "${rt[@]}" --seed 1 --stop-at 13 --out "$WORK/runs/human_all_rt_s1"
target/release/examples/make_ensemble --out "$WORK/runs/human_all_rt/ensemble" \
  "$WORK/runs/human_all_wide/last" "$WORK/runs/human_all_rt_s0/last" "$WORK/runs/human_all_rt_s1/last"
cp "$WORK/runs/human_all_wide/metrics.jsonl" "$WORK/runs/human_all_rt/metrics.jsonl"
export_human human_all_rt human_all_rt_s0 human_all_rt_s1 \
  "Human bodies (Maron et al. 2017): eight parts; the mean of three models, two with heat kernel signatures and trained on re-tessellated copies too; trained on every training mesh"
#
# A SECOND CHAIRS MEMBER AND A THIRD VASES MEMBER (session 26, met at ee4f414, C1 and V3 at -j 1
# side by side, C1p at -j 2 alone), not chosen: each holds out the shipped run's validation
# meshes (fixed_val), so it trains on the shipped members' meshes and the candidate ensemble is
# what would ship; the rule, fixed first: 0.3 points above the shipped model and above the new
# member alone on those meshes (results/second_members_validation.txt).
#   "$MET" prep "$DATA/coseg_chairs" -o "$WORK/prep/coseg_chairs_h16" --hks 16
#   "$MET" prep "$DATA/coseg_vases" -o "$WORK/prep/coseg_vases_l4_h16" --lambda 4 --hks 16
#   fixed_val "$WORK/prep/coseg_chairs_h16" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_h16_fv"
#   fixed_val "$WORK/prep/coseg_chairs" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_fv"
#   fixed_val "$WORK/prep/coseg_vases_l4_h16" "$WORK/runs/coseg_vases" "$WORK/prep/coseg_vases_l4_h16_fv"
#   "$MET" train --data "$WORK/prep/coseg_chairs_h16_fv" --out "$WORK/runs/chairs_C1" "${base1[@]}" \
#     --rotate up --stretch 0.15 --epochs 80 --val-split val -j 1
#   "$MET" train --data "$WORK/prep/coseg_chairs_fv" --out "$WORK/runs/chairs_C1p" "${base1[@]}" \
#     --rotate up --stretch 0.15 --epochs 80 --val-split val -j 2
#   "$MET" train --data "$WORK/prep/coseg_vases_l4_h16_fv" --out "$WORK/runs/vases_V3" "${base1[@]:0:10}" \
#     --seed 2 --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1
#   target/release/examples/export_builtin --run "$WORK/runs/chairs_C1/best" --name c1 --data-set coseg_chairs \
#     --description - --classes back,seat,legs --eval results/coseg_chairs/eval.json --epochs 80 \
#     --preset small --command - --data "$WORK/prep/coseg_chairs_h16" --storage q8 --out "$WORK/q8/C1"
#   (V4: the V3 line with --seed 3 and -j 2; C1p, V3 and V4 exported likewise, V3 and V4 without
#   --classes, with --data "$WORK/prep/coseg_vases_l4_h16"; the pair V3 + V4: 97.31%)
#   target/release/examples/make_ensemble --out "$WORK/runs/chairs_pair" models/chairs "$WORK/q8/C1"
#   target/release/examples/make_ensemble --out "$WORK/runs/vases_trio" models/vases/0 models/vases/1 "$WORK/q8/V3"
#   "$MET" eval --data "$WORK/prep/coseg_chairs_h16_fv" --split val --model "$WORK/runs/chairs_pair"
#   "$MET" eval --data "$WORK/prep/coseg_vases_l4_h16_fv" --split val --model "$WORK/runs/vases_trio"
#
# A WIDE MEMBER FOR CHAIRS AND VASES (session 31, met at 21b2da2, -j 1, the two side by side),
# not chosen: the human set's wider widths on each COSEG recipe, trained with met train --seed 0's
# own draw of validation meshes (the shipped runs'; no --val-split), scored in Q8_0 beside the
# shipped model(s) with the shipped flags; the rule, fixed first: 0.3 points above the shipped
# model(s) and above the wide member alone (results/second_members_validation.txt). Chairs pair
# 98.67% against 99.11%, vases trio 96.81% against 97.75%.
#   wide=(--config '{"d_t": 192, "d_p": 384}' --rotate up --stretch 0.15 -j 1)
#   "$MET" train --data "$WORK/prep/coseg_chairs" --out "$WORK/runs/chairs_wide" "${base[@]}" "${wide[@]}" --epochs 80
#   "$MET" train --data "$WORK/prep/coseg_vases_l4" --out "$WORK/runs/vases_wide" "${base[@]}" "${wide[@]}" --epochs 60
#   (exported with --storage q8 and paired with models/chairs, models/vases/0 and 1 as the session-26
#   members above; evaluated on coseg_chairs_fv and coseg_vases_l4_fv, vases with
#   --smooth-crease 0.1 --cut 8 --cut-convex 0.2)
# HEADINGS OVER THE NEW CUT DEFAULTS (session 31, rule H1), not chosen: --headings 4 and 8 with each
# model's shipped flags: chairs 99.16% / 99.15% against 99.11%, vases 97.73% / 97.73% against 97.75%
# (the bar: 0.3 points; results/coseg_tta_validation.txt).
#   for h in 4 8; do
#     "$MET" eval --data "$WORK/prep/coseg_chairs_fv" --split val --model chairs --headings $h
#     "$MET" eval --data "$WORK/prep/coseg_vases_l4_fv" --split val --model vases --headings $h
#   done
# THE SHAPE DIAMETER AND FOLD COLUMNS ON THE COSEG SETS (session 33, met at 5017861, -j 1, two runs
# side by side; rules S2, A2, A3, C2, D1, D2, D3), none chosen. Every figure, the rules and the exact
# commands: results/coseg_sdf_validation.txt. Vases (S2, --sdf; D1, fold columns): the shipped
# pair's recipes with --stop-at 80, the pair 96.33% / 96.40% against 97.75%. Aliens (A2, --sdf on
# V40): each member higher alone, the pair with the shipped flags 99.21% (99.30% at the best point
# of the G3 grid, A3) against 99.35%. Chairs (C2, --sdf; D2, fold columns; D3, D2 with --seed 1): 98.90%,
# 99.40% (bar 99.41%), and 98.81% against 98.82% for seed 1 on the shipped data.
#   "$MET" prep "$DATA/coseg_vases" -o "$WORK/prep/coseg_vases_l4_sdf" --lambda 4 --sdf
#   fixed_val "$WORK/prep/coseg_vases_l4_sdf" "$WORK/runs/coseg_vases" "$WORK/prep/coseg_vases_l4_sdf_fv"
#   target/release/examples/append_crease --data "$WORK/prep/coseg_vases_l4" --out "$WORK/prep/coseg_vases_l4_folds"
#   fixed_val "$WORK/prep/coseg_vases_l4_folds" "$WORK/runs/coseg_vases" "$WORK/prep/coseg_vases_l4_folds_fv"
#   for d in sdf folds; do for s in 0 1; do
#     "$MET" train --data "$WORK/prep/coseg_vases_l4_${d}_fv" --out "$WORK/runs/coseg_vases_${d}_s$s" \
#       --preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed $s \
#       --rotate up --stretch 0.15 --epochs 150 --val-split val -j 1 --stop-at 80
#   done
#   target/release/examples/make_ensemble --out "$WORK/runs/coseg_vases_${d}_pair" \
#     "$WORK/runs/coseg_vases_${d}_s0/best" "$WORK/runs/coseg_vases_${d}_s1/best"
#   "$MET" eval --data "$WORK/prep/coseg_vases_l4_${d}_fv" --split val --model "$WORK/runs/coseg_vases_${d}_pair" \
#     --smooth-crease 0.1 --cut 8 --cut-convex 0.2
#   done
#   "$MET" prep "$DATA/coseg_aliens" -o "$WORK/prep/coseg_aliens_h16_sdf" --hks 16 --sdf
#   bigger_val "$WORK/prep/coseg_aliens_h16_sdf" "$WORK/runs/coseg_aliens" "$WORK/prep/coseg_aliens_h16_sdf_v40"
#   for s in 0 1; do
#     "$MET" train --data "$WORK/prep/coseg_aliens_h16_sdf_v40" --out "$WORK/runs/coseg_aliens_sdf_v40_s$s" \
#       --preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed $s "${v40[@]}"
#   done
#   target/release/examples/make_ensemble --out "$WORK/runs/aliens_sdf_v40_pair" \
#     "$WORK/runs/coseg_aliens_sdf_v40_s0/last" "$WORK/runs/coseg_aliens_sdf_v40_s1/last"
#   "$MET" eval --data "$WORK/prep/coseg_aliens_h16_sdf_v40" --split val --model "$WORK/runs/aliens_sdf_v40_pair" \
#     --smooth 64 --smooth-crease 0.1 --cut 16 --cut-convex 0        (A3: g3_grid above, aliens creases)
#   Rule Q2 (session 34, met at 2cc2782): the two --sdf members beside the shipped pair's V40
#   counterparts (retrained: equal to session 25's E and E1 bit for bit), 99.47% against 99.35%:
#   for s in 0 1; do
#     "$MET" train --data "$WORK/prep/coseg_aliens_h16_v40" --out "$WORK/runs/coseg_aliens_v40_E$s" \
#       --preset small --lr 5e-4 --batch-size 4 --micro-batch 2 --schedule cosine --seed $s "${v40[@]}"
#   done
#   target/release/examples/make_ensemble --out "$WORK/runs/aliens_v40_quartet" \
#     "$WORK/runs/coseg_aliens_sdf_v40_s0/last" "$WORK/runs/coseg_aliens_sdf_v40_s1/last" \
#     "$WORK/runs/coseg_aliens_v40_E0/last" "$WORK/runs/coseg_aliens_v40_E1/last"
#   "$MET" eval --data "$WORK/prep/coseg_aliens_h16_sdf_v40" --split val --model "$WORK/runs/aliens_v40_quartet" \
#     --smooth 64 --smooth-crease 0.1 --cut 16 --cut-convex 0
#   "$MET" prep "$DATA/coseg_chairs" -o "$WORK/prep/coseg_chairs_sdf" --sdf
#   target/release/examples/append_crease --data "$WORK/prep/coseg_chairs" --out "$WORK/prep/coseg_chairs_folds"
#   for d in sdf folds; do
#     fixed_val "$WORK/prep/coseg_chairs_$d" "$WORK/runs/coseg_chairs" "$WORK/prep/coseg_chairs_${d}_fv"
#     "$MET" train --data "$WORK/prep/coseg_chairs_${d}_fv" --out "$WORK/runs/coseg_chairs_$d" "${base[@]}" \
#       --rotate up --stretch 0.15 --epochs 80 --val-split val -j 1
#     "$MET" eval --data "$WORK/prep/coseg_chairs_${d}_fv" --split val --model "$WORK/runs/coseg_chairs_$d/best"
#   done
#   "$MET" train --data "$WORK/prep/coseg_chairs_folds_fv" --out "$WORK/runs/coseg_chairs_folds_s1" "${base1[@]}" \
#     --rotate up --stretch 0.15 --epochs 80 --val-split val -j 1          (D3; scored as above, best/)
