#!/bin/bash
# Train, export and evaluate the models of one task's results table (issue 7), one step after the other.
#   [ENCODER_FROM=runs/T_full/model.pt] bench/table_task.sh TASK "VARIANTS"
#   e.g. bench/table_task.sh pick_place "full gcbc goal hyperzero noshaping"
# A variant trains with config/train/task_chunk8.yaml (a chunk of 8: it beat k = 1 in closed loop, see README);
# "noshaping" is the full variant with task_noshaping.yaml, and a "k1" suffix (fullk1, gcbck1, ...) the variant with
# config/train/task.yaml (k = 1). Runs, bundles and reports are named <task>_<that name>.
# The first variant trains the encoder (stage a); the others reuse it (--encoder-from) at the same policy budget,
# except noshaping: its ablation is the encoder's latent shaping, so it always pretrains its own encoder.
# ENCODER_FROM gives every variant (noshaping excepted) that run's encoder instead: it works as soon as that run has
# finished its pretraining, e.g. to train GCBC while the full variant's policy stage still runs.
# Every step is skipped when done (train.json written, bundle newer than its checkpoint, report kept), so the script
# resumes where it stopped (training itself with --resume); every step logs to logs/. Evaluation: 50 rollouts per
# difficulty, seeds 10000+ (training demos used seeds 0-199, 1000-1199, 2000-2199). Each report is also kept as
# docs/results/<task>_<variant>_<d>.json (committed; bench/results_table.py makes the README table from them).
set -u
task=$1; variants=$2
cd "$(dirname "$0")/.."
data="data/${task}_d0.hdf5 data/${task}_d1.hdf5 data/${task}_d2.hdf5"
first=${ENCODER_FROM:-}
for v in $variants; do
  run=runs/${task}_${v}; bundle=runs/bundles/${task}_${v}; mkdir -p $run logs docs/results
  case $v in
    noshaping) args="--variant full --config config/train/task_noshaping.yaml";;
    *k1) args="--variant ${v%k1} --config config/train/task.yaml";;
    *) args="--variant $v --config config/train/task_chunk8.yaml";;
  esac
  [ -n "$first" ] && [ $v != noshaping ] && args="$args --encoder-from $first"
  resume=""; [ -f $run/model.pt ] && resume="--resume"
  if [ ! -s $run/train.json ]; then  # written only when hypergoal-train finished
    hypergoal-train --data $data --out $run/model.pt $args $resume --json > logs/train_${task}_${v}.log 2>&1 \
      && tail -n1 logs/train_${task}_${v}.log > $run/train.json || continue
  fi
  [ -z "$first" ] && [ $v != noshaping ] && first=$run/model.pt
  if [ ! $bundle/manifest.yaml -nt $run/model.pt ]; then
    hypergoal-export $run/model.pt --out $bundle --force > logs/export_${task}_${v}.log 2>&1 || continue
  fi
  for d in d0 d1 d2; do
    kept=docs/results/${task}_${v}_${d}.json
    [ -s $kept ] && continue
    hypergoal-eval --bundle $bundle --task $task --difficulty $d --episodes 50 --seed 10000 \
      --out runs/eval/${task}_${v}_${d}/report.json --no-progress > logs/eval_${task}_${v}_${d}.log 2>&1 \
      && cp runs/eval/${task}_${v}_${d}/report.json $kept
  done
done
