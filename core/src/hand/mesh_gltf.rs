//! glTF 2.0 meshes, text (`.gltf`) or binary (`.glb`), through the `gltf` crate.
//!
//! Every triangle primitive (triangles, strips and fans) of the meshes the default scene's nodes
//! instantiate is read, with the nodes' transforms applied (all meshes when there is no scene).
//! glTF is in metres; its Y-up convention is not applied, as RViz reads a mesh in the link's
//! frame. Buffers come from the GLB's binary chunk, a file beside the mesh or a base64 `data:`
//! URI. Before anything is read, every buffer view and accessor used is checked against the
//! bytes that back it, so a file that lies about its lengths is an error, never a crash.

use std::path::Path;

use base64::Engine as _;
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::mesh_file::TriangleMesh;
use crate::error::Error;

fn problem(source: &str, message: impl Into<String>) -> Error {
    Error::Model {
        source_name: source.to_owned(),
        message: message.into(),
    }
}

/// Deepest node nesting followed; deeper is taken as a malformed file.
const MAX_NODE_DEPTH: usize = 256;

type Mat4 = [[f32; 4]; 4];

/// `a · b` for column-major 4×4 matrices (glTF's layout: `m[column][row]`).
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    std::array::from_fn(|c| std::array::from_fn(|r| (0..4).map(|k| a[k][r] * b[c][k]).sum()))
}

fn apply(m: &Mat4, p: [f32; 3]) -> [f32; 3] {
    std::array::from_fn(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
}

/// True when the transform mirrors (negative determinant of its 3×3 part): winding flips.
fn mirrors(m: &Mat4) -> bool {
    let d = m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
    d < 0.0
}

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Parses a glTF or GLB file's bytes; `dir` is where external buffers are looked up.
pub fn parse_gltf(bytes: &[u8], source: &str, dir: Option<&Path>) -> Result<TriangleMesh, Error> {
    let gltf = gltf::Gltf::from_slice(bytes)
        .map_err(|e| problem(source, format!("not a readable glTF file: {e}")))?;
    let buffers = load_buffers(&gltf, source, dir)?;
    check_views(&gltf, source)?;
    let mut instances: Vec<(gltf::Mesh<'_>, Mat4)> = Vec::new();
    let scene = gltf.default_scene().or_else(|| gltf.scenes().next());
    match scene {
        Some(scene) => {
            let mut stack: Vec<(gltf::Node<'_>, Mat4, usize)> =
                scene.nodes().map(|n| (n, IDENTITY, 0)).collect();
            while let Some((node, parent, depth)) = stack.pop() {
                if depth > MAX_NODE_DEPTH {
                    return Err(problem(
                        source,
                        format!("nodes nest deeper than {MAX_NODE_DEPTH} levels"),
                    ));
                }
                let m = mul(&parent, &node.transform().matrix());
                if m.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(problem(
                        source,
                        format!("node {} has a non-finite transform", node.index()),
                    ));
                }
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh, m));
                }
                stack.extend(node.children().map(|c| (c, m, depth + 1)));
            }
        }
        None => instances.extend(gltf.meshes().map(|m| (m, IDENTITY))),
    }
    let mut out = TriangleMesh::default();
    for (mesh, m) in instances {
        for primitive in mesh.primitives() {
            read_primitive(&primitive, &buffers, &m, &mut out, source)?;
        }
    }
    if out.triangles.is_empty() {
        return Err(problem(source, "the mesh has no triangles"));
    }
    Ok(out)
}

/// The bytes of every buffer, each at least as long as it declares.
fn load_buffers(
    gltf: &gltf::Gltf,
    source: &str,
    dir: Option<&Path>,
) -> Result<Vec<Vec<u8>>, Error> {
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
        let k = buffer.index();
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                problem(
                    source,
                    format!("buffer {k} refers to a binary chunk the file does not have"),
                )
            })?,
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (_, encoded) = rest.split_once(";base64,").ok_or_else(|| {
                        problem(
                            source,
                            format!("buffer {k}: only base64 data URIs are read"),
                        )
                    })?;
                    base64::engine::general_purpose::STANDARD
                        .decode(encoded)
                        .map_err(|e| problem(source, format!("buffer {k}: bad base64: {e}")))?
                } else {
                    let path = dir.map_or_else(|| Path::new(uri).to_path_buf(), |d| d.join(uri));
                    std::fs::read(&path).map_err(|e| {
                        problem(
                            source,
                            format!("buffer {k}: cannot read '{}': {e}", path.display()),
                        )
                    })?
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(problem(
                source,
                format!(
                    "buffer {k} holds {} bytes but declares {}",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// Every buffer view lies inside its buffer.
fn check_views(gltf: &gltf::Gltf, source: &str) -> Result<(), Error> {
    for view in gltf.views() {
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|e| e > view.buffer().length()) {
            return Err(problem(
                source,
                format!(
                    "buffer view {} ({} bytes at {}) runs past its buffer's {} bytes",
                    view.index(),
                    view.length(),
                    view.offset(),
                    view.buffer().length()
                ),
            ));
        }
    }
    Ok(())
}

/// An accessor's elements lie inside its view, sparse parts included.
fn check_accessor(accessor: &gltf::Accessor<'_>, source: &str) -> Result<(), Error> {
    let what = format!("accessor {}", accessor.index());
    let fits = |offset: usize, stride: usize, count: usize, size: usize, length: usize| {
        count == 0
            || stride
                .checked_mul(count - 1)
                .and_then(|s| s.checked_add(offset))
                .and_then(|s| s.checked_add(size))
                .is_some_and(|end| end <= length)
    };
    let size = accessor.size();
    if let Some(view) = accessor.view() {
        let stride = view.stride().unwrap_or(size);
        if !fits(
            accessor.offset(),
            stride,
            accessor.count(),
            size,
            view.length(),
        ) {
            return Err(problem(
                source,
                format!(
                    "{what}: {} elements of {size} bytes do not fit buffer view {} ({} bytes)",
                    accessor.count(),
                    view.index(),
                    view.length()
                ),
            ));
        }
    }
    if let Some(sparse) = accessor.sparse() {
        let count = sparse.count();
        let indices = sparse.indices();
        let index_size = match indices.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let values = sparse.values();
        let ok = fits(
            indices.offset(),
            index_size,
            count,
            index_size,
            indices.view().length(),
        ) && fits(values.offset(), size, count, size, values.view().length());
        if !ok {
            return Err(problem(
                source,
                format!("{what}: its sparse indices or values run past their buffer views"),
            ));
        }
    }
    Ok(())
}

fn read_primitive(
    primitive: &gltf::Primitive<'_>,
    buffers: &[Vec<u8>],
    m: &Mat4,
    out: &mut TriangleMesh,
    source: &str,
) -> Result<(), Error> {
    let mode = primitive.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(());
    }
    let Some(positions) = primitive.get(&gltf::Semantic::Positions) else {
        return Err(problem(source, "a primitive has no POSITION attribute"));
    };
    if positions.data_type() != DataType::F32 || positions.dimensions() != Dimensions::Vec3 {
        return Err(problem(
            source,
            format!(
                "accessor {}: POSITION must be three floats, it is {:?} {:?}",
                positions.index(),
                positions.dimensions(),
                positions.data_type()
            ),
        ));
    }
    check_accessor(&positions, source)?;
    if let Some(indices) = primitive.indices() {
        let integral = matches!(
            indices.data_type(),
            DataType::U8 | DataType::U16 | DataType::U32
        );
        if !integral || indices.dimensions() != Dimensions::Scalar {
            return Err(problem(
                source,
                format!(
                    "accessor {}: indices must be unsigned integer scalars",
                    indices.index()
                ),
            ));
        }
        check_accessor(&indices, source)?;
    }
    let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let base = out.positions_m.len();
    let Some(read) = reader.read_positions() else {
        return Err(problem(source, "a primitive's positions cannot be read"));
    };
    for p in read {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(problem(source, "a vertex position is not finite"));
        }
        out.positions_m.push(apply(m, p));
    }
    let count = out.positions_m.len() - base;
    let order: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..count as u32).collect(),
    };
    if let Some(bad) = order.iter().find(|&&i| i as usize >= count) {
        return Err(problem(
            source,
            format!("index {bad} is past the primitive's {count} vertices"),
        ));
    }
    let triangles: Vec<[u32; 3]> = match mode {
        Mode::Triangles => order.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        Mode::TriangleStrip => order
            .windows(3)
            .enumerate()
            .map(|(k, t)| {
                if k % 2 == 0 {
                    [t[0], t[1], t[2]]
                } else {
                    [t[1], t[0], t[2]]
                }
            })
            .collect(),
        _ => (2..order.len())
            .map(|k| [order[0], order[k - 1], order[k]])
            .collect(),
    };
    let flip = mirrors(m);
    let offset = base as u32;
    out.triangles.extend(triangles.into_iter().map(|[a, b, c]| {
        if flip {
            [a + offset, c + offset, b + offset]
        } else {
            [a + offset, b + offset, c + offset]
        }
    }));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A GLB holding one triangle (or a quad as two), written by hand following the glTF 2.0
    /// binary layout: a 12-byte header, a JSON chunk and a BIN chunk, each 4-byte aligned.
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut j = json.as_bytes().to_vec();
        while !j.len().is_multiple_of(4) {
            j.push(b' ');
        }
        let mut b = bin.to_vec();
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        let total = 12 + 8 + j.len() + 8 + b.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(j.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&j);
        out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&b);
        out
    }

    fn triangle_bin() -> Vec<u8> {
        let mut bin = Vec::new();
        for v in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        for i in [0u16, 1, 2] {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        bin
    }

    fn triangle_json(node: &str, index_count: usize) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{node}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
            "buffers":[{{"byteLength":42}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},
                           {{"buffer":0,"byteOffset":36,"byteLength":6}}],
            "accessors":[
              {{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                "min":[0,0,0],"max":[1,1,0]}},
              {{"bufferView":1,"componentType":5123,"count":{index_count},"type":"SCALAR"}}]}}"#
        )
    }

    #[test]
    fn a_glb_triangle_is_read_with_its_node_transform() {
        let json = triangle_json(r#"{"mesh":0,"translation":[0,0,0.5],"scale":[2,2,2]}"#, 3);
        let mesh = parse_gltf(&glb(&json, &triangle_bin()), "t.glb", None).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(
            mesh.positions_m,
            vec![[0.0, 0.0, 0.5], [2.0, 0.0, 0.5], [0.0, 2.0, 0.5]]
        );
    }

    #[test]
    fn a_mirroring_node_keeps_the_triangles_facing_out() {
        let json = triangle_json(r#"{"mesh":0,"scale":[-1,1,1]}"#, 3);
        let mesh = parse_gltf(&glb(&json, &triangle_bin()), "t.glb", None).unwrap();
        assert_eq!(mesh.triangles, vec![[0, 2, 1]]);
    }

    #[test]
    fn an_accessor_longer_than_its_view_is_refused() {
        let json = triangle_json(r#"{"mesh":0}"#, 9);
        let e = parse_gltf(&glb(&json, &triangle_bin()), "t.glb", None).unwrap_err();
        assert!(e.to_string().contains("accessor 1"), "{e}");
    }

    #[test]
    fn a_short_binary_chunk_is_refused() {
        let json = triangle_json(r#"{"mesh":0}"#, 3);
        let e = parse_gltf(&glb(&json, &triangle_bin()[..20]), "t.glb", None).unwrap_err();
        assert!(e.to_string().contains("declares 42"), "{e}");
    }

    #[test]
    fn a_text_gltf_with_a_data_uri_buffer_is_read() {
        let data = base64::engine::general_purpose::STANDARD.encode(triangle_bin());
        let json = triangle_json(r#"{"mesh":0}"#, 3).replace(
            r#""byteLength":42}"#,
            &format!(r#""byteLength":42,"uri":"data:application/octet-stream;base64,{data}"}}"#),
        );
        let mesh = parse_gltf(json.as_bytes(), "t.gltf", None).unwrap();
        assert_eq!(mesh.positions_m.len(), 3);
        assert_eq!(mesh.triangles.len(), 1);
    }

    #[test]
    fn garbage_is_an_error() {
        assert!(parse_gltf(b"glTF\x02\0\0\0", "t.glb", None).is_err());
        assert!(parse_gltf(b"{}", "t.gltf", None).is_err());
    }
}
