#!/bin/bash
# Train, export and evaluate the models of one task's results table (issue 7), one step after the other.
#   [CONFIG=config/train/task.yaml] bench/table_task.sh TASK "VARIANTS"
#   e.g. bench/table_task.sh pick_place "full gcbc goal hyperzero noshaping"
# CONFIG defaults to config/train/task_chunk8.yaml (chunk of 8: it beat k = 1 in closed loop, see README).
# The first variant trains the encoder (stage a); the others reuse it (--encoder-from) at the same policy budget.
# Runs resume where they stopped; every step logs to logs/. Evaluation: 50 rollouts per difficulty, seeds 10000+
# (training demos used seeds 0-199, 1000-1199, 2000-2199).
set -u
task=$1; variants=$2
cd "$(dirname "$0")/.."
data="data/${task}_d0.hdf5 data/${task}_d1.hdf5 data/${task}_d2.hdf5"
first=""
for v in $variants; do
  run=runs/${task}_${v}; mkdir -p $run logs
  case $v in
    noshaping) args="--variant full --config config/train/task_noshaping.yaml";;
    *) args="--variant $v --config ${CONFIG:-config/train/task_chunk8.yaml}";;
  esac
  [ -n "$first" ] && args="$args --encoder-from runs/${task}_${first}/model.pt"
  resume=""; [ -f $run/model.pt ] && resume="--resume"
  if [ ! -s $run/train.json ]; then  # written only when hypergoal-train finished
    hypergoal-train --data $data --out $run/model.pt $args $resume --json > logs/train_${task}_${v}.log 2>&1 \
      && tail -n1 logs/train_${task}_${v}.log > $run/train.json
  fi
  [ -z "$first" ] && first=$v
  hypergoal-export $run/model.pt --out runs/bundles/${task}_${v} --force > logs/export_${task}_${v}.log 2>&1 || continue
  for d in d0 d1 d2; do
    hypergoal-eval --bundle runs/bundles/${task}_${v} --task $task --difficulty $d --episodes 50 --seed 10000 \
      --out runs/eval/${task}_${v}_${d}/report.json --no-progress > logs/eval_${task}_${v}_${d}.log 2>&1
  done
done
