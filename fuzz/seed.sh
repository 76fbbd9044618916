#!/usr/bin/env bash
# Builds the seed corpora in fuzz/corpus/ from the repository's own files (real clouds made by the
# demo generator and cropped small, the bundled URDFs, the sample recordings, a manifest, meshes)
# and the hostile corpus in tests/hostile/. Run from anywhere: bash fuzz/seed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
c=fuzz/corpus
rm -rf "$c"; mkdir -p "$c"/{pcd,ply,urdf,recording,manifest,mesh}
cargo build -q --release -p tactile-core --features cli
t=target/release/tactile
tmp=$(mktemp -d)
"$t" demo --out "$tmp/demo.ply" > /dev/null
"$t" crop "$tmp/demo.ply" --min=-0.03,0.45,-0.03 --max 0.03,0.55,0.03 --out "$c/ply/demo_small.ply" > /dev/null
"$t" crop "$tmp/demo.ply" --min=-0.03,0.45,-0.03 --max 0.03,0.55,0.03 --out "$c/pcd/demo_small.pcd" > /dev/null
cp tests/hostile/edge/*.pcd "$c/pcd/"; cp tests/hostile/bad/pcd/* "$c/pcd/"
cp tests/hostile/edge/*.ply "$c/ply/"; cp tests/hostile/bad/ply/* "$c/ply/"
cp assets/rh8d/*.urdf tests/hostile/bad/urdf/* "$c/urdf/"
cp assets/recordings/*.csv tests/hostile/bad/recording/*.csv "$c/recording/"
"$t" dataset init "$tmp" --name seed > /dev/null
cp "$tmp/dataset.toml" "$c/manifest/init.toml"
for d in tests/hostile/bad/manifest/*/; do cp "$d/dataset.toml" "$c/manifest/$(basename "$d").toml"; done
python3 - "$c/mesh" <<'PY'
import struct, sys, os
out = sys.argv[1]
tri = struct.pack("<12f", 0,0,1, 0,0,0, 1,0,0, 0,1,0) + b"\0\0"
open(os.path.join(out, "tri.stl"), "wb").write(b"\0" + b"\0" * 80 + struct.pack("<I", 1) + tri)
open(os.path.join(out, "ascii.stl"), "wb").write(b"\0" + b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n")
open(os.path.join(out, "quad.obj"), "wb").write(b"\1" + b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf -4 -3 -2\n")
open(os.path.join(out, "quad.dae"), "wb").write(b"\2" + b"""<COLLADA><asset><unit meter="0.001"/><up_axis>Y_UP</up_axis></asset><library_geometries><geometry id="g"><mesh><source id="p"><float_array id="a" count="9">0 0 0 1 0 0 0 1 0</float_array><technique_common><accessor source="#a" count="3" stride="3"/></technique_common></source><vertices id="v"><input semantic="POSITION" source="#p"/></vertices><triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles></mesh></geometry></library_geometries><library_visual_scenes><visual_scene id="s"><node><translate>1 0 0</translate><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes></COLLADA>""")
PY
rm -rf "$tmp"
du -sh "$c"/*
