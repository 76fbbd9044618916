//! Triangle meshes referenced by URDF visuals and collisions: STL (binary and ASCII), Wavefront
//! OBJ, COLLADA (DAE) and glTF 2.0 (`.gltf`, `.glb`; see [`super::mesh_gltf`]).
//!
//! Meshes are read into one indexed triangle list in the mesh file's own frame, in metres:
//! STL and OBJ carry no unit and are taken as metres (the URDF convention; the `<mesh scale>`
//! attribute converts millimetre files); COLLADA's `<unit meter="…">` and the node transforms
//! of its visual scene are applied and its `<up_axis>` is ignored, as RViz does, since ROS
//! packages author their meshes in the link's frame whatever the tag says.
//!
//! Every reader checks what it is given: counts against the file's length, indices against the
//! vertex count, every coordinate finite. A problem is an [`Error::Model`] naming the file and
//! the line or element.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::model::{RobotModel, Shape};
use crate::error::Error;

/// Largest mesh file read, bytes: a hand's meshes are a few megabytes; this refuses accidents.
pub const MAX_MESH_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// An indexed triangle list, metres, in the mesh file's frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions_m: Vec<[f32; 3]>,
    /// Triangles as indices into `positions_m`, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

fn problem(source: &str, message: impl Into<String>) -> Error {
    Error::Model {
        source_name: source.to_string(),
        message: message.into(),
    }
}

impl TriangleMesh {
    /// Reads a mesh file, choosing the reader by extension (`.stl`, `.obj`, `.dae`, `.gltf`,
    /// `.glb`, any case).
    pub fn load(path: &Path) -> Result<TriangleMesh, Error> {
        let source = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if meta.len() > MAX_MESH_FILE_BYTES {
            return Err(problem(
                &source,
                format!(
                    "mesh file of {} bytes is larger than the {} MiB accepted",
                    meta.len(),
                    MAX_MESH_FILE_BYTES / (1024 * 1024)
                ),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        let text = || {
            std::str::from_utf8(&bytes)
                .map_err(|e| problem(&source, format!("not UTF-8 text: {e}")))
        };
        match ext.as_str() {
            "stl" => TriangleMesh::parse_stl(&bytes, &source),
            "obj" => TriangleMesh::parse_obj(text()?, &source),
            "dae" => TriangleMesh::parse_dae(text()?, &source),
            "gltf" | "glb" => super::mesh_gltf::parse_gltf(&bytes, &source, path.parent()),
            other => Err(problem(
                &source,
                format!(
                    "unsupported mesh type '.{other}' (expected .stl, .obj, .dae, .gltf or .glb)"
                ),
            )),
        }
    }

    /// Parses an STL file, binary or ASCII. A binary file's triangle count must match its
    /// length; a file that starts with `solid` but does not is read as ASCII.
    pub fn parse_stl(bytes: &[u8], source: &str) -> Result<TriangleMesh, Error> {
        if bytes.is_empty() {
            return Err(problem(source, "empty file"));
        }
        let binary_count = (bytes.len() >= 84)
            .then(|| u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64);
        let binary_fits = binary_count.is_some_and(|n| 84 + n * 50 == bytes.len() as u64 && n > 0);
        let looks_ascii = bytes.trim_ascii_start().starts_with(b"solid");
        if binary_fits || !looks_ascii {
            let Some(count) = binary_count else {
                return Err(problem(
                    source,
                    format!(
                        "truncated binary STL: {} bytes, shorter than the 84-byte header",
                        bytes.len()
                    ),
                ));
            };
            if 84 + count * 50 != bytes.len() as u64 {
                return Err(problem(
                    source,
                    format!(
                        "binary STL header says {count} triangles ({} bytes) but the file has {} bytes",
                        84 + count * 50,
                        bytes.len()
                    ),
                ));
            }
            return stl_binary(&bytes[84..], count as usize, source);
        }
        let text = std::str::from_utf8(bytes)
            .map_err(|e| problem(source, format!("ASCII STL is not UTF-8 text: {e}")))?;
        stl_ascii(text, source)
    }

    /// Parses a Wavefront OBJ file: `v` and `f` records (polygons are fanned into triangles,
    /// negative indices count back from the last vertex); other records are ignored.
    pub fn parse_obj(text: &str, source: &str) -> Result<TriangleMesh, Error> {
        let mut mesh = TriangleMesh::default();
        for (row, line) in text.lines().enumerate() {
            let at = |m: String| problem(source, format!("line {}: {m}", row + 1));
            let mut words = line.split_whitespace();
            match words.next() {
                Some("v") => {
                    let mut p = [0f32; 3];
                    for c in &mut p {
                        let w = words
                            .next()
                            .ok_or_else(|| at("vertex needs x y z".into()))?;
                        *c = finite_f32(w).map_err(at)?;
                    }
                    mesh.positions_m.push(p);
                }
                Some("f") => {
                    let n = mesh.positions_m.len() as i64;
                    let mut face = Vec::new();
                    for w in words {
                        let first = w.split('/').next().unwrap_or("");
                        let i: i64 = first
                            .parse()
                            .map_err(|_| at(format!("face index '{w}' is not an integer")))?;
                        let index = if i > 0 { i - 1 } else { n + i };
                        if i == 0 || index < 0 || index >= n {
                            return Err(at(format!(
                                "face index {i} refers to no vertex ({n} defined so far)"
                            )));
                        }
                        face.push(index as u32);
                    }
                    if face.len() < 3 {
                        return Err(at(format!(
                            "a face needs at least 3 vertices, this one has {}",
                            face.len()
                        )));
                    }
                    for k in 1..face.len() - 1 {
                        mesh.triangles.push([face[0], face[k], face[k + 1]]);
                    }
                }
                _ => {}
            }
        }
        mesh.finish(source)
    }

    /// Parses a COLLADA document: every `<triangles>`, `<polylist>` and `<polygons>` of the
    /// geometries its visual scene instantiates (all geometries when it has no scene), with the
    /// scene's node transforms and the document's unit (its up axis ignored, as RViz does).
    pub fn parse_dae(text: &str, source: &str) -> Result<TriangleMesh, Error> {
        let doc = roxmltree::Document::parse(text)
            .map_err(|e| problem(source, format!("not valid XML: {e}")))?;
        let root = doc.root_element();
        if root.tag_name().name() != "COLLADA" {
            return Err(problem(
                source,
                format!(
                    "root element is <{}>, expected <COLLADA>",
                    root.tag_name().name()
                ),
            ));
        }
        let dae = Dae { source };
        let asset = child(root, "asset");
        let unit_m = match asset.and_then(|a| child(a, "unit")) {
            Some(u) => match u.attribute("meter") {
                Some(v) => {
                    let m = dae.number(v, "<unit meter>")?;
                    if m <= 0.0 {
                        return Err(problem(source, format!("<unit meter=\"{v}\"> must be > 0")));
                    }
                    m
                }
                None => 1.0,
            },
            None => 1.0,
        };
        // `<up_axis>` is ignored, as RViz ignores it: ROS packages author their meshes in the
        // link's frame whatever the tag says (the same vertices ship tagged Z_UP and Y_UP).
        let mut base = IDENTITY;
        for row in base.iter_mut().take(3) {
            for v in row.iter_mut() {
                *v *= unit_m;
            }
        }

        let mut geometries: HashMap<&str, roxmltree::Node> = HashMap::new();
        for g in doc.descendants().filter(|n| n.has_tag_name("geometry")) {
            if let Some(id) = g.attribute("id") {
                geometries.insert(id, g);
            }
        }
        let mut instances: Vec<(roxmltree::Node, Mat4)> = Vec::new();
        let scene = doc.descendants().find(|n| n.has_tag_name("visual_scene"));
        match scene {
            Some(scene) => {
                for node in scene.children().filter(|n| n.has_tag_name("node")) {
                    dae.walk(node, base, &geometries, &mut instances, 0)?;
                }
            }
            None => {
                for g in doc.descendants().filter(|n| n.has_tag_name("geometry")) {
                    instances.push((g, base));
                }
            }
        }
        let mut mesh = TriangleMesh::default();
        for (geometry, transform) in instances {
            if let Some(m) = child(geometry, "mesh") {
                dae.mesh(m, &transform, &mut mesh)?;
            }
        }
        mesh.finish(source)
    }

    /// Axis-aligned bounds of the vertices, `None` when empty.
    pub fn bounds_m(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions_m.first()?;
        Some(self.positions_m.iter().fold((first, first), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        }))
    }

    fn finish(self, source: &str) -> Result<TriangleMesh, Error> {
        if self.triangles.is_empty() {
            return Err(problem(source, "the mesh has no triangles"));
        }
        Ok(self)
    }
}

fn finite_f32(word: &str) -> Result<f32, String> {
    match word.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("'{word}' is not a finite number")),
        Err(_) => Err(format!("'{word}' is not a number")),
    }
}

fn stl_binary(body: &[u8], count: usize, source: &str) -> Result<TriangleMesh, Error> {
    let mut mesh = TriangleMesh {
        positions_m: Vec::with_capacity(count * 3),
        triangles: Vec::with_capacity(count),
    };
    for (t, record) in body.chunks_exact(50).enumerate() {
        // 12 bytes of normal (recomputed by whoever draws), then three vertices.
        let base = mesh.positions_m.len() as u32;
        for v in 0..3 {
            let mut p = [0f32; 3];
            for (c, value) in p.iter_mut().enumerate() {
                let o = 12 + v * 12 + c * 4;
                *value =
                    f32::from_le_bytes([record[o], record[o + 1], record[o + 2], record[o + 3]]);
                if !value.is_finite() {
                    return Err(problem(
                        source,
                        format!("triangle {t}: vertex {v} has a non-finite coordinate"),
                    ));
                }
            }
            mesh.positions_m.push(p);
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    mesh.finish(source)
}

fn stl_ascii(text: &str, source: &str) -> Result<TriangleMesh, Error> {
    let mut mesh = TriangleMesh::default();
    let mut pending: Vec<u32> = Vec::new();
    for (row, line) in text.lines().enumerate() {
        let at = |m: String| problem(source, format!("line {}: {m}", row + 1));
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vertex") => {
                let mut p = [0f32; 3];
                for c in &mut p {
                    let w = words
                        .next()
                        .ok_or_else(|| at("vertex needs x y z".into()))?;
                    *c = finite_f32(w).map_err(at)?;
                }
                pending.push(mesh.positions_m.len() as u32);
                mesh.positions_m.push(p);
            }
            Some("endloop") => {
                if pending.len() < 3 {
                    return Err(at(format!(
                        "a facet needs 3 vertices, this one has {}",
                        pending.len()
                    )));
                }
                for k in 1..pending.len() - 1 {
                    mesh.triangles
                        .push([pending[0], pending[k], pending[k + 1]]);
                }
                pending.clear();
            }
            _ => {}
        }
    }
    if !pending.is_empty() {
        return Err(problem(
            source,
            "truncated ASCII STL: the last facet has no endloop",
        ));
    }
    mesh.finish(source)
}

/// Row-major 4×4 affine transform.
type Mat4 = [[f64; 4]; 4];

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut out = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            out[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|n| n.has_tag_name(name))
}

/// Deepest node nesting followed in a COLLADA scene.
const MAX_DAE_DEPTH: usize = 64;

struct Dae<'s> {
    source: &'s str,
}

impl Dae<'_> {
    fn err(&self, m: impl Into<String>) -> Error {
        problem(self.source, m)
    }

    fn number(&self, word: &str, what: &str) -> Result<f64, Error> {
        match word.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(format!("{what}: '{word}' is not a finite number"))),
        }
    }

    fn numbers(&self, node: roxmltree::Node, what: &str) -> Result<Vec<f64>, Error> {
        node.text()
            .unwrap_or("")
            .split_whitespace()
            .map(|w| self.number(w, what))
            .collect()
    }

    fn walk<'a, 'i>(
        &self,
        node: roxmltree::Node<'a, 'i>,
        parent: Mat4,
        geometries: &HashMap<&str, roxmltree::Node<'a, 'i>>,
        out: &mut Vec<(roxmltree::Node<'a, 'i>, Mat4)>,
        depth: usize,
    ) -> Result<(), Error> {
        if depth > MAX_DAE_DEPTH {
            return Err(self.err(format!(
                "scene nodes nested deeper than {MAX_DAE_DEPTH} levels"
            )));
        }
        let mut transform = parent;
        for t in node.children().filter(|n| n.is_element()) {
            let name = t.tag_name().name();
            let local: Option<Mat4> = match name {
                "matrix" => {
                    let v = self.numbers(t, "<matrix>")?;
                    if v.len() != 16 {
                        return Err(
                            self.err(format!("<matrix> has {} numbers, expected 16", v.len()))
                        );
                    }
                    let mut m = IDENTITY;
                    for i in 0..4 {
                        for j in 0..4 {
                            m[i][j] = v[4 * i + j];
                        }
                    }
                    Some(m)
                }
                "translate" => {
                    let v = self.numbers(t, "<translate>")?;
                    let [x, y, z] = v[..] else {
                        return Err(self.err("<translate> needs 3 numbers"));
                    };
                    let mut m = IDENTITY;
                    m[0][3] = x;
                    m[1][3] = y;
                    m[2][3] = z;
                    Some(m)
                }
                "scale" => {
                    let v = self.numbers(t, "<scale>")?;
                    let [x, y, z] = v[..] else {
                        return Err(self.err("<scale> needs 3 numbers"));
                    };
                    let mut m = IDENTITY;
                    m[0][0] = x;
                    m[1][1] = y;
                    m[2][2] = z;
                    Some(m)
                }
                "rotate" => {
                    let v = self.numbers(t, "<rotate>")?;
                    let [x, y, z, deg] = v[..] else {
                        return Err(self.err("<rotate> needs 4 numbers (axis and degrees)"));
                    };
                    let norm = (x * x + y * y + z * z).sqrt();
                    if norm == 0.0 {
                        return Err(self.err("<rotate> has a zero axis"));
                    }
                    let axis = [x / norm, y / norm, z / norm];
                    let pose = super::pose::Pose::from_axis_angle(axis, deg.to_radians());
                    let mut m = IDENTITY;
                    for i in 0..3 {
                        for j in 0..3 {
                            m[i][j] = pose.rotation[i][j];
                        }
                    }
                    Some(m)
                }
                _ => None,
            };
            if let Some(local) = local {
                transform = mul(&transform, &local);
            }
        }
        for c in node.children().filter(|n| n.is_element()) {
            match c.tag_name().name() {
                "instance_geometry" => {
                    let url = c.attribute("url").unwrap_or("");
                    let id = url.strip_prefix('#').unwrap_or(url);
                    let g = geometries.get(id).ok_or_else(|| {
                        self.err(format!(
                            "<instance_geometry url=\"{url}\"> names no geometry"
                        ))
                    })?;
                    out.push((*g, transform));
                }
                "node" => self.walk(c, transform, geometries, out, depth + 1)?,
                _ => {}
            }
        }
        Ok(())
    }

    fn mesh(
        &self,
        mesh: roxmltree::Node,
        transform: &Mat4,
        out: &mut TriangleMesh,
    ) -> Result<(), Error> {
        // Sources: id → (values, stride).
        let mut sources: HashMap<&str, (Vec<f64>, usize)> = HashMap::new();
        for s in mesh.children().filter(|n| n.has_tag_name("source")) {
            let Some(id) = s.attribute("id") else {
                continue;
            };
            let Some(array) = child(s, "float_array") else {
                continue;
            };
            let values = self.numbers(array, &format!("<source id=\"{id}\">"))?;
            let stride = child(s, "technique_common")
                .and_then(|t| child(t, "accessor"))
                .and_then(|a| a.attribute("stride"))
                .map(|v| v.parse::<usize>())
                .transpose()
                .map_err(|_| self.err(format!("<source id=\"{id}\">: bad accessor stride")))?
                .unwrap_or(3);
            if stride < 3 {
                return Err(self.err(format!(
                    "<source id=\"{id}\">: stride {stride} is too small for positions"
                )));
            }
            sources.insert(id, (values, stride));
        }
        // <vertices id> → its POSITION source.
        let mut vertices: HashMap<&str, &str> = HashMap::new();
        for v in mesh.children().filter(|n| n.has_tag_name("vertices")) {
            let position = v
                .children()
                .find(|i| i.has_tag_name("input") && i.attribute("semantic") == Some("POSITION"));
            if let (Some(id), Some(p)) = (v.attribute("id"), position) {
                let src = p.attribute("source").unwrap_or("");
                vertices.insert(id, src.strip_prefix('#').unwrap_or(src));
            }
        }
        for prim in mesh.children().filter(|n| n.is_element()) {
            let kind = prim.tag_name().name();
            if !matches!(kind, "triangles" | "polylist" | "polygons") {
                continue;
            }
            let inputs: Vec<_> = prim
                .children()
                .filter(|n| n.has_tag_name("input"))
                .collect();
            let stride = inputs
                .iter()
                .map(|i| {
                    i.attribute("offset")
                        .and_then(|o| o.parse::<usize>().ok())
                        .unwrap_or(0)
                })
                .max()
                .map_or(1, |m| m + 1);
            let vertex_input = inputs
                .iter()
                .find(|i| i.attribute("semantic") == Some("VERTEX"))
                .ok_or_else(|| self.err(format!("<{kind}> has no VERTEX input")))?;
            let offset = vertex_input
                .attribute("offset")
                .and_then(|o| o.parse::<usize>().ok())
                .unwrap_or(0);
            let src = vertex_input.attribute("source").unwrap_or("");
            let src = src.strip_prefix('#').unwrap_or(src);
            let position_id = vertices.get(src).copied().unwrap_or(src);
            let (values, vstride) = sources
                .get(position_id)
                .ok_or_else(|| self.err(format!("<{kind}>: vertex source '#{src}' not found")))?;
            let count = values.len() / vstride;
            // Append this primitive's positions, transformed, once.
            let base = out.positions_m.len();
            for k in 0..count {
                let p = &values[k * vstride..k * vstride + 3];
                let mut q = [0f32; 3];
                for (i, qi) in q.iter_mut().enumerate() {
                    *qi = (transform[i][0] * p[0]
                        + transform[i][1] * p[1]
                        + transform[i][2] * p[2]
                        + transform[i][3]) as f32;
                }
                out.positions_m.push(q);
            }
            let index = |raw: f64| -> Result<u32, Error> {
                let i = raw as i64;
                if raw.fract() != 0.0 || i < 0 || i as usize >= count {
                    return Err(self.err(format!(
                        "<{kind}>: index {raw} refers to no vertex ({count} in '#{position_id}')"
                    )));
                }
                Ok((base + i as usize) as u32)
            };
            let mut polygons: Vec<Vec<f64>> = Vec::new();
            let ps: Vec<_> = prim.children().filter(|n| n.has_tag_name("p")).collect();
            match kind {
                "triangles" => {
                    for p in &ps {
                        let v = self.numbers(*p, "<p>")?;
                        if v.len() % (3 * stride) != 0 {
                            return Err(self.err(format!(
                                "<triangles>: <p> has {} indices, not a multiple of {}",
                                v.len(),
                                3 * stride
                            )));
                        }
                        polygons.extend(v.chunks(3 * stride).map(<[f64]>::to_vec));
                    }
                }
                "polylist" => {
                    let vcount = child(prim, "vcount")
                        .map(|n| self.numbers(n, "<vcount>"))
                        .transpose()?
                        .unwrap_or_default();
                    let v = match ps.first() {
                        Some(p) => self.numbers(*p, "<p>")?,
                        None => Vec::new(),
                    };
                    let mut at = 0usize;
                    for n in vcount {
                        let n = (n.max(0.0) as usize).saturating_mul(stride);
                        let Some(poly) = v.get(at..at.saturating_add(n)) else {
                            return Err(
                                self.err("<polylist>: <vcount> asks for more indices than <p> has")
                            );
                        };
                        polygons.push(poly.to_vec());
                        at += n;
                    }
                }
                _ => {
                    for p in &ps {
                        polygons.push(self.numbers(*p, "<p>")?);
                    }
                }
            }
            for poly in polygons {
                let corners: Vec<u32> = poly
                    .chunks(stride)
                    .filter_map(|c| c.get(offset).copied())
                    .map(index)
                    .collect::<Result<_, _>>()?;
                if corners.len() < 3 {
                    continue;
                }
                for k in 1..corners.len() - 1 {
                    out.triangles.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
        }
        Ok(())
    }
}

/// The mesh files of a model, loaded once and shared.
#[derive(Debug, Clone, Default)]
pub struct MeshLibrary {
    meshes: HashMap<PathBuf, Arc<TriangleMesh>>,
    /// Meshes that were found but could not be read: one message each, naming the file.
    pub failed: Vec<String>,
}

impl MeshLibrary {
    /// Reads every resolved mesh the model's visuals and collisions reference.
    pub fn load(model: &RobotModel) -> MeshLibrary {
        let mut library = MeshLibrary::default();
        for link in &model.links {
            for g in link.visuals.iter().chain(&link.collisions) {
                let Shape::Mesh {
                    resolved: Some(path),
                    ..
                } = &g.shape
                else {
                    continue;
                };
                if library.meshes.contains_key(path)
                    || library
                        .failed
                        .iter()
                        .any(|f| f.starts_with(&path.display().to_string()))
                {
                    continue;
                }
                match TriangleMesh::load(path) {
                    Ok(mesh) => {
                        library.meshes.insert(path.clone(), Arc::new(mesh));
                    }
                    Err(e) => library.failed.push(e.to_string()),
                }
            }
        }
        library
    }

    /// The mesh read from `path`, if it loaded.
    pub fn get(&self, path: &Path) -> Option<&Arc<TriangleMesh>> {
        self.meshes.get(path)
    }

    /// Number of meshes loaded.
    pub fn len(&self) -> usize {
        self.meshes.len()
    }

    /// True when no mesh loaded.
    pub fn is_empty(&self) -> bool {
        self.meshes.is_empty()
    }

    /// One warning listing the meshes that could not be read, if any.
    pub fn warning(&self) -> Option<String> {
        (!self.failed.is_empty()).then(|| {
            format!(
                "{} mesh file(s) could not be read, drawn with the links' collision primitives or a placeholder: {}",
                self.failed.len(),
                self.failed.join("; ")
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube_obj() -> String {
        let mut s = String::from("# unit cube\no cube\n");
        for z in [0, 1] {
            for y in [0, 1] {
                for x in [0, 1] {
                    s += &format!("v {x} {y} {z}\n");
                }
            }
        }
        s += "vn 0 0 1\nf 1//1 3//1 4//1 2//1\nf 5/1/1 6/1/1 8/1/1 7/1/1\nf -8 -7 -3 -4\n";
        s
    }

    #[test]
    fn obj_quads_fan_into_triangles_and_negative_indices_work() {
        let m = TriangleMesh::parse_obj(&cube_obj(), "cube.obj").unwrap();
        assert_eq!(m.positions_m.len(), 8);
        assert_eq!(m.triangles.len(), 6);
        assert_eq!(m.triangles[4], [0, 1, 5]);
        assert_eq!(m.bounds_m(), Some(([0.0; 3], [1.0; 3])));
    }

    #[test]
    fn obj_errors_name_the_line() {
        let e = TriangleMesh::parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "a.obj").unwrap_err();
        assert!(e.to_string().contains("a.obj: line 3"), "{e}");
        let e = TriangleMesh::parse_obj("v 0 nan 0\n", "a.obj").unwrap_err();
        assert!(
            e.to_string().contains("line 1") && e.to_string().contains("finite"),
            "{e}"
        );
        let e = TriangleMesh::parse_obj("v 0 0 0\n", "a.obj").unwrap_err();
        assert!(e.to_string().contains("no triangles"), "{e}");
    }

    fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            b.extend([0u8; 12]);
            for v in t {
                for c in v {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    #[test]
    fn stl_binary_and_ascii_agree() {
        let tri = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.0]];
        let mut bin = binary_stl(&[tri]);
        // A binary STL whose header starts with "solid" is still read as binary.
        bin[..5].copy_from_slice(b"solid");
        let a = TriangleMesh::parse_stl(&bin, "b.stl").unwrap();
        let text = "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 0.01 0 0\n   vertex 0 0.02 0\n  endloop\n endfacet\nendsolid t\n";
        let b = TriangleMesh::parse_stl(text.as_bytes(), "a.stl").unwrap();
        assert_eq!(a, b);
        assert_eq!(a.triangles, vec![[0, 1, 2]]);
    }

    #[test]
    fn stl_lying_count_and_truncation_are_reported() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let mut bin = binary_stl(&[tri, tri]);
        bin.truncate(bin.len() - 10);
        let e = TriangleMesh::parse_stl(&bin, "t.stl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.stl") && e.contains("2 triangles"), "{e}");
        let e = TriangleMesh::parse_stl(&[1, 2, 3], "s.stl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated"), "{e}");
        let mut bin = binary_stl(&[tri]);
        bin[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = TriangleMesh::parse_stl(&bin, "n.stl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("non-finite"), "{e}");
        let e = TriangleMesh::parse_stl(b"solid x\n facet\n outer loop\n vertex 0 0 0\n", "u.stl")
            .unwrap_err()
            .to_string();
        assert!(e.contains("endloop"), "{e}");
    }

    const DAE: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="0.001" name="millimetre"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries>
    <geometry id="quad" name="quad"><mesh>
      <source id="quad-pos">
        <float_array id="quad-pos-array" count="12">0 0 0 10 0 0 10 20 0 0 20 0</float_array>
        <technique_common><accessor source="#quad-pos-array" count="4" stride="3"/></technique_common>
      </source>
      <source id="quad-n"><float_array id="n" count="3">0 0 1</float_array></source>
      <vertices id="quad-vtx"><input semantic="POSITION" source="#quad-pos"/></vertices>
      <polylist count="1">
        <input semantic="VERTEX" source="#quad-vtx" offset="0"/>
        <input semantic="NORMAL" source="#quad-n" offset="1"/>
        <vcount>4</vcount>
        <p>0 0 1 0 2 0 3 0</p>
      </polylist>
      <triangles count="1">
        <input semantic="VERTEX" source="#quad-vtx" offset="0"/>
        <p>0 1 2</p>
      </triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s">
    <node id="n1"><translate>5 0 0</translate>
      <node id="n2"><instance_geometry url="#quad"/></node>
    </node>
  </visual_scene></library_visual_scenes>
</COLLADA>"##;

    #[test]
    fn dae_applies_units_and_node_transforms_and_ignores_the_up_axis() {
        let m = TriangleMesh::parse_dae(DAE, "q.dae").unwrap();
        assert_eq!(m.triangles.len(), 3);
        // x: (0..10 mm) + 5 mm; y 0..20 mm as written, although the file says Y_UP.
        let (lo, hi) = m.bounds_m().unwrap();
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert!(close(lo[0], 0.005) && close(hi[0], 0.015), "{lo:?} {hi:?}");
        assert!(close(lo[1], 0.0) && close(hi[1], 0.020), "{lo:?} {hi:?}");
        assert!(close(lo[2], 0.0) && close(hi[2], 0.0), "{lo:?} {hi:?}");
        // The same vertices tagged otherwise (as Robotiq ships its visual and collision
        // knuckles) give the same mesh, as in RViz.
        for tag in ["Z_UP", "X_UP", "anything"] {
            let other = DAE.replace(
                "<up_axis>Y_UP</up_axis>",
                &format!("<up_axis>{tag}</up_axis>"),
            );
            let o = TriangleMesh::parse_dae(&other, "q.dae").unwrap();
            assert_eq!(o.positions_m, m.positions_m, "{tag}");
        }
    }

    #[test]
    fn dae_errors_name_the_problem() {
        let bad = DAE.replace("<p>0 1 2</p>", "<p>0 1 9</p>");
        let e = TriangleMesh::parse_dae(&bad, "q.dae")
            .unwrap_err()
            .to_string();
        assert!(e.contains("q.dae") && e.contains("index 9"), "{e}");
        let e = TriangleMesh::parse_dae("<COLLADA><", "x.dae")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not valid XML"), "{e}");
        let e = TriangleMesh::parse_dae("<svg/>", "x.dae")
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected <COLLADA>"), "{e}");
        let bad = DAE.replace("#quad\"/>", "#nothing\"/>");
        let e = TriangleMesh::parse_dae(&bad, "q.dae")
            .unwrap_err()
            .to_string();
        assert!(e.contains("names no geometry"), "{e}");
    }
}
