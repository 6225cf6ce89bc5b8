#!/bin/sh
# The paper's tables for the shipped models on their synthetic test split:
# trains the fixed-identity face baseline with the shipped models' recipe
# (the CNN baseline is shipped: models/cnn.pose), then runs `posetalk eval`
# into $WORK/eval (eval.md, table1.csv ... table4.csv, poses.csv) and draws
# them (`posetalk figures`: table1.png ... table4.png, poses-<speaker>.png).
# Run after scripts/train-default-models.sh (it reuses its dataset).
set -eu
POSETALK=${POSETALK:-build/posetalk}
WORK=${WORK:-build/default-models}
MODELS=${MODELS:-models}
THREADS=${THREADS:-2}
[ -d "$WORK/speakers" ] || "$POSETALK" dataset synth -o "$WORK/speakers" --speakers 5 --minutes 10 --seed 0
[ -f "$WORK/fixed.face" ] || "$POSETALK" train pgface --fixed-identity --data "$WORK/speakers" -o "$WORK/fixed.face" \
  --epochs 20 --stride 3 --seed 0 --threads "$THREADS"
"$POSETALK" eval --data "$WORK/speakers" --posegan "$MODELS/posegan-{speaker}.pose" --cnn "$MODELS/cnn.pose" \
  --pgface "$MODELS/pgface.face" --fixed-identity "$WORK/fixed.face" --out "$WORK/eval"
"$POSETALK" figures --eval "$WORK/eval"
