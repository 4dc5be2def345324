#!/bin/bash
# Several training seeds of several variants of one task on one encoder, each evaluated on the same rollouts: the
# reports bench/seed_table.py compares (docs/results.md, "Over training seeds").
#   [ENCODER_FROM=runs/T_x/model.pt] [CONFIG=config/train/T.yaml] [WORKERS=2] [DIFFICULTIES="d0 d1 d2"] \
#       bench/seed_campaign.sh TASK FAMILY_SUFFIX "VARIANTS" "SEEDS"
#   e.g. bench/seed_campaign.sh stack strong "gcbc goal full hyperzero" "0 1 2"      # CONFIG=config/train/stack_strong.yaml
# Family <variant><suffix>: seed 0's run, bundle and reports are <task>_<variant><suffix>, seed k's
# <task>_<variant><suffix>s<k>. CONFIG defaults to the task's recipe (config/train/<task>.yaml, the camera-augmented
# one). The first run (first variant, first seed) pretrains the encoder unless ENCODER_FROM names one; every other
# run trains its policy stage on that encoder (--encoder-from) with its own --seed, at the config's budget.
# Each step is skipped when done (train.json written, bundle newer than its checkpoint, report kept), so the script
# resumes where it stopped; every step logs to logs/. Evaluation: 50 rollouts per difficulty, seeds 10000+ (the
# training demos use 0-199, 1000-1199, 2000-2199), WORKERS processes each; every report is kept as
# docs/results/<name>_<d>.json (committed).
set -u
task=$1; suffix=$2; variants=$3; seeds=$4
cd "$(dirname "$0")/.."
config=${CONFIG:-config/train/${task}.yaml}
data="data/${task}_d0.hdf5 data/${task}_d1.hdf5 data/${task}_d2.hdf5"
encoder=${ENCODER_FROM:-}
for v in $variants; do
  for s in $seeds; do
    name=${task}_${v}${suffix}; [ "$s" != 0 ] && name=${name}s${s}
    run=runs/$name; bundle=runs/bundles/$name; mkdir -p $run logs docs/results
    args="--variant $v --config $config --seed $s"
    [ -n "$encoder" ] && args="$args --encoder-from $encoder"
    resume=""; [ -f $run/model.pt ] && resume="--resume"
    if [ ! -s $run/train.json ]; then  # written only when hypergoal-train finished
      hypergoal-train --data $data --out $run/model.pt $args $resume --json > logs/train_$name.log 2>&1 \
        && tail -n1 logs/train_$name.log > $run/train.json || continue
    fi
    [ -z "$encoder" ] && encoder=$run/model.pt
    if [ ! $bundle/manifest.yaml -nt $run/model.pt ]; then
      hypergoal-export $run/model.pt --out $bundle --fp16 --force > logs/export_$name.log 2>&1 || continue
    fi
    for d in ${DIFFICULTIES:-d0 d1 d2}; do
      kept=docs/results/${name}_${d}.json
      [ -s $kept ] && continue
      hypergoal-eval --bundle $bundle --task $task --difficulty $d --episodes 50 --seed 10000 \
        --workers ${WORKERS:-2} --out runs/eval/${name}_${d}/report.json --no-progress \
        > logs/eval_${name}_${d}.log 2>&1 && cp runs/eval/${name}_${d}/report.json $kept
    done
  done
done
