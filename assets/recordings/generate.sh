#!/usr/bin/env bash
# Regenerates the sample grasp recordings of the demo scene with our own auto-grasp
# (`tactile grasp`): the right RH8D above the lid, palm down, fingers closing onto the ridge band.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build -q -p tactile-core --features cli
tactile=target/debug/tactile
demo=$(mktemp -d)/demo.ply
"$tactile" demo --out "$demo"
# Wrist 0.235 m off the cup's axis at 0.49 m, rotated 90° about Y: fingers point along +X, palm down.
wrist=-0.235,0.49,0,0,0.7071067811865476,0,0.7071067811865476
start=0,0,0,0,-0.05,-0.05,-0.05,-0.05
for fingers in thumb,index thumb,index,middle thumb,index,middle,ring thumb,index,middle,ring,little; do
  n=$(tr ',' '\n' <<<"$fingers" | wc -l)
  "$tactile" grasp --cloud "$demo" --wrist="$wrist" --start="$start" --fingers "$fingers" \
    --out "assets/recordings/demo_${n}_fingers.csv"
done
