#!/usr/bin/env bash
# Reproduces the weights shipped in src/rio3d/data/ (see docs/model-card.md).
#   scripts/train_shipped_models.sh [DATA_DIR] [RUN_DIR] [DATA_DIR_2] [DATA_DIR_3]
# About 2 hours on 2 CPU cores, 16 GB of data and 12 GB of training-patch cache.
set -euo pipefail
cd "$(dirname "$0")/.."
R=${RIO3D:-.venv/bin/rio3d}
D=${1:-data/train40}
O=${2:-runs/shipped}
C=$O/cache
# 40 default scenes with RGB-D sequences; only the 32 of the train split are used
$R synth "$D" --scenes 40 --seed 100 --workers 2
$R train "$D" --model rio --stage static --out "$O/rio-static" --epochs 6 --steps 200 --cache "$C" --workers 2
$R train "$D" --model rio --stage dynamic --init "$O/rio-static/model.pt" --out "$O/rio-dynamic" --epochs 5 --steps 200 --cache "$C" --workers 2
# rio's dynamic stage again, every layer, on re-localization's own keypoint pairs of 30 rooms
# of the current generator (24 in the train split), with near and mined negatives
D5=${3:-data/train30-v5}
$R synth "$D5" --scenes 30 --seed 7070 --no-sequence --workers 2
$R train "$D5" --model rio --stage dynamic --init "$O/rio-dynamic/model.pt" --out "$O/rio-mined" --epochs 10 --steps 200 --cache "$O/cache-v5" --workers 2 --near-share 0.5 --mined-share 0.5 --pair-keypoints uniform --lattice --train-encoders --lr 3e-4
# rio-static: a static stage of its own on a corpus of the current generator with RGB-D
# sequences (24 scenes in the train split), on lattice-centred patches (evaluated densely)
DS=${4:-data/train30s-v5}
$R synth "$DS" --scenes 30 --seed 6363 --workers 2
$R train "$DS" --model rio --stage static --out "$O/rio-static-lat" --epochs 6 --steps 200 --cache "$O/cache-static-lat" --workers 2 --lattice
$R train "$D" --model 3dmatch --stage static --out "$O/3dmatch-static" --epochs 4 --steps 200 --cache "$C"
$R train "$D" --model 3dmatch --stage dynamic --init "$O/3dmatch-static/model.pt" --out "$O/3dmatch-dynamic" --epochs 4 --steps 200 --cache "$C"
$R train "$D" --model rio-60 --stage static --out "$O/rio60" --epochs 4 --steps 200 --cache "$C"
$R train "$D" --model rio-120 --stage static --out "$O/rio120" --epochs 4 --steps 200 --cache "$C"
# the package's weights are copied in by hand (rio3d train --install writes only to the
# user cache, $RIO3D_CACHE/models)
P=src/rio3d/data
cp "$O/rio-static-lat/model.pt" "$P/rio-static.pt"
cp "$O/rio-mined/model.pt" "$P/rio.pt"
cp "$O/3dmatch-dynamic/model.pt" "$P/3dmatch.pt"
cp "$O/rio60/model.pt" "$P/rio-60.pt"
cp "$O/rio120/model.pt" "$P/rio-120.pt"
# the verifier's ranker: fitted on fpfh's and rio's recorded choices in train30-v5 at two
# RANSAC seeds, with the ranker off (the development sets stay unseen by it), with the
# package's rio as copied in above
for s in 0 1; do
$R benchmark "$D5" --split all --methods fpfh,rio --seed $s --verify-ranker off --verify-record --workers 2 --out "$O/tr30-rec-s$s"
done
$R train-verifier "$O/tr30-rec-s0" "$O/tr30-rec-s1" --methods fpfh,rio --out "$P/verifier.json"
