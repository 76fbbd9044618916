#!/usr/bin/env python3
"""Writes the hostile-input corpus (committed; rerun to regenerate): files that every reader
must refuse with a clear error naming the file (bad/), and odd but valid inputs that must load
and process without a panic (edge/). `cargo test -p tactile-core --test hostile` runs them."""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def w(path, data):
    full = os.path.join(HERE, path)
    os.makedirs(os.path.dirname(full), exist_ok=True)
    with open(full, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def pcd_header(fields="x y z", size="4 4 4", typ="F F F", count="1 1 1", width=3, height=1, points=None, data="ascii"):
    points = width * height if points is None else points
    return (f"# .PCD v0.7\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {typ}\nCOUNT {count}\n"
            f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {points}\nDATA {data}\n")


# --- PCD ---
w("bad/pcd/empty.pcd", b"")
w("bad/pcd/truncated_header.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y")
w("bad/pcd/truncated_binary.pcd", pcd_header(width=1000, data="binary").encode() + b"\0" * 100)
w("bad/pcd/points_huge.pcd", pcd_header(width=1, points=1000000000000, data="binary").encode() + b"\0" * 12)
w("bad/pcd/width_height_overflow.pcd", pcd_header(width=4294967295, height=4294967295, data="binary").encode() + b"\0" * 12)
w("bad/pcd/counts_disagree.pcd", pcd_header(width=10, points=20) + "0 0 0\n" * 20)
w("bad/pcd/unknown_type.pcd", pcd_header(typ="Q Q Q") + "0 0 0\n" * 3)
w("bad/pcd/size_type_mismatch.pcd", pcd_header(size="3 3 3") + "0 0 0\n" * 3)
w("bad/pcd/count_zero.pcd", pcd_header(count="0 0 0") + "0 0 0\n" * 3)
w("bad/pcd/no_xyz.pcd", pcd_header(fields="a b c") + "0 0 0\n" * 3)
w("bad/pcd/ascii_garbage.pcd", pcd_header() + "0 0 0\n1 x 1\n2 2 2\n")
w("bad/pcd/ascii_short.pcd", pcd_header() + "0 0 0\n1 1\n")
w("bad/pcd/all_nan.pcd", pcd_header() + "nan nan nan\nnan 0 0\ninf 0 0\n")
w("bad/pcd/zero_points.pcd", pcd_header(width=0))
hdr = pcd_header(width=4, data="binary_compressed").encode()
w("bad/pcd/lzf_sizes_lie.pcd", hdr + struct.pack("<II", 1000000, 48) + b"\x01\x02\x03")
w("bad/pcd/lzf_decompressed_too_big.pcd", hdr + struct.pack("<II", 4, 4000000000) + b"\x00\x00\x00\x00")
w("bad/pcd/lzf_back_reference_out_of_range.pcd", hdr + struct.pack("<II", 4, 48) + b"\xe0\xff\xff\x00")
# --- PLY ---
def ply(body, fmt="ascii 1.0", extra=""):
    return f"ply\nformat {fmt}\n{extra}end_header\n" + body
w("bad/ply/empty.ply", b"")
w("bad/ply/huge_vertex_count.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + "\0" * 24)
# A face element before the vertices, so that its lying list length must be read past.
w("bad/ply/huge_list.ply", b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uint int vertex_indices\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + struct.pack("<I", 2147483647) + b"\0" * 20)
w("bad/ply/unknown_format.ply", "ply\nformat binary_middle_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n")
w("bad/ply/truncated_binary.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nend_header\n" + b"\0" * 50)
w("bad/ply/no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n")
w("bad/ply/not_ply.ply", "hello\nworld\n")
w("bad/ply/ascii_too_few.ply", ply("0 0 0\n", extra="element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"))
w("bad/ply/zero_vertices.ply", ply("", extra="element vertex 0\nproperty float x\nproperty float y\nproperty float z\n"))
w("bad/ply/unknown_property_type.ply", ply("0 0 0\n", extra="element vertex 1\nproperty quad x\nproperty float y\nproperty float z\n"))
# --- URDF ---
def robot(body):
    return f'<?xml version="1.0"?>\n<robot name="r">\n{body}\n</robot>\n'
def joint(name, parent, child, kind="revolute", extra=""):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>')
w("bad/urdf/not_xml.urdf", "<robot name='r'><link name='a'>")
w("bad/urdf/empty.urdf", "")
w("bad/urdf/cycle.urdf", robot('<link name="a"/><link name="b"/>' + joint("j1", "a", "b") + joint("j2", "b", "a")))
w("bad/urdf/missing_parent.urdf", robot('<link name="a"/><link name="b"/>' + joint("j1", "nowhere", "b")))
w("bad/urdf/duplicate_links.urdf", robot('<link name="a"/><link name="a"/>'))
w("bad/urdf/two_roots.urdf", robot('<link name="a"/><link name="b"/><link name="c"/>' + joint("j", "a", "b")))
w("bad/urdf/mimic_cycle.urdf", robot('<link name="a"/><link name="b"/><link name="c"/>'
    + joint("j1", "a", "b", extra='<mimic joint="j2"/>') + joint("j2", "b", "c", extra='<mimic joint="j1"/>')))
links = "".join(f'<link name="l{i}"/>' for i in range(401))
chain = "".join(joint(f"j{i}", f"l{i}", f"l{i+1}", extra=(f'<mimic joint="j{i+1}"/>' if i < 399 else "")) for i in range(400))
w("bad/urdf/absurd_mimic_chain.urdf", robot(links + chain.replace('<mimic joint="j399"/>', '<mimic joint="j0"/>')))
w("bad/urdf/nan_origin.urdf", robot('<link name="a"/><link name="b"/>'
    + '<joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="nan 0 0"/></joint>'))
w("bad/urdf/zero_axis.urdf", robot('<link name="a"/><link name="b"/>'
    + '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'))
# --- recordings ---
hdr = "# tactile-recording: 1\n# units: rad\n# hand: right\n# fingers: 2\ntime_s,31,32,33,34,35,36,37,38\n"
w("bad/recording/empty.csv", "")
w("bad/recording/nan.csv", hdr + "0,0,0,0,0,0,0,0,0\n1,0,nan,0,0,0,0,0,0\n")
w("bad/recording/infinity.csv", hdr + "0,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,inf,0,0\n")
w("bad/recording/non_monotonic_time.csv", hdr + "0,0,0,0,0,0,0,0,0\n2,0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0,0\n")
w("bad/recording/unknown_column.csv", hdr.replace("38\n", "38,elbow\n") + "0,0,0,0,0,0,0,0,0,0\n")
w("bad/recording/missing_value.csv", hdr + "0,0,0,0,0,,0,0,0\n")
w("bad/recording/too_many_values.csv", hdr + "0,0,0,0,0,0,0,0,0,0,0\n")
w("bad/recording/newer_version.csv", hdr.replace("recording: 1", "recording: 99") + "0,0,0,0,0,0,0,0,0\n")
w("bad/recording/bad_units.csv", hdr.replace("units: rad", "units: furlongs") + "0,0,0,0,0,0,0,0,0\n")
w("bad/recording/no_samples.csv", hdr)
w("bad/recording/not_json.json", "{\"metadata\": ")
w("bad/recording/json_nan.json", '{"metadata": {"version": 1, "units": "rad", "hand": "right", "cloud": "", "fingers": 2, "T_cloud_wrist": {"xyz": [0,0,0], "quat_xyzw": [0,0,0,1]}}, "samples": [{"time_s": 0, "actuators": [0,0,0,0,0,0,0,0]}, {"time_s": "NaN", "actuators": [0,0,0,0,0,0,0,0]}]}')
# --- dataset manifests (one folder each) ---
w("bad/manifest/newer_schema/dataset.toml", "schema_version = 7\nname = 'x'\n")
w("bad/manifest/not_toml/dataset.toml", "schema_version = = 1\n")
w("bad/manifest/missing_version/dataset.toml", "name = 'x'\n")
w("bad/manifest/duplicate_ids/dataset.toml", "schema_version = 1\n[[object]]\nid = 'a'\n[[object]]\nid = 'a'\n")
w("bad/manifest/escaping_path/dataset.toml", "schema_version = 1\n[[object]]\nid = 'a'\n[[object.cloud]]\npath = '../../etc/passwd'\n")
w("bad/manifest/bad_preset/dataset.toml", "schema_version = 1\n[[object]]\nid = 'a'\npreset = { leaf_size = 7, radius_m = 0.05, normal_threshold = 0.15, variance_threshold = 0.002 }\n")
w("bad/manifest/wrong_types/dataset.toml", "schema_version = 1\n[[object]]\nid = 'a'\nfinger_count = 'five'\n")
# --- meshes ---
w("bad/mesh/lying_count.stl", b"\0" * 80 + struct.pack("<I", 1000000) + b"\0" * 50)
w("bad/mesh/bad_index.obj", "v 0 0 0\nv 1 0 0\nf 1 2 99\n")
w("bad/mesh/bad.dae", "<COLLADA><library_geometries><geometry id='g'><mesh><triangles><p>0 1 2</p></triangles></mesh></geometry></library_geometries></COLLADA>")
# --- edge cases that must work ---
w("edge/one_point.pcd", pcd_header(width=1) + "0.1 0.2 0.3\n")
w("edge/identical_points.pcd", pcd_header(width=50) + "0.1 0.2 0.3\n" * 50)
w("edge/some_nan.pcd", pcd_header(width=4) + "0 0 0\nnan 0 0\n0.001 0 0\n0 0.001 0\n")
w("edge/mixed_line_endings.ply", "ply\r\nformat ascii 1.0\nelement vertex 3\r\nproperty float x\nproperty float y\r\nproperty float z\nend_header\r\n0 0 0\r\n0.001 0 0\n0 0.001 0\r\n")
w("edge/millimetres.pcd", pcd_header(width=3) + "100 200 300\n101 200 300\n100 201 300\n")
