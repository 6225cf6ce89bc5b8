#!/bin/sh
# The paper's personalization on a speaker the shipped models never saw:
# fay (data/speakers/fay.json) joins the five built-in speakers with about
# 3 minutes of training speech, both networks are fine-tuned to her from the
# shipped pretrained models (20 epochs, batch 16), and `posetalk eval`
# scores her test windows; Table 4's classifier learns all six speakers from
# their training clips. Output: $WORK/eval (eval.md, table1-4.csv).
#
#   scripts/evaluate-heldout-speaker.sh    # after building; ~10 minutes on 2 cores
set -eu
POSETALK=${POSETALK:-build/posetalk}
WORK=${WORK:-build/heldout}
MODELS=${MODELS:-models}
THREADS=${THREADS:-2}
mkdir -p "$WORK"
if [ ! -d "$WORK/speakers" ]; then
  "$POSETALK" dataset synth -o "$WORK/speakers.new" --speakers 5 --minutes 10 --seed 0 --force
  # 4.3 minutes in 20 s clips: the 7/1/2 split leaves about 3 minutes to train on.
  "$POSETALK" dataset synth --into "$WORK/speakers.new" --style fay --minutes 4.3 --clip-seconds 20 --seed 0
  mv "$WORK/speakers.new" "$WORK/speakers"
fi
"$POSETALK" dataset info --data "$WORK/speakers"
"$POSETALK" finetune --data "$WORK/speakers" --speaker fay --pose-init "$MODELS/posegan-pretrained.pose" \
  --face-init "$MODELS/pgface.face" -o "$WORK/models" --seed 0 --threads "$THREADS"
"$POSETALK" eval --data "$WORK/speakers" --speaker fay --posegan "$WORK/models/posegan-{speaker}.pose" \
  --pgface "$WORK/models/pgface-{speaker}.face" --out "$WORK/eval"
