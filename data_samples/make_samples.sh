#!/usr/bin/env bash
# Regenerates every sample in this folder (synthetic: the `plant` preset, see README.md).
# Usage: bash data_samples/make_samples.sh   (needs rigid installed)
set -euo pipefail
cd "$(dirname "$0")"
for fmt in csv.gz mcap; do
  rigid simulate --preset plant --excitation heave --stroke 2mm  --sweep 1:7 --duration 60 --rate 500  --noise --seed 2  -o "plant_heave_2mm.$fmt"
  rigid simulate --preset plant --excitation heave --stroke 6mm  --sweep 1:7 --duration 60 --rate 1000 --noise --seed 6  -o "plant_heave_6mm.$fmt"
  rigid simulate --preset plant --excitation heave --stroke 10mm --sweep 1:7 --duration 60 --rate 500  --noise --seed 10 --no-flows -o "plant_heave_10mm_noflows.$fmt"
  rigid simulate --preset plant --excitation pitch --stroke 4mm  --sweep 1:7 --duration 60 --rate 500  --noise --seed 4  -o "plant_pitch_4mm.$fmt"
done
# the demo sample shipped inside the package (rigid demo) is the 6 mm heave sweep
cp plant_heave_6mm.csv.gz ../rigid/data/demo_heave_6mm.csv.gz
cp plant_heave_6mm.rig.toml ../rigid/data/demo_heave_6mm.rig.toml
