#!/bin/sh
# Trains the models posetalk ships (models/*.pose, models/*.face) from
# nothing but this machine, reproducibly (seed 0, 2 threads: the same bytes
# on the same machine kind): the five built-in synthetic speakers, PoseGAN
# pretrained on all of them and fine-tuned to each (the paper's
# personalization; the pretrained one is shipped too, for `posetalk
# finetune` to a new person), the CNN baseline (PoseGAN's generator without
# the GAN loss, for `synth --pose-model cnn` and `eval`), PGFace on all of
# them, and its baseline with the identity fixed (for `eval`'s Table 3).
# The speakers' clips are heard through random channels and voices and the
# models hear the phonetic features (docs/features.md); PoseGAN
# trains on two takes of each window (noise input, variety loss, L_amp:
# docs/learning.md), so its windows are taken every 20 frames, not 10; each
# PoseGAN then calibrates its speakers' motion postfilter on the training and
# validation clips (`posetalk model calibrate` does it again for a model).
#
#   scripts/train-default-models.sh        # after building; 16-40 minutes on 2 cores (16 on 2026-12-22)
set -eu
POSETALK=${POSETALK:-build/posetalk}
WORK=${WORK:-build/default-models}
OUT=${OUT:-models}
THREADS=${THREADS:-2}
mkdir -p "$WORK" "$OUT"
"$POSETALK" dataset synth -o "$WORK/speakers" --speakers 5 --minutes 10 --seed 0 --force
"$POSETALK" train posegan --data "$WORK/speakers" -o "$OUT/posegan-pretrained.pose" --epochs 30 --stride 20 \
  --seed 0 --threads "$THREADS"
for speaker in ada boris chen dana emil; do
  "$POSETALK" train posegan --data "$WORK/speakers" --speaker "$speaker" --init "$OUT/posegan-pretrained.pose" \
    -o "$OUT/posegan-$speaker.pose" --epochs 20 --batch 16 --stride 20 --seed 0 --threads "$THREADS"
done
"$POSETALK" train posegan --no-gan --data "$WORK/speakers" -o "$OUT/cnn.pose" --epochs 30 --stride 20 \
  --seed 0 --threads "$THREADS"
"$POSETALK" train pgface --data "$WORK/speakers" -o "$OUT/pgface.face" --epochs 20 --stride 3 --seed 0 --threads "$THREADS"
"$POSETALK" train pgface --fixed-identity --data "$WORK/speakers" -o "$OUT/pgface-fixed-identity.face" --epochs 20 \
  --stride 3 --seed 0 --threads "$THREADS"
