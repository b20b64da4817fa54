#!/usr/bin/env bash
# Score a finished run on the test split (as is, and turned about the up axis), copy its
# metrics into results/<set>/, and export it as the built-in model models/<name>/ (f16,
# checked against f32 on the test split).
#   results/export.sh SET NAME "DESCRIPTION" CLASSES|- EPOCHS "TRAIN COMMAND" [WORK]
# UP=auto (or z) scores the test split with that `--up` and makes it the model's default;
# HEADINGS=K, UP_SCORE=shares, SMOOTH=K, SMOOTH_CREASE=S, CUT=W and CUT_CONVEX=F the same for `--headings`,
# `--up-score`, `--smooth`, `--smooth-crease`, `--cut` and `--cut-convex`; PRESET=TEXT the card's preset (default small);
# STORAGE=q8 stores the weights in 8 bits (Q8_0) instead of f16, checked against f32 the same way.
set -euo pipefail
set_name=$1 name=$2 description=$3 classes=$4 epochs=$5 command=$6 work=${7:-work}
MET=${MET:-target/release/met}
export CANDLE_NUM_THREADS=${CANDLE_NUM_THREADS:-1}
# RUN=NAME and PREP=NAME take the run folder and prepared data from $WORK/runs/NAME and
# $WORK/prep/NAME instead of SET's.
run=$work/runs/${RUN:-$set_name} data=$work/prep/${PREP:-$set_name}
# CHECKPOINT=last exports the run's last epoch (default: best/, the best validation epoch).
model=$run
[ -n "${CHECKPOINT:-}" ] && model=$run/$CHECKPOINT
mkdir -p "results/$set_name"
usage_args=()
[ -n "${UP:-}" ] && usage_args=(--up "$UP")
[ -n "${HEADINGS:-}" ] && usage_args+=(--headings "$HEADINGS")
[ -n "${UP_SCORE:-}" ] && usage_args+=(--up-score "$UP_SCORE")
[ -n "${SMOOTH:-}" ] && usage_args+=(--smooth "$SMOOTH")
[ -n "${SMOOTH_CREASE:-}" ] && usage_args+=(--smooth-crease "$SMOOTH_CREASE")
[ -n "${CUT:-}" ] && usage_args+=(--cut "$CUT")
[ -n "${CUT_CONVEX:-}" ] && usage_args+=(--cut-convex "$CUT_CONVEX")
"$MET" eval --data "$data" --model "$model" "${usage_args[@]}" > "results/$set_name/eval.json" 2> "results/$set_name/eval.txt"
"$MET" eval --data "$data" --model "$model" "${usage_args[@]}" --turn > "results/$set_name/eval_turned.json" 2> "results/$set_name/eval_turned.txt"
cp "$run/metrics.jsonl" "results/$set_name/metrics.jsonl"
class_args=()
storage_args=()
[ -n "${STORAGE:-}" ] && storage_args=(--storage "$STORAGE")
[ "$classes" != "-" ] && class_args=(--classes "$classes")
target/release/examples/export_builtin --run "$model" --name "$name" --data-set "$set_name" \
  --description "$description" "${class_args[@]}" --eval "results/$set_name/eval.json" \
  --eval-turned "results/$set_name/eval_turned.json" --epochs "$epochs" --preset "${PRESET:-small}" \
  --command "$command" --data "$data" --out "models/$name" "${usage_args[@]}" "${storage_args[@]}"
