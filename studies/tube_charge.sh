#!/bin/sh
# Net charge of the tube grains vs tube angle and vs tube length (all grains and the cup),
# docs/tube.md, "Study: net charge vs tube angle and tube length": runs both sweeps (each run on
# 2 MPI ranks), draws each study's plots and the two charge plots
#   runs/study-tube-angle/plots/charge_vs_angle.png, runs/study-tube-length/plots/charge_vs_length.png
# Usage (from the repository root): sh studies/tube_charge.sh [--quick]
set -e
here=$(dirname "$0")
for study in tube_angle tube_length; do
    python -m driver study "$here/$study.yaml" run "$@"
    python -m driver study "$here/$study.yaml" plot "$@"
done
python -m analysis.tube_study runs/study-tube-angle runs/study-tube-length
