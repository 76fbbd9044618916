//! PLY reader and writer; the header is parsed and files are written through `ply-rs-bw`.
//!
//! Reads ASCII and binary (little and big endian) files to the letter of the format: ASCII
//! values are separated by any whitespace, whatever the line layout (RealSense Viewer puts a
//! vertex's position and colour on separate lines); every scalar type (`char` … `double` and
//! their `int8` … `float64` names); every element read in header order, those other than the
//! vertices read past with each list's length checked against the data left, so a file whose
//! faces lie about their lengths is refused naming the element. The `vertex` element gives the
//! points: `x y z` of any scalar type (stored as f32), colour as `red green blue` (also `r g b`
//! or `diffuse_red …`) in `uchar` or in `float`/`double` 0..1, `intensity` as grey when there is
//! no colour, and every other scalar vertex property as a [`ScalarField`]. Memory is bounded by
//! the data actually present, not by the header's counts.

use std::cell::Cell;
use std::io::Cursor;
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    self, ElementDef, Header, Property, PropertyAccess, PropertyAccessResult, PropertyDef,
    PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::Encoding;
use crate::cloud::{CloudOrigin, CloudParts, GreySource, PointCloud, ScalarField, grey_of_colours};
use crate::error::FormatProblem;

const INLINE: usize = 32;

/// One vertex as the values of its properties, in header order (lists as NaN).
struct RawElement {
    inline: [f64; INLINE],
    len: usize,
    overflow: Vec<f64>,
}

impl RawElement {
    fn get(&self, k: usize) -> f64 {
        if k < INLINE {
            self.inline[k]
        } else {
            self.overflow.get(k - INLINE).copied().unwrap_or(f64::NAN)
        }
    }
}

impl PropertyAccess for RawElement {
    fn new() -> Self {
        RawElement {
            inline: [f64::NAN; INLINE],
            len: 0,
            overflow: Vec::new(),
        }
    }

    fn set_property(&mut self, _name: &str, property: Property) -> PropertyAccessResult {
        let v = match property {
            Property::Char(v) => f64::from(v),
            Property::UChar(v) => f64::from(v),
            Property::Short(v) => f64::from(v),
            Property::UShort(v) => f64::from(v),
            Property::Int(v) => f64::from(v),
            Property::UInt(v) => f64::from(v),
            Property::Float(v) => f64::from(v),
            Property::Double(v) => v,
            _ => f64::NAN,
        };
        if self.len < INLINE {
            self.inline[self.len] = v;
        } else {
            self.overflow.push(v);
        }
        self.len += 1;
        PropertyAccessResult::Set
    }
}

fn scalar_size(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

fn min_element_bytes(def: &ElementDef, encoding: &ply::Encoding) -> u64 {
    match encoding {
        // At least one character and a separator per property.
        ply::Encoding::Ascii => (2 * def.properties.len() as u64).max(1),
        _ => def
            .properties
            .values()
            .map(|p| match &p.data_type {
                PropertyType::Scalar(t) => scalar_size(t),
                PropertyType::List(count, _) => scalar_size(count),
            })
            .sum::<u64>()
            .max(1),
    }
}

#[derive(Clone, Copy)]
enum ColourKind {
    Byte,
    Unit,
}

/// Parses PLY bytes; `path` is recorded as the cloud's origin.
pub fn parse(bytes: &[u8], path: Option<&Path>) -> Result<PointCloud, FormatProblem> {
    if bytes.is_empty() {
        return Err(FormatProblem::Empty);
    }
    let mut reader = Reader::new(Cursor::new(bytes));
    let parser = Parser::<RawElement>::new();
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| FormatProblem::Header {
            line: reader.line().max(1),
            message: one_line(&e.to_string()),
        })?;
    let Some(vertex_def) = header.elements.get("vertex") else {
        return Err(FormatProblem::HeaderInconsistent(
            "no 'vertex' element".into(),
        ));
    };
    let body_start = usize::try_from(reader.get_ref().position()).unwrap_or(bytes.len());
    let mut body = Body::new(
        &bytes[body_start.min(bytes.len())..],
        &header.encoding,
        // The reader's count is already that of the line after `end_header`.
        reader.line(),
    );
    for def in header.elements.values() {
        if def.name == "vertex" {
            break;
        }
        // Elements before the vertices (rare) are read past, their bounds checked.
        skip_element(&mut body, def)?;
    }

    let props: Vec<&PropertyDef> = vertex_def.properties.values().collect();
    let find = |names: &[&str]| props.iter().position(|p| names.contains(&p.name.as_str()));
    let mut xyz = [0usize; 3];
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        let Some(k) = find(&[name]) else {
            return Err(FormatProblem::HeaderInconsistent(format!(
                "vertex has no '{name}' property"
            )));
        };
        if !matches!(props[k].data_type, PropertyType::Scalar(_)) {
            return Err(FormatProblem::Unsupported(format!(
                "vertex property {name} is a list"
            )));
        }
        xyz[a] = k;
    }
    let colour = match (
        find(&["red", "r", "diffuse_red"]),
        find(&["green", "g", "diffuse_green"]),
        find(&["blue", "b", "diffuse_blue"]),
    ) {
        (Some(r), Some(g), Some(b)) => {
            let mut kind = None;
            for &c in &[r, g, b] {
                let k = match &props[c].data_type {
                    PropertyType::Scalar(ScalarType::UChar) => ColourKind::Byte,
                    PropertyType::Scalar(ScalarType::Float | ScalarType::Double) => {
                        ColourKind::Unit
                    }
                    other => {
                        return Err(FormatProblem::Unsupported(format!(
                            "colour property {} of type {other:?} (expected uchar, or float 0..1)",
                            props[c].name
                        )));
                    }
                };
                kind = Some(k);
            }
            kind.map(|k| ([r, g, b], k))
        }
        _ => None,
    };
    let colour_idx: Vec<usize> = colour.map(|(c, _)| c.to_vec()).unwrap_or_default();
    let mut skipped = Vec::new();
    let mut scalar_idx = Vec::new();
    for (k, p) in props.iter().enumerate() {
        if xyz.contains(&k) || colour_idx.contains(&k) {
            continue;
        }
        match p.data_type {
            PropertyType::Scalar(_) => scalar_idx.push(k),
            PropertyType::List(..) => skipped.push(format!("{} (list)", p.name)),
        }
    }
    for def in header.elements.values() {
        if def.name != "vertex" {
            skipped.push(format!("element {} ({} items)", def.name, def.count));
        }
    }

    let remaining = body.remaining() as u64;
    let declared = vertex_def.count as u64;
    let min_bytes = min_element_bytes(vertex_def, &header.encoding);
    if declared.saturating_mul(min_bytes) > remaining
        && !matches!(header.encoding, ply::Encoding::Ascii)
    {
        return Err(FormatProblem::Truncated {
            declared,
            found: remaining / min_bytes,
            unit: "vertices",
        });
    }
    let cap = declared.min(remaining / min_bytes) as usize;
    let mut positions = Vec::with_capacity(cap);
    let mut rgb: Option<Vec<[u8; 3]>> = colour.map(|_| Vec::with_capacity(cap));
    let mut scalars: Vec<ScalarField> = scalar_idx
        .iter()
        .map(|&k| ScalarField {
            name: props[k].name.clone(),
            values: Vec::with_capacity(cap),
        })
        .collect();
    let mut dropped = 0usize;
    let mut e = RawElement::new();
    for i in 0..vertex_def.count {
        e.len = 0;
        e.overflow.clear();
        body.read(vertex_def, Some(&mut e))
            .map_err(|p| element_error(p, vertex_def, i, body.line()))?;
        let p = [
            e.get(xyz[0]) as f32,
            e.get(xyz[1]) as f32,
            e.get(xyz[2]) as f32,
        ];
        if !p.iter().all(|c| c.is_finite()) {
            dropped += 1;
            continue;
        }
        positions.push(p);
        if let (Some(rgb), Some((c, kind))) = (rgb.as_mut(), colour) {
            let mut out = [0u8; 3];
            for (o, &k) in out.iter_mut().zip(&c) {
                let v = e.get(k);
                *o = match kind {
                    ColourKind::Byte => v as u8,
                    ColourKind::Unit => {
                        if !(0.0..=1.0).contains(&v) {
                            return Err(FormatProblem::Data {
                                line: None,
                                message: format!(
                                    "vertex {i}: float colour {} = {v} is outside 0..1",
                                    props[k].name
                                ),
                            });
                        }
                        (v * 255.0).round() as u8
                    }
                };
            }
            rgb.push(out);
        }
        for (s, &k) in scalars.iter_mut().zip(&scalar_idx) {
            s.values.push(e.get(k) as f32);
        }
    }

    // Every element after the vertices is read past too: a file whose faces lie about their
    // list lengths is refused, not half-read.
    let mut after = false;
    for def in header.elements.values() {
        if after {
            skip_element(&mut body, def)?;
        }
        after |= def.name == "vertex";
    }

    let (grey, grey_source) = if let Some(rgb) = &rgb {
        grey_of_colours(rgb)
    } else if let Some(s) = scalars.iter().find(|s| s.name == "intensity") {
        (
            super::normalise_intensity(&s.values, None)?,
            GreySource::Intensity,
        )
    } else {
        (vec![0.5; positions.len()], GreySource::None)
    };
    let enc = match header.encoding {
        ply::Encoding::Ascii => "ascii",
        ply::Encoding::BinaryLittleEndian => "binary_little_endian",
        ply::Encoding::BinaryBigEndian => "binary_big_endian",
    };
    let origin = CloudOrigin {
        path: path.map(Path::to_path_buf),
        format: format!("PLY {enc}"),
        viewpoint: None,
        organized: None,
        skipped_fields: skipped,
    };
    PointCloud::from_parts(CloudParts {
        positions,
        grey,
        rgb,
        scalars,
        grey_source,
        origin,
        nonfinite_dropped: dropped,
    })
    .map_err(|e| FormatProblem::Data {
        line: None,
        message: e.0,
    })
}

/// The data after the header: whitespace-separated tokens (ASCII, in any line layout) or
/// packed values (binary, either byte order).
enum Body<'a> {
    Ascii {
        text: &'a [u8],
        pos: usize,
        /// Line of the next token, 1-based in the file.
        line: usize,
    },
    Binary {
        bytes: &'a [u8],
        pos: usize,
        big_endian: bool,
    },
}

/// Why an element could not be read.
enum ElementProblem {
    /// The data ended first.
    End,
    /// A value is wrong.
    Bad(String),
}

impl<'a> Body<'a> {
    fn new(body: &'a [u8], encoding: &ply::Encoding, first_line: usize) -> Body<'a> {
        match encoding {
            ply::Encoding::Ascii => Body::Ascii {
                text: body,
                pos: 0,
                line: first_line,
            },
            ply::Encoding::BinaryLittleEndian => Body::Binary {
                bytes: body,
                pos: 0,
                big_endian: false,
            },
            ply::Encoding::BinaryBigEndian => Body::Binary {
                bytes: body,
                pos: 0,
                big_endian: true,
            },
        }
    }

    /// Bytes not read yet.
    fn remaining(&self) -> usize {
        match self {
            Body::Ascii { text, pos, .. } => text.len() - pos,
            Body::Binary { bytes, pos, .. } => bytes.len() - pos,
        }
    }

    /// The line of the next token, in ASCII files.
    fn line(&self) -> Option<usize> {
        match self {
            Body::Ascii { line, .. } => Some(*line),
            Body::Binary { .. } => None,
        }
    }

    /// The next ASCII token.
    fn token(&mut self) -> Result<&'a str, ElementProblem> {
        let Body::Ascii { text, pos, line } = self else {
            return Err(ElementProblem::End);
        };
        while let Some(&c) = text.get(*pos) {
            if !c.is_ascii_whitespace() {
                break;
            }
            if c == b'\n' {
                *line += 1;
            }
            *pos += 1;
        }
        let start = *pos;
        while text.get(*pos).is_some_and(|c| !c.is_ascii_whitespace()) {
            *pos += 1;
        }
        if start == *pos {
            return Err(ElementProblem::End);
        }
        std::str::from_utf8(&text[start..*pos])
            .map_err(|_| ElementProblem::Bad("a value is not text".to_owned()))
    }

    /// `n` bytes of binary data.
    fn take(&mut self, n: usize) -> Result<&'a [u8], ElementProblem> {
        let Body::Binary { bytes, pos, .. } = self else {
            return Err(ElementProblem::End);
        };
        let end = pos.checked_add(n).filter(|&e| e <= bytes.len());
        let Some(end) = end else {
            return Err(ElementProblem::End);
        };
        let out = &bytes[*pos..end];
        *pos = end;
        Ok(out)
    }

    /// One scalar of type `t`, as f64.
    fn scalar(&mut self, t: &ScalarType, name: &str) -> Result<f64, ElementProblem> {
        if let Body::Ascii { .. } = self {
            let tok = self.token()?;
            return ascii_scalar(tok, t)
                .map_err(|m| ElementProblem::Bad(format!("property {name}: {m}")));
        }
        let big = matches!(
            self,
            Body::Binary {
                big_endian: true,
                ..
            }
        );
        let raw = self.take(scalar_size(t) as usize)?;
        macro_rules! num {
            ($ty:ty) => {{
                let mut a = [0u8; std::mem::size_of::<$ty>()];
                a.copy_from_slice(raw);
                if big {
                    <$ty>::from_be_bytes(a)
                } else {
                    <$ty>::from_le_bytes(a)
                }
            }};
        }
        Ok(match t {
            ScalarType::Char => f64::from(num!(i8)),
            ScalarType::UChar => f64::from(num!(u8)),
            ScalarType::Short => f64::from(num!(i16)),
            ScalarType::UShort => f64::from(num!(u16)),
            ScalarType::Int => f64::from(num!(i32)),
            ScalarType::UInt => f64::from(num!(u32)),
            ScalarType::Float => f64::from(num!(f32)),
            ScalarType::Double => num!(f64),
        })
    }

    /// Reads one element of `def`; its scalar values go to `out` in property order (a list
    /// as NaN). Every list's length is checked against the data left.
    fn read(
        &mut self,
        def: &ElementDef,
        mut out: Option<&mut RawElement>,
    ) -> Result<(), ElementProblem> {
        for p in def.properties.values() {
            let v = match &p.data_type {
                PropertyType::Scalar(t) => self.scalar(t, &p.name)?,
                PropertyType::List(count_type, item) => {
                    let n = self.scalar(count_type, &p.name)?;
                    if n < 0.0 || n.fract() != 0.0 {
                        return Err(ElementProblem::Bad(format!(
                            "list {}: length {n} is not a count",
                            p.name
                        )));
                    }
                    let item_bytes = match self {
                        Body::Ascii { .. } => 2,
                        Body::Binary { .. } => scalar_size(item),
                    };
                    if n * item_bytes as f64 > self.remaining() as f64 {
                        return Err(ElementProblem::Bad(format!(
                            "list {} says {n} entries, more than the {} bytes left hold",
                            p.name,
                            self.remaining()
                        )));
                    }
                    for _ in 0..n as u64 {
                        self.scalar(item, &p.name).map_err(|e| match e {
                            ElementProblem::End => ElementProblem::Bad(format!(
                                "list {}: the file ends inside its {n} entries",
                                p.name
                            )),
                            bad => bad,
                        })?;
                    }
                    f64::NAN
                }
            };
            if let Some(e) = out.as_deref_mut() {
                e.set_property(&p.name, Property::Double(v));
            }
        }
        Ok(())
    }
}

/// An ASCII value of type `t`: any number for floats (`nan` and `inf` too), an integer in the
/// type's range otherwise.
fn ascii_scalar(tok: &str, t: &ScalarType) -> Result<f64, String> {
    let v: f64 = tok
        .parse()
        .map_err(|_| format!("'{tok}' is not a number"))?;
    let range = match t {
        ScalarType::Float | ScalarType::Double => return Ok(v),
        ScalarType::Char => (f64::from(i8::MIN), f64::from(i8::MAX)),
        ScalarType::UChar => (0.0, f64::from(u8::MAX)),
        ScalarType::Short => (f64::from(i16::MIN), f64::from(i16::MAX)),
        ScalarType::UShort => (0.0, f64::from(u16::MAX)),
        ScalarType::Int => (f64::from(i32::MIN), f64::from(i32::MAX)),
        ScalarType::UInt => (0.0, f64::from(u32::MAX)),
    };
    if v.fract() != 0.0 || !v.is_finite() {
        return Err(format!("'{tok}' is not an integer"));
    }
    if !(range.0..=range.1).contains(&v) {
        return Err(format!(
            "{tok} is outside {:?}'s {}..{}",
            t, range.0, range.1
        ));
    }
    Ok(v)
}

/// Reads past every item of a non-vertex element, checking its bounds.
fn skip_element(body: &mut Body<'_>, def: &ElementDef) -> Result<(), FormatProblem> {
    for i in 0..def.count {
        body.read(def, None)
            .map_err(|p| element_error(p, def, i, body.line()))?;
    }
    Ok(())
}

/// ply-rs messages span several lines; ours are one.
fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn element_error(
    problem: ElementProblem,
    def: &ElementDef,
    index: usize,
    line: Option<usize>,
) -> FormatProblem {
    match problem {
        ElementProblem::End if def.name == "vertex" => FormatProblem::Truncated {
            declared: def.count as u64,
            found: index as u64,
            unit: "vertices",
        },
        ElementProblem::End => FormatProblem::Data {
            line,
            message: format!(
                "element {}: the file ends after {index} of its {}",
                def.name, def.count
            ),
        },
        ElementProblem::Bad(m) => FormatProblem::Data {
            line,
            message: one_line(&format!("{} {index}: {m}", def.name)),
        },
    }
}

/// Values of one output column.
pub enum ColumnData<'a> {
    /// `float` values.
    F32(&'a (dyn Fn(usize) -> f32 + Sync)),
    /// `uchar` values.
    U8(&'a (dyn Fn(usize) -> u8 + Sync)),
    /// `uint` values.
    U32(&'a (dyn Fn(usize) -> u32 + Sync)),
}

/// One vertex property to write.
pub struct Column<'a> {
    /// Property name.
    pub name: &'a str,
    /// Its values by vertex index.
    pub data: ColumnData<'a>,
}

/// A vertex seen through its columns, as `ply-rs-bw`'s writer wants it.
struct RowView<'a> {
    columns: Option<&'a [Column<'a>]>,
    index: usize,
    // ply-rs asks for properties in header order; remembering the last one avoids a name search.
    cursor: Cell<usize>,
}

impl<'a> RowView<'a> {
    fn column(&self, name: &str) -> Option<&'a Column<'a>> {
        let cols = self.columns?;
        let c = self.cursor.get();
        let k = if cols.get(c).is_some_and(|col| col.name == name) {
            c
        } else {
            cols.iter().position(|col| col.name == name)?
        };
        self.cursor.set(k + 1);
        cols.get(k)
    }
}

impl PropertyAccess for RowView<'_> {
    fn new() -> Self {
        RowView {
            columns: None,
            index: 0,
            cursor: Cell::new(0),
        }
    }
    fn get_float(&self, name: &str) -> Option<f32> {
        match self.column(name)?.data {
            ColumnData::F32(f) => Some(f(self.index)),
            _ => None,
        }
    }
    fn get_uchar(&self, name: &str) -> Option<u8> {
        match self.column(name)?.data {
            ColumnData::U8(f) => Some(f(self.index)),
            _ => None,
        }
    }
    fn get_uint(&self, name: &str) -> Option<u32> {
        match self.column(name)?.data {
            ColumnData::U32(f) => Some(f(self.index)),
            _ => None,
        }
    }
}

/// Writes `count` vertices with the given columns (in that order) as a PLY file image.
pub fn columns_to_bytes(
    count: usize,
    columns: &[Column<'_>],
    encoding: Encoding,
    comments: &[String],
) -> Result<Vec<u8>, FormatProblem> {
    let mut header = Header::new();
    header.encoding = match encoding {
        Encoding::Ascii => ply::Encoding::Ascii,
        Encoding::BinaryLittleEndian => ply::Encoding::BinaryLittleEndian,
        Encoding::BinaryBigEndian => ply::Encoding::BinaryBigEndian,
        Encoding::BinaryCompressed => {
            return Err(FormatProblem::Unsupported("compressed PLY".into()));
        }
    };
    header.comments = comments.to_vec();
    let mut def = ElementDef::new("vertex".to_string());
    def.count = count;
    for c in columns {
        let t = match c.data {
            ColumnData::F32(_) => ScalarType::Float,
            ColumnData::U8(_) => ScalarType::UChar,
            ColumnData::U32(_) => ScalarType::UInt,
        };
        def.properties.insert(
            c.name.to_string(),
            PropertyDef::new(c.name.to_string(), PropertyType::Scalar(t)),
        );
    }
    header.elements.insert("vertex".to_string(), def.clone());
    let writer = Writer::<RowView>::new();
    let mut out = Vec::with_capacity(count * columns.len() * 4 + 512);
    let io_err = |e: std::io::Error| FormatProblem::Data {
        line: None,
        message: format!("writing PLY: {e}"),
    };
    writer.write_header(&mut out, &header).map_err(io_err)?;
    for i in 0..count {
        let row = RowView {
            columns: Some(columns),
            index: i,
            cursor: Cell::new(0),
        };
        match header.encoding {
            ply::Encoding::Ascii => writer.write_ascii_element(&mut out, &row, &def),
            ply::Encoding::BinaryLittleEndian => {
                writer.write_little_endian_element(&mut out, &row, &def)
            }
            ply::Encoding::BinaryBigEndian => writer.write_big_endian_element(&mut out, &row, &def),
        }
        .map_err(io_err)?;
    }
    Ok(out)
}

/// Serialises a cloud: `x y z`, `red green blue` when it has colour, then its scalar fields.
pub fn cloud_to_bytes(cloud: &PointCloud, encoding: Encoding) -> Result<Vec<u8>, FormatProblem> {
    let pos = cloud.positions();
    let x = |i: usize| pos[i][0];
    let y = |i: usize| pos[i][1];
    let z = |i: usize| pos[i][2];
    let mut columns = vec![
        Column {
            name: "x",
            data: ColumnData::F32(&x),
        },
        Column {
            name: "y",
            data: ColumnData::F32(&y),
        },
        Column {
            name: "z",
            data: ColumnData::F32(&z),
        },
    ];
    let rgb = cloud.rgb().unwrap_or(&[]);
    let r = |i: usize| rgb[i][0];
    let g = |i: usize| rgb[i][1];
    let b = |i: usize| rgb[i][2];
    if cloud.rgb().is_some() {
        columns.push(Column {
            name: "red",
            data: ColumnData::U8(&r),
        });
        columns.push(Column {
            name: "green",
            data: ColumnData::U8(&g),
        });
        columns.push(Column {
            name: "blue",
            data: ColumnData::U8(&b),
        });
    }
    let grey = cloud.grey();
    let intensity = |i: usize| grey[i];
    if cloud.rgb().is_none()
        && cloud.grey_source() == GreySource::Intensity
        && cloud.scalar("intensity").is_none()
    {
        columns.push(Column {
            name: "intensity",
            data: ColumnData::F32(&intensity),
        });
    }
    let getters: Vec<Box<dyn Fn(usize) -> f32 + Sync + '_>> = cloud
        .scalars()
        .iter()
        .map(|s| Box::new(move |i: usize| s.values[i]) as Box<dyn Fn(usize) -> f32 + Sync>)
        .collect();
    for (s, g) in cloud.scalars().iter().zip(&getters) {
        columns.push(Column {
            name: &s.name,
            data: ColumnData::F32(g.as_ref()),
        });
    }
    columns_to_bytes(
        cloud.len(),
        &columns,
        encoding,
        &["written by tactile-core".to_string()],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "ply\nformat ascii 1.0\ncomment hi\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty float quality\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 10 10 10 0.5\n1 2 3 20 20 20 0.25\r\n4 5 6 30 30 30 1\n3 0 1 2\n";

    #[test]
    fn ascii_with_colour_extra_property_and_faces() {
        let c = parse(ASCII.as_bytes(), None).unwrap();
        assert_eq!(c.len(), 3);
        assert_eq!(c.positions()[2], [4.0, 5.0, 6.0]);
        assert_eq!(c.rgb().unwrap()[1], [20, 20, 20]);
        assert_eq!(c.grey_source(), GreySource::Grey);
        assert_eq!(c.scalar("quality").unwrap().values, vec![0.5, 0.25, 1.0]);
        assert!(c.origin().skipped_fields.iter().any(|s| s.contains("face")));
    }

    #[test]
    fn binary_round_trip_both_endians() {
        let c = parse(ASCII.as_bytes(), None).unwrap();
        for enc in [
            Encoding::Ascii,
            Encoding::BinaryLittleEndian,
            Encoding::BinaryBigEndian,
        ] {
            let bytes = cloud_to_bytes(&c, enc).unwrap();
            let back = parse(&bytes, None).unwrap();
            assert_eq!(back.positions(), c.positions(), "{enc:?}");
            assert_eq!(back.rgb(), c.rgb());
            assert_eq!(back.scalars(), c.scalars());
        }
    }

    #[test]
    fn double_coordinates_and_float_colours() {
        let mut f = b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n".to_vec();
        for v in [0.5f64, -1.0, 2.0] {
            f.extend(v.to_be_bytes());
        }
        for v in [1.0f32, 0.0, 0.5] {
            f.extend(v.to_be_bytes());
        }
        let c = parse(&f, None).unwrap();
        assert_eq!(c.positions()[0], [0.5, -1.0, 2.0]);
        assert_eq!(c.rgb().unwrap()[0], [255, 0, 128]);
        assert_eq!(c.grey_source(), GreySource::Luminance);
    }

    #[test]
    fn float_colour_out_of_range_is_reported() {
        let f = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n0 0 0 2 0 0\n";
        let e = parse(f.as_bytes(), None).unwrap_err().to_string();
        assert!(e.contains("outside 0..1"), "{e}");
    }

    #[test]
    fn truncated_and_lying_counts() {
        let mut f = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n".to_vec();
        f.extend([0u8; 30]);
        assert_eq!(
            parse(&f, None).unwrap_err().to_string(),
            "truncated: header says 1000000000000 vertices, data holds 2"
        );
        let f = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n";
        assert_eq!(
            parse(f.as_bytes(), None).unwrap_err().to_string(),
            "truncated: header says 3 vertices, data holds 1"
        );
    }

    #[test]
    fn nan_vertices_are_dropped_and_counted() {
        let f = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan 0 0\n1 1 1\n";
        let c = parse(f.as_bytes(), None).unwrap();
        assert_eq!((c.len(), c.nonfinite_dropped()), (1, 1));
    }

    /// RealSense Viewer's ASCII export: each vertex's position on one line, its colour on the
    /// next.
    #[test]
    fn ascii_values_may_be_spread_over_lines() {
        let f = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n0.1 0.2 0.3\n10 20 30\n  1 2\t3 \n 40\n50 60\n";
        let c = parse(f.as_bytes(), None).unwrap();
        assert_eq!(c.positions(), &[[0.1, 0.2, 0.3], [1.0, 2.0, 3.0]]);
        assert_eq!(c.rgb().unwrap(), &[[10, 20, 30], [40, 50, 60]]);
    }

    fn header(format: &str, body: &str) -> Vec<u8> {
        format!("ply\nformat {format} 1.0\n{body}end_header\n").into_bytes()
    }

    #[test]
    fn a_face_element_that_lies_about_its_list_lengths_is_refused_naming_it() {
        let defs = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\n";
        // Binary: the second face claims 200 indices where 4 bytes are left.
        let mut f = header("binary_little_endian", defs);
        for v in [0f32, 0.0, 0.0] {
            f.extend(v.to_le_bytes());
        }
        f.push(3);
        for i in [0i32, 0, 0] {
            f.extend(i.to_le_bytes());
        }
        f.push(200);
        f.extend(0i32.to_le_bytes());
        let e = parse(&f, None).unwrap_err().to_string();
        assert!(e.contains("face 1") && e.contains("200 entries"), "{e}");
        // ASCII: the second face's list runs past the end of the file.
        let mut f = header("ascii", defs);
        f.extend(b"0 0 0\n3 0 0 0\n5 0 0 0\n");
        let e = parse(&f, None).unwrap_err().to_string();
        assert!(e.contains("line 12") && e.contains("face 1"), "{e}");
        // Fewer faces than declared.
        let mut f = header("ascii", defs);
        f.extend(b"0 0 0\n3 0 0 0\n");
        let e = parse(&f, None).unwrap_err().to_string();
        assert!(
            e.contains("element face: the file ends after 1 of its 2"),
            "{e}"
        );
        // Honest faces are read past.
        let mut f = header("ascii", defs);
        f.extend(b"0 0 0\n3 0 0 0\n4 0 0 0 0\n");
        assert_eq!(parse(&f, None).unwrap().len(), 1);
    }

    #[test]
    fn every_scalar_type_in_both_byte_orders() {
        let types = [
            "char", "uchar", "short", "ushort", "int", "uint", "float", "double",
        ];
        let names = [
            "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64",
        ];
        for (big, format) in [(false, "binary_little_endian"), (true, "binary_big_endian")] {
            for spelling in [types, names] {
                let mut defs = String::from(
                    "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n",
                );
                for (k, t) in spelling.iter().enumerate() {
                    defs += &format!("property {t} v{k}\n");
                }
                let mut f = header(format, &defs);
                let mut put = |b: &[u8]| {
                    let mut b = b.to_vec();
                    if big {
                        b.reverse();
                    }
                    f.extend(b);
                };
                for v in [1f32, 2.0, 3.0] {
                    put(&v.to_le_bytes());
                }
                put(&(-5i8).to_le_bytes());
                put(&250u8.to_le_bytes());
                put(&(-30000i16).to_le_bytes());
                put(&60000u16.to_le_bytes());
                put(&(-2_000_000_000i32).to_le_bytes());
                put(&4_000_000_000u32.to_le_bytes());
                put(&0.5f32.to_le_bytes());
                put(&0.25f64.to_le_bytes());
                let c = parse(&f, None).unwrap();
                assert_eq!(c.positions()[0], [1.0, 2.0, 3.0], "{format}");
                let got: Vec<f32> = (0..8)
                    .map(|k| c.scalar(&format!("v{k}")).unwrap().values[0])
                    .collect();
                assert_eq!(
                    got,
                    [-5.0, 250.0, -30000.0, 60000.0, -2e9, 4e9, 0.5, 0.25],
                    "{format} {spelling:?}"
                );
            }
        }
    }

    #[test]
    fn an_ascii_integer_outside_its_type_is_refused() {
        let mut f = header(
            "ascii",
            "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n",
        );
        f.extend(b"0 0 0 300 0 0\n");
        let e = parse(&f, None).unwrap_err().to_string();
        assert!(
            e.contains("vertex 0") && e.contains("300 is outside"),
            "{e}"
        );
    }

    #[test]
    fn diffuse_colour_names_and_elements_before_the_vertices() {
        let mut f = header(
            "ascii",
            "element material 1\nproperty list uchar float params\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nproperty uchar diffuse_red\nproperty uchar diffuse_green\nproperty uchar diffuse_blue\n",
        );
        f.extend(b"2 0.5 0.5\n1 2 3 7 8 9\n");
        let c = parse(&f, None).unwrap();
        assert_eq!(c.rgb().unwrap()[0], [7, 8, 9]);
    }

    #[test]
    fn malformed_headers() {
        assert!(matches!(
            parse(
                b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n",
                None
            ),
            Err(FormatProblem::HeaderInconsistent(_))
        ));
        assert!(matches!(
            parse(b"ply\nformat weird 1.0\nend_header\n", None),
            Err(FormatProblem::Header { .. })
        ));
        assert!(matches!(
            parse(b"ply\nformat ascii 1.0\nelement face 1\nend_header\n", None),
            Err(FormatProblem::HeaderInconsistent(_))
        ));
    }
}
