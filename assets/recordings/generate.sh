#!/usr/bin/env bash
# Regenerates the sample grasp recordings with our own auto-grasp (`tactile grasp`): on the demo
# scene, the right RH8D above the lid, palm down, fingers closing onto the ridge band; on the
# hand-sized cup, the wrist pose chosen by `grasp --auto`.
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

# The hand-sized cup, in metres: the auto-grasp chooses the wrist pose beside the cup (palm
# towards it), approaches from 12 cm out and closes thumb+index, + middle, + ring, + little
# until each touches. Two and three fingers grasp low (the hand centred 3 cm up), so that the
# thumb and index land on the knurled band; four and five at the height the grasp chooses.
cup=$(dirname "$demo")/hand-cup.ply
"$tactile" demo --scene hand-cup --out "$cup"
for fingers in thumb,index thumb,index,middle thumb,index,middle,ring thumb,index,middle,ring,little; do
  n=$(tr ',' '\n' <<<"$fingers" | wc -l)
  target=()
  if [ "$n" -le 3 ]; then target=(--target 0,0.03,0); fi
  "$tactile" grasp --cloud "$cup" --auto "${target[@]}" --fingers "$fingers" \
    --out "assets/recordings/hand_cup_${n}_fingers.csv"
done
