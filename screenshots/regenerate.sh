#!/usr/bin/env bash
# Regenerates every image in screenshots/ with the app's headless renderer (no window, no X
# server; Mesa's lavapipe is enough). Run from anywhere: bash screenshots/regenerate.sh
set -euo pipefail
cd "$(dirname "$0")/.."
# PROFILE=debug uses the debug build (the same images, rendered slower, no release build).
profile="${PROFILE:-release}"
if [ "$profile" = release ]; then
  cargo build --release -p tactile-workbench
else
  cargo build -p tactile-workbench
fi
bin=target/$profile/tactile-workbench
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
out=screenshots

# The embedded demo scene with the paper's defaults and colours (what `cargo run --release` opens).
"$bin" --screenshot "$out/demo-paper.png"
# abs_ny colormap with normal glyphs and a pinned point: the inspector and its r-sphere.
"$bin" --screenshot "$out/demo-abs-ny-picked.png" --colour-mode abs-ny --show-normals --select-point 2627
# The hand-sized cup in metres with its own parameters: the knurled band on its wall.
"$bin" --screenshot "$out/demo-hand-cup.png" --demo hand-cup
# Eye-dome lighting (View ▸ Eye-dome lighting) over the paper's colours: the points read as surfaces.
"$bin" --screenshot "$out/demo-eye-dome.png" --eye-dome
# Grey variance on a log colormap.
"$bin" --screenshot "$out/demo-variance.png" --colour-mode variance

# The right RH8D replaying the 5-finger sample grasp on the lid: contacts and tactile readouts.
"$bin" --screenshot "$out/demo-hand-grasp.png" --recording assets/recordings/demo_5_fingers.csv --fit-hand

# The hand-sized cup grasped by the auto-grasp (thumb, index, middle): the pose chosen beside the
# cup, each finger's tactile image of the knurled band; and its replay.
"$bin" --screenshot "$out/hand-cup-grasp.png" --demo hand-cup --recording assets/recordings/hand_cup_3_fingers.csv --fit-hand --camera=180,35 --eye-dome
# All five fingers wrapping the cup, the thumb over the lid on the far side.
"$bin" --screenshot "$out/hand-cup-grasp-5.png" --demo hand-cup --recording assets/recordings/hand_cup_5_fingers.csv --fit-hand --camera=0,35 --eye-dome
"$bin" --record "$out/hand-cup-replay.gif" --demo hand-cup --recording assets/recordings/hand_cup_3_fingers.csv --fit-hand --camera=180,35 --eye-dome --view-only --size 640x400 --record-frames 16

# Live mode: the simulated hand (tactile sim-hand) holding the 3-finger grasp's last pose, mirrored
# over the hand-sized cup at that grasp's wrist pose, with its contacts and readouts.
cargo build -q --profile "${profile/debug/dev}" -p tactile-core --features cli
link=$(mktemp -u)
"target/$profile/tactile" sim-hand --link "$link" --recording assets/recordings/hand_cup_3_fingers.csv --once --seconds 60 > /dev/null &
sim=$!
while [ ! -L "$link" ]; do sleep 0.1; done
wrist=$(sed -n 's/^# T_cloud_wrist: //p' assets/recordings/hand_cup_3_fingers.csv | tr ' ' ,)
sleep 4  # the recording played through to its last pose
"$bin" --screenshot "$out/live-hand.png" --demo hand-cup --live "$link" --hand-pose="$wrist" --fit-hand --camera=180,35 --eye-dome
kill "$sim"

# The same grasp as an animated replay of the 3D view (and no panels).
"$bin" --record "$out/demo-hand-replay.gif" --recording assets/recordings/demo_5_fingers.csv --fit-hand --view-only --size 640x400 --record-frames 16

# Manual posing: the hand see-through over the cup, with the wrist gizmo (arrows move, rings turn).
"$bin" --screenshot "$out/demo-hand-gizmo.png" --hand-pose=-0.235,0.49,0,0,0.7071067811865476,0,0.7071067811865476 --see-through --fit-hand

# A robot that is not an RH8D: the sample gripper (a mimic finger, a GLB mesh) closing on a ball
# by its joint recording, its pads found automatically, with their contacts and readouts.
g=assets/robots/gripper
"$bin" --screenshot "$out/gripper-joint-recording.png" "$g/gripper.urdf" "$g/ball.ply" --recording "$g/close.csv" --time 1.4 --radius 0.004

# A real RealSense cloud from the paper's dataset, with the paper's parameters for it.
seed=../shared/data/seed-clouds
if [ -f "$seed/cup_1.pcd" ]; then
  "$bin" --screenshot "$out/cup_1-paper.png" "$seed/cup_1.pcd" --radius 0.05 --normal-threshold 0.15 --variance-threshold 0.002
  # The dataset browser on the seed clouds (linked into a scratch dataset, Table 3 presets).
  ds=$(mktemp -d)
  mkdir -p "$ds/clouds"
  for f in cup_1 cup_2 beverage_1 beverage_2 cap_1 cap_2 vc_1 vc_2; do ln -s "$(realpath "$seed/$f.pcd")" "$ds/clouds/$f.pcd"; done
  cargo run --profile "${profile/debug/dev}" -q -p tactile-core --features cli --bin tactile -- dataset init "$ds" --name "seed clouds" > /dev/null
  sed -i 's/^material = ""/material = "plastic"/' "$ds/dataset.toml"
  "$bin" --screenshot "$out/dataset-browser.png" "$ds"
  rm -rf "$ds"
else
  echo "note: $seed is absent; cup_1-paper.png and dataset-browser.png left as they are"
fi
# The real window, driven by the window tour test (Xvfb and xdotool): a lassoed dataset view and
# the workbench's own file dialog exporting the labelled cloud.
if command -v Xvfb > /dev/null && command -v xdotool > /dev/null && command -v import > /dev/null; then
  tour=$(mktemp -d)
  TOUR_SHOTS="$tour" cargo test -q -p tactile-workbench --test window_tour > /dev/null
  cp "$tour/4-annotated.png" "$out/window-annotated.png"
  cp "$tour/5-export-dialog.png" "$out/window-export-dialog.png"
  rm -rf "$tour"
else
  echo "note: Xvfb, xdotool or ImageMagick missing; the window-*.png images left as they are"
fi
ls -l "$out"/*.png "$out"/*.gif
