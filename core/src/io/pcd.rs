//! PCD (Point Cloud Library) reader and writer.
//!
//! Reads `DATA ascii`, `binary` and `binary_compressed` (LZF, field-major), PCD v0.5–v0.7.
//! Fields: `x y z` (F4 or F8, required); colour as packed `rgb` (the f32 bits are `0x00RRGGBB`,
//! or U4), `rgba` (U4, alpha ignored) or separate `r g b` (U1); `intensity` of any numeric type;
//! every other single-valued field becomes a [`ScalarField`]; fields with `COUNT > 1` and PCL's
//! `_` padding are skipped and listed in [`crate::CloudOrigin::skipped_fields`]. Organized clouds
//! (`HEIGHT > 1`) load with their NaN points dropped and counted.
//!
//! Every count in the header is checked against the bytes present before anything is allocated.

use std::path::Path;

use super::{Encoding, lzf};
use crate::cloud::{CloudOrigin, CloudParts, GreySource, PointCloud, ScalarField, grey_of_colours};
use crate::error::{Error, FormatProblem};

/// Longest header we accept before the `DATA` line.
const MAX_HEADER_BYTES: usize = 1 << 20;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Signed,
    Unsigned,
    Float,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    kind: Kind,
    count: usize,
}

impl Field {
    fn bytes(&self) -> usize {
        self.size * self.count
    }
}

#[derive(Debug)]
struct Header {
    fields: Vec<Field>,
    width: u64,
    height: u64,
    points: u64,
    viewpoint: Option<[f64; 7]>,
    encoding: Encoding,
    /// Byte offset of the data section.
    data_start: usize,
    /// Line number of the first data line (for ASCII errors).
    data_line: usize,
}

fn header_err(line: usize, message: impl Into<String>) -> FormatProblem {
    FormatProblem::Header {
        line,
        message: message.into(),
    }
}

fn parse_header(bytes: &[u8]) -> Result<Header, FormatProblem> {
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut names: Option<Vec<String>> = None;
    let mut sizes: Option<Vec<usize>> = None;
    let mut kinds: Option<Vec<Kind>> = None;
    let mut counts: Option<Vec<usize>> = None;
    let mut width: Option<u64> = None;
    let mut height: Option<u64> = None;
    let mut points: Option<u64> = None;
    let mut viewpoint = None;
    loop {
        if pos >= bytes.len() {
            return Err(FormatProblem::HeaderInconsistent("no DATA line".into()));
        }
        if pos > MAX_HEADER_BYTES {
            return Err(FormatProblem::HeaderInconsistent(format!(
                "no DATA line in the first {MAX_HEADER_BYTES} bytes"
            )));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |e| pos + e);
        line_no += 1;
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(header_err(line_no, "not text (is this a PCD file?)"));
        };
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let mut tokens = text.split_whitespace();
        let key = tokens.next().unwrap_or_default().to_ascii_uppercase();
        let rest: Vec<&str> = tokens.collect();
        let parse_u64 = |s: &str| -> Result<u64, FormatProblem> {
            s.parse::<u64>().map_err(|_| {
                header_err(
                    line_no,
                    format!("{key}: '{s}' is not a non-negative integer"),
                )
            })
        };
        let single = |rest: &[&str]| -> Result<u64, FormatProblem> {
            match rest {
                [v] => parse_u64(v),
                _ => Err(header_err(
                    line_no,
                    format!("{key} takes one value, got {}", rest.len()),
                )),
            }
        };
        match key.as_str() {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => names = Some(rest.iter().map(|s| s.to_string()).collect()),
            "SIZE" => {
                let v = rest
                    .iter()
                    .map(|s| parse_u64(s).map(|v| v as usize))
                    .collect::<Result<_, _>>()?;
                sizes = Some(v);
            }
            "TYPE" => {
                let v = rest
                    .iter()
                    .map(|s| match *s {
                        "I" | "i" => Ok(Kind::Signed),
                        "U" | "u" => Ok(Kind::Unsigned),
                        "F" | "f" => Ok(Kind::Float),
                        other => Err(header_err(
                            line_no,
                            format!("TYPE '{other}' is not I, U or F"),
                        )),
                    })
                    .collect::<Result<_, _>>()?;
                kinds = Some(v);
            }
            "COUNT" => {
                let v = rest
                    .iter()
                    .map(|s| parse_u64(s).map(|v| v as usize))
                    .collect::<Result<_, _>>()?;
                counts = Some(v);
            }
            "WIDTH" => width = Some(single(&rest)?),
            "HEIGHT" => height = Some(single(&rest)?),
            "POINTS" => points = Some(single(&rest)?),
            "VIEWPOINT" => {
                let v: Result<Vec<f64>, _> = rest.iter().map(|s| s.parse::<f64>()).collect();
                match v {
                    Ok(v) if v.len() == 7 && v.iter().all(|x| x.is_finite()) => {
                        let mut a = [0.0; 7];
                        a.copy_from_slice(&v);
                        viewpoint = Some(a);
                    }
                    _ => return Err(header_err(line_no, "VIEWPOINT needs 7 finite numbers")),
                }
            }
            "DATA" => {
                let encoding = match rest.first().map(|s| s.to_ascii_lowercase()).as_deref() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary") => Encoding::BinaryLittleEndian,
                    Some("binary_compressed") => Encoding::BinaryCompressed,
                    Some(other) => {
                        return Err(header_err(
                            line_no,
                            format!("DATA '{other}' is not ascii, binary or binary_compressed"),
                        ));
                    }
                    None => return Err(header_err(line_no, "DATA needs a value")),
                };
                let names = names.ok_or_else(|| missing("FIELDS"))?;
                let sizes = sizes.ok_or_else(|| missing("SIZE"))?;
                let kinds = kinds.ok_or_else(|| missing("TYPE"))?;
                let counts = counts.unwrap_or_else(|| vec![1; names.len()]);
                if sizes.len() != names.len()
                    || kinds.len() != names.len()
                    || counts.len() != names.len()
                {
                    return Err(FormatProblem::HeaderInconsistent(format!(
                        "{} FIELDS but {} SIZE, {} TYPE and {} COUNT entries",
                        names.len(),
                        sizes.len(),
                        kinds.len(),
                        counts.len()
                    )));
                }
                let mut fields = Vec::with_capacity(names.len());
                for (((name, size), kind), count) in
                    names.into_iter().zip(sizes).zip(kinds).zip(counts)
                {
                    let ok = match kind {
                        Kind::Float => size == 4 || size == 8,
                        _ => matches!(size, 1 | 2 | 4 | 8),
                    };
                    if !ok {
                        return Err(FormatProblem::Unsupported(format!(
                            "field {name}: TYPE {} with SIZE {size}",
                            match kind {
                                Kind::Float => "F",
                                Kind::Signed => "I",
                                Kind::Unsigned => "U",
                            }
                        )));
                    }
                    if count == 0 || count > 1 << 20 {
                        return Err(FormatProblem::HeaderInconsistent(format!(
                            "field {name}: COUNT {count} is not in 1..=1048576"
                        )));
                    }
                    fields.push(Field {
                        name,
                        size,
                        kind,
                        count,
                    });
                }
                let width = width.ok_or_else(|| missing("WIDTH"))?;
                let height = height.unwrap_or(1);
                let wh = width.checked_mul(height).ok_or_else(|| {
                    FormatProblem::HeaderInconsistent(format!(
                        "WIDTH {width} × HEIGHT {height} overflows"
                    ))
                })?;
                let points = points.unwrap_or(wh);
                if points != wh {
                    return Err(FormatProblem::HeaderInconsistent(format!(
                        "POINTS {points} disagrees with WIDTH {width} × HEIGHT {height} = {wh}"
                    )));
                }
                return Ok(Header {
                    fields,
                    width,
                    height,
                    points,
                    viewpoint,
                    encoding,
                    data_start: pos,
                    data_line: line_no + 1,
                });
            }
            other => return Err(header_err(line_no, format!("unknown header key '{other}'"))),
        }
    }
}

fn missing(key: &str) -> FormatProblem {
    FormatProblem::HeaderInconsistent(format!("no {key} line before DATA"))
}

/// Where each field's values live in the decoded data.
enum Layout {
    /// Point-major: point `i`, field at `offsets[f]` within a record of `stride` bytes.
    PointMajor { stride: usize, offsets: Vec<usize> },
    /// Field-major (binary_compressed): field `f` starts at `starts[f]`.
    FieldMajor { starts: Vec<usize> },
}

impl Layout {
    fn offset(&self, fields: &[Field], f: usize, i: usize) -> usize {
        match self {
            Layout::PointMajor { stride, offsets } => i * stride + offsets[f],
            Layout::FieldMajor { starts } => starts[f] + i * fields[f].bytes(),
        }
    }
}

fn read_num(data: &[u8], at: usize, field: &Field) -> f64 {
    let b = &data[at..at + field.size];
    let mut a8 = [0u8; 8];
    a8[..field.size].copy_from_slice(b);
    match (field.kind, field.size) {
        (Kind::Float, 4) => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (Kind::Float, _) => f64::from_le_bytes(a8),
        (Kind::Unsigned, 1) => f64::from(b[0]),
        (Kind::Unsigned, 2) => f64::from(u16::from_le_bytes([b[0], b[1]])),
        (Kind::Unsigned, 4) => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (Kind::Unsigned, _) => u64::from_le_bytes(a8) as f64,
        (Kind::Signed, 1) => f64::from(b[0] as i8),
        (Kind::Signed, 2) => f64::from(i16::from_le_bytes([b[0], b[1]])),
        (Kind::Signed, 4) => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        (Kind::Signed, _) => i64::from_le_bytes(a8) as f64,
    }
}

fn read_bits32(data: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]])
}

/// Encodes one ASCII token as the field's little-endian binary value.
fn encode_token(token: &str, field: &Field, out: &mut Vec<u8>) -> Result<(), String> {
    let bad = || {
        format!(
            "field {}: '{token}' is not a valid {} value",
            field.name,
            kind_name(field)
        )
    };
    match (field.kind, field.size) {
        (Kind::Float, 4) => {
            // Packed colour is written as the float whose bits are the colour.
            let v: f32 = token.parse().map_err(|_| bad())?;
            out.extend_from_slice(&v.to_le_bytes());
        }
        (Kind::Float, _) => {
            let v: f64 = token.parse().map_err(|_| bad())?;
            out.extend_from_slice(&v.to_le_bytes());
        }
        (Kind::Unsigned, size) => {
            let v: u64 = token.parse().map_err(|_| bad())?;
            if size < 8 && v >> (size * 8) != 0 {
                return Err(format!(
                    "field {}: {v} does not fit in {size} bytes",
                    field.name
                ));
            }
            out.extend_from_slice(&v.to_le_bytes()[..size]);
        }
        (Kind::Signed, size) => {
            let v: i64 = token.parse().map_err(|_| bad())?;
            let bits = size * 8;
            if bits < 64 && (v < -(1i64 << (bits - 1)) || v >= 1i64 << (bits - 1)) {
                return Err(format!(
                    "field {}: {v} does not fit in {size} bytes",
                    field.name
                ));
            }
            out.extend_from_slice(&v.to_le_bytes()[..size]);
        }
    }
    Ok(())
}

/// The integer width of an unsigned field, 0 for other types.
fn integer_bits(field: &Field) -> u32 {
    if field.kind == Kind::Unsigned {
        8 * field.size as u32
    } else {
        0
    }
}

fn kind_name(field: &Field) -> String {
    let k = match field.kind {
        Kind::Float => "F",
        Kind::Signed => "I",
        Kind::Unsigned => "U",
    };
    format!("{k}{}", field.size)
}

/// Reads a PCD file.
pub fn read(path: &Path) -> Result<PointCloud, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes, Some(path)).map_err(|p| Error::format(path, p))
}

/// Parses PCD bytes; `path` is recorded as the cloud's origin.
pub fn parse(bytes: &[u8], path: Option<&Path>) -> Result<PointCloud, FormatProblem> {
    if bytes.is_empty() {
        return Err(FormatProblem::Empty);
    }
    let header = parse_header(bytes)?;
    let stride: usize = header.fields.iter().map(Field::bytes).sum();
    let n_declared = header.points;
    let body = &bytes[header.data_start..];

    let (data, layout): (std::borrow::Cow<[u8]>, Layout) = match header.encoding {
        Encoding::Ascii => {
            let mut buf = Vec::new();
            let mut count = 0u64;
            for (k, line) in body.split(|&b| b == b'\n').enumerate() {
                if count == n_declared {
                    break;
                }
                let line_no = header.data_line + k;
                let text = std::str::from_utf8(line)
                    .map_err(|_| FormatProblem::Data {
                        line: Some(line_no),
                        message: "not text".into(),
                    })?
                    .trim();
                if text.is_empty() || text.starts_with('#') {
                    continue;
                }
                let mut tokens = text.split_whitespace();
                for field in &header.fields {
                    for _ in 0..field.count {
                        let Some(tok) = tokens.next() else {
                            return Err(FormatProblem::Data {
                                line: Some(line_no),
                                message: format!("too few values (field {} missing)", field.name),
                            });
                        };
                        encode_token(tok, field, &mut buf).map_err(|message| {
                            FormatProblem::Data {
                                line: Some(line_no),
                                message,
                            }
                        })?;
                    }
                }
                if tokens.next().is_some() {
                    return Err(FormatProblem::Data {
                        line: Some(line_no),
                        message: format!(
                            "more values than the {} FIELDS declare",
                            header.fields.len()
                        ),
                    });
                }
                count += 1;
            }
            if count < n_declared {
                return Err(FormatProblem::Truncated {
                    declared: n_declared,
                    found: count,
                    unit: "points",
                });
            }
            let offsets = field_offsets(&header.fields);
            (
                std::borrow::Cow::Owned(buf),
                Layout::PointMajor { stride, offsets },
            )
        }
        Encoding::BinaryLittleEndian => {
            let need = (stride as u64).checked_mul(n_declared);
            let have_points = body.len().checked_div(stride).unwrap_or(0) as u64;
            match need {
                Some(need) if need <= body.len() as u64 => {}
                _ => {
                    return Err(FormatProblem::Truncated {
                        declared: n_declared,
                        found: have_points,
                        unit: "points",
                    });
                }
            }
            let offsets = field_offsets(&header.fields);
            (
                std::borrow::Cow::Borrowed(body),
                Layout::PointMajor { stride, offsets },
            )
        }
        Encoding::BinaryCompressed => {
            if body.len() < 8 {
                return Err(FormatProblem::Truncated {
                    declared: 8,
                    found: body.len() as u64,
                    unit: "bytes of compressed-size header",
                });
            }
            let compressed = read_bits32(body, 0) as usize;
            let uncompressed = read_bits32(body, 4) as u64;
            let need = (stride as u64).checked_mul(n_declared);
            if need != Some(uncompressed) {
                return Err(FormatProblem::HeaderInconsistent(format!(
                    "binary_compressed block says {uncompressed} bytes uncompressed, but {n_declared} points of {stride} bytes need {}",
                    need.map_or("more than 2^64".to_string(), |n| n.to_string())
                )));
            }
            let Some(payload) = body.get(8..8 + compressed) else {
                return Err(FormatProblem::Truncated {
                    declared: compressed as u64,
                    found: (body.len() - 8) as u64,
                    unit: "compressed bytes",
                });
            };
            // LZF expands at most 1 + 32/33-ish: bound the output by the input before allocating.
            let max_out = (compressed as u64).saturating_mul(264) / 2 + 64;
            if uncompressed > max_out {
                return Err(FormatProblem::Compression(format!(
                    "{compressed} compressed bytes cannot expand to the declared {uncompressed}"
                )));
            }
            let out = lzf::decompress(payload, uncompressed as usize)
                .map_err(FormatProblem::Compression)?;
            let mut starts = Vec::with_capacity(header.fields.len());
            let mut s = 0usize;
            for f in &header.fields {
                starts.push(s);
                s += f.bytes() * n_declared as usize;
            }
            (std::borrow::Cow::Owned(out), Layout::FieldMajor { starts })
        }
        // parse_header never yields it; PCD has no big-endian data.
        Encoding::BinaryBigEndian => {
            return Err(FormatProblem::Unsupported("big-endian PCD".into()));
        }
    };
    decode_points(&header, &data, &layout, path)
}

fn field_offsets(fields: &[Field]) -> Vec<usize> {
    let mut offsets = Vec::with_capacity(fields.len());
    let mut o = 0;
    for f in fields {
        offsets.push(o);
        o += f.bytes();
    }
    offsets
}

enum Colour {
    None,
    Packed(usize),
    Separate([usize; 3]),
}

fn decode_points(
    header: &Header,
    data: &[u8],
    layout: &Layout,
    path: Option<&Path>,
) -> Result<PointCloud, FormatProblem> {
    let fields = &header.fields;
    let find = |name: &str| fields.iter().position(|f| f.name == name);
    let mut xyz = [0usize; 3];
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        let Some(f) = find(name) else {
            return Err(FormatProblem::HeaderInconsistent(format!(
                "no '{name}' field"
            )));
        };
        if fields[f].count != 1 || fields[f].kind != Kind::Float {
            return Err(FormatProblem::Unsupported(format!(
                "coordinate field {name} must be F4 or F8 with COUNT 1"
            )));
        }
        xyz[a] = f;
    }
    let mut skipped = Vec::new();
    let colour = if let Some(f) = find("rgb").or_else(|| find("rgba")) {
        if fields[f].size != 4 || fields[f].count != 1 {
            return Err(FormatProblem::Unsupported(format!(
                "field {} must be 4 bytes with COUNT 1",
                fields[f].name
            )));
        }
        Colour::Packed(f)
    } else if let (Some(r), Some(g), Some(b)) = (find("r"), find("g"), find("b")) {
        for &c in &[r, g, b] {
            if fields[c].size != 1 || fields[c].kind != Kind::Unsigned || fields[c].count != 1 {
                return Err(FormatProblem::Unsupported(format!(
                    "colour field {} must be U1 with COUNT 1",
                    fields[c].name
                )));
            }
        }
        Colour::Separate([r, g, b])
    } else {
        Colour::None
    };
    let colour_fields: Vec<usize> = match colour {
        Colour::None => vec![],
        Colour::Packed(f) => vec![f],
        Colour::Separate(c) => c.to_vec(),
    };
    let intensity = find("intensity").filter(|&f| fields[f].count == 1);
    let mut scalar_idx = Vec::new();
    for (k, f) in fields.iter().enumerate() {
        if xyz.contains(&k) || colour_fields.contains(&k) {
            continue;
        }
        if f.name == "_" {
            skipped.push("_ (padding)".to_string());
        } else if f.count > 1 {
            skipped.push(format!("{} (COUNT {})", f.name, f.count));
        } else {
            scalar_idx.push(k);
        }
    }

    let n = header.points as usize;
    let mut positions = Vec::with_capacity(n);
    let mut rgb: Option<Vec<[u8; 3]>> = match colour {
        Colour::None => None,
        _ => Some(Vec::with_capacity(n)),
    };
    let mut scalars: Vec<ScalarField> = scalar_idx
        .iter()
        .map(|&k| ScalarField {
            name: fields[k].name.clone(),
            values: Vec::with_capacity(n),
        })
        .collect();
    let mut dropped = 0usize;
    for i in 0..n {
        let coord = |a: usize| read_num(data, layout.offset(fields, xyz[a], i), &fields[xyz[a]]);
        let p = [coord(0), coord(1), coord(2)];
        let p32 = [p[0] as f32, p[1] as f32, p[2] as f32];
        if !p32.iter().all(|c| c.is_finite()) {
            dropped += 1;
            continue;
        }
        positions.push(p32);
        if let Some(rgb) = rgb.as_mut() {
            let c = match colour {
                Colour::Packed(f) => {
                    let v = read_bits32(data, layout.offset(fields, f, i));
                    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
                }
                Colour::Separate([r, g, b]) => [
                    data[layout.offset(fields, r, i)],
                    data[layout.offset(fields, g, i)],
                    data[layout.offset(fields, b, i)],
                ],
                Colour::None => [0, 0, 0],
            };
            rgb.push(c);
        }
        for (s, &k) in scalars.iter_mut().zip(&scalar_idx) {
            s.values
                .push(read_num(data, layout.offset(fields, k, i), &fields[k]) as f32);
        }
    }

    let (grey, grey_source) = if let Some(rgb) = &rgb {
        grey_of_colours(rgb)
    } else if let Some(f) = intensity {
        let pos = scalar_idx.iter().position(|&k| k == f).unwrap_or(0);
        let values = &scalars[pos].values;
        (
            super::normalise_intensity(values, Some(integer_bits(&fields[f])))?,
            GreySource::Intensity,
        )
    } else {
        (vec![0.5; positions.len()], GreySource::None)
    };

    let encoding_name = match header.encoding {
        Encoding::Ascii => "ascii",
        Encoding::BinaryCompressed => "binary_compressed",
        _ => "binary",
    };
    let origin = CloudOrigin {
        path: path.map(Path::to_path_buf),
        format: format!("PCD {encoding_name}"),
        viewpoint: header.viewpoint,
        organized: (header.height > 1).then_some((header.width, header.height)),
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

/// Serialises a cloud as PCD v0.7 with fields `x y z [rgb] [intensity] [scalars…]`, all F4.
pub fn to_bytes(cloud: &PointCloud, encoding: Encoding) -> Result<Vec<u8>, FormatProblem> {
    let mut names = vec!["x".to_string(), "y".into(), "z".into()];
    if cloud.rgb().is_some() {
        names.push("rgb".into());
    }
    let write_intensity = cloud.rgb().is_none()
        && cloud.grey_source() == GreySource::Intensity
        && cloud.scalar("intensity").is_none();
    if write_intensity {
        names.push("intensity".into());
    }
    for s in cloud.scalars() {
        names.push(s.name.clone());
    }
    let nf = names.len();
    let n = cloud.len();
    let vp = cloud
        .origin()
        .viewpoint
        .unwrap_or([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let data_word = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::BinaryLittleEndian => "binary",
        Encoding::BinaryCompressed => "binary_compressed",
        Encoding::BinaryBigEndian => {
            return Err(FormatProblem::Unsupported("big-endian PCD".into()));
        }
    };
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT {}\nPOINTS {n}\nDATA {data_word}\n",
        names.join(" "),
        vec!["4"; nf].join(" "),
        vec!["F"; nf].join(" "),
        vec!["1"; nf].join(" "),
        vp.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" "),
    )
    .into_bytes();
    // Column values as f32 (the packed colour is a float by its bits).
    let column = |f: usize, i: usize| -> f32 {
        let p = cloud.positions()[i];
        if f < 3 {
            return p[f];
        }
        let mut k = 3;
        if let Some(rgb) = cloud.rgb() {
            if f == k {
                let c = rgb[i];
                return f32::from_bits(
                    (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]),
                );
            }
            k += 1;
        }
        if write_intensity {
            if f == k {
                return cloud.grey()[i];
            }
            k += 1;
        }
        cloud.scalars()[f - k].values[i]
    };
    match encoding {
        Encoding::Ascii => {
            use std::fmt::Write as _;
            let mut s = String::new();
            for i in 0..n {
                for f in 0..nf {
                    let v = column(f, i);
                    if f > 0 {
                        s.push(' ');
                    }
                    let _ = write!(s, "{v:?}");
                }
                s.push('\n');
            }
            out.extend_from_slice(s.as_bytes());
        }
        Encoding::BinaryLittleEndian => {
            out.reserve(n * nf * 4);
            for i in 0..n {
                for f in 0..nf {
                    out.extend_from_slice(&column(f, i).to_le_bytes());
                }
            }
        }
        _ => {
            let mut raw = Vec::with_capacity(n * nf * 4);
            for f in 0..nf {
                for i in 0..n {
                    raw.extend_from_slice(&column(f, i).to_le_bytes());
                }
            }
            let packed = lzf::compress(&raw);
            let too_big =
                |_| FormatProblem::Unsupported("cloud too large for binary_compressed".into());
            out.extend_from_slice(&u32::try_from(packed.len()).map_err(too_big)?.to_le_bytes());
            out.extend_from_slice(&u32::try_from(raw.len()).map_err(too_big)?.to_le_bytes());
            out.extend_from_slice(&packed);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(
        fields: &str,
        size: &str,
        ty: &str,
        count: &str,
        w: u64,
        h: u64,
        data: &str,
    ) -> Vec<u8> {
        format!(
            "# .PCD v0.7\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {ty}\nCOUNT {count}\nWIDTH {w}\nHEIGHT {h}\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS {}\nDATA {data}\n",
            w * h
        )
        .into_bytes()
    }

    fn packed(r: u8, g: u8, b: u8) -> f32 {
        f32::from_bits((u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b))
    }

    #[test]
    fn ascii_with_packed_rgb_float() {
        let mut f = header("x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1", 2, 1, "ascii");
        f.extend(
            format!(
                "0 0 0 {:e}\n1.5 -2 3 {:e}\n",
                packed(10, 10, 10),
                packed(255, 0, 0)
            )
            .as_bytes(),
        );
        let c = parse(&f, None).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c.positions()[1], [1.5, -2.0, 3.0]);
        assert_eq!(c.rgb().unwrap(), &[[10, 10, 10], [255, 0, 0]]);
        assert_eq!(c.grey_source(), GreySource::Luminance);
        assert!((c.grey()[0] - 10.0 / 255.0).abs() < 1e-7);
        assert!((c.grey_f64(1) - 0.299).abs() < 1e-12);
        assert_eq!(
            c.origin().viewpoint,
            Some([1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0])
        );
        assert_eq!(c.origin().format, "PCD ascii");
    }

    #[test]
    fn binary_rgba_u32_and_intensity_scalar() {
        let mut f = header(
            "x y z rgba intensity",
            "4 4 4 4 4",
            "F F F U F",
            "1 1 1 1 1",
            1,
            1,
            "binary",
        );
        for v in [1.0f32, 2.0, 3.0] {
            f.extend(v.to_le_bytes());
        }
        f.extend(0xFF20_2020u32.to_le_bytes());
        f.extend(0.25f32.to_le_bytes());
        let c = parse(&f, None).unwrap();
        assert_eq!(c.rgb().unwrap()[0], [0x20, 0x20, 0x20]);
        assert_eq!(c.grey_source(), GreySource::Grey);
        assert_eq!(c.scalar("intensity").unwrap().values, vec![0.25]);
    }

    #[test]
    fn separate_rgb_bytes_and_double_coordinates() {
        let mut f = header(
            "x y z r g b",
            "8 8 8 1 1 1",
            "F F F U U U",
            "1 1 1 1 1 1",
            1,
            1,
            "binary",
        );
        for v in [0.5f64, 0.25, 0.125] {
            f.extend(v.to_le_bytes());
        }
        f.extend([1u8, 2, 3]);
        let c = parse(&f, None).unwrap();
        assert_eq!(c.positions()[0], [0.5, 0.25, 0.125]);
        assert_eq!(c.rgb().unwrap()[0], [1, 2, 3]);
    }

    #[test]
    fn intensity_only_gives_grey() {
        let mut f = header(
            "x y z intensity",
            "4 4 4 1",
            "F F F U",
            "1 1 1 1",
            2,
            1,
            "ascii",
        );
        f.extend(b"0 0 0 0\n1 1 1 255\n");
        let c = parse(&f, None).unwrap();
        assert_eq!(c.grey_source(), GreySource::Intensity);
        assert_eq!(c.grey(), &[0.0, 1.0]);
        assert!(c.rgb().is_none());
    }

    #[test]
    fn no_colour_loads_with_constant_grey() {
        let mut f = header("x y z", "4 4 4", "F F F", "1 1 1", 1, 1, "ascii");
        f.extend(b"1 2 3\n");
        let c = parse(&f, None).unwrap();
        assert_eq!(c.grey_source(), GreySource::None);
        assert_eq!(c.grey(), &[0.5]);
    }

    #[test]
    fn organized_with_nan_points_and_count_gt_1_skipped() {
        let mut f = header(
            "x y z fpfh label",
            "4 4 4 4 4",
            "F F F F U",
            "1 1 1 3 1",
            2,
            2,
            "binary",
        );
        for i in 0..4u32 {
            let x = if i == 1 { f32::NAN } else { i as f32 };
            for v in [x, 0.0, 1.0, 9.0, 9.0, 9.0] {
                f.extend(v.to_le_bytes());
            }
            f.extend((100 + i).to_le_bytes());
        }
        let c = parse(&f, None).unwrap();
        assert_eq!(c.len(), 3);
        assert_eq!(c.nonfinite_dropped(), 1);
        assert_eq!(c.origin().organized, Some((2, 2)));
        assert_eq!(
            c.origin().skipped_fields,
            vec!["fpfh (COUNT 3)".to_string()]
        );
        assert_eq!(c.scalar("label").unwrap().values, vec![100.0, 102.0, 103.0]);
    }

    #[test]
    fn binary_compressed_round_trip_through_writer() {
        let mut f = header("x y z", "4 4 4", "F F F", "1 1 1", 3, 1, "ascii");
        f.extend(b"0 0 0\n1 2 3\n4 5 6\n");
        let c = parse(&f, None).unwrap();
        for enc in [
            Encoding::Ascii,
            Encoding::BinaryLittleEndian,
            Encoding::BinaryCompressed,
        ] {
            let bytes = to_bytes(&c, enc).unwrap();
            let back = parse(&bytes, None).unwrap();
            assert_eq!(back.positions(), c.positions(), "{enc:?}");
        }
    }

    #[test]
    fn writer_round_trips_colour_scalars_and_viewpoint() {
        let mut f = header(
            "x y z rgb curvature",
            "4 4 4 4 4",
            "F F F F F",
            "1 1 1 1 1",
            2,
            1,
            "ascii",
        );
        f.extend(
            format!(
                "0 0 0 {:e} 0.5\n1 2 3 {:e} 0.25\n",
                packed(1, 2, 3),
                packed(200, 200, 200)
            )
            .as_bytes(),
        );
        let c = parse(&f, None).unwrap();
        for enc in [
            Encoding::Ascii,
            Encoding::BinaryLittleEndian,
            Encoding::BinaryCompressed,
        ] {
            let back = parse(&to_bytes(&c, enc).unwrap(), None).unwrap();
            assert_eq!(back.rgb(), c.rgb());
            assert_eq!(back.scalar("curvature").unwrap().values, vec![0.5, 0.25]);
            assert_eq!(back.origin().viewpoint, c.origin().viewpoint);
        }
    }

    #[test]
    fn truncated_binary_reports_counts() {
        let mut f = header("x y z", "4 4 4", "F F F", "1 1 1", 10, 1, "binary");
        f.extend(vec![0u8; 12 * 4 + 5]);
        let e = parse(&f, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "truncated: header says 10 points, data holds 4"
        );
    }

    #[test]
    fn lying_headers_are_rejected_before_allocating() {
        let mut f = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1000000000000\nPOINTS 1000000000000\nDATA binary\n".to_vec();
        f.extend([0u8; 24]);
        assert!(matches!(
            parse(&f, None),
            Err(FormatProblem::Truncated { .. })
        ));
        let f = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967296\nDATA binary\n";
        assert!(matches!(
            parse(f, None),
            Err(FormatProblem::HeaderInconsistent(_))
        ));
        let f = b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 3\nDATA binary\n";
        assert!(matches!(
            parse(f, None),
            Err(FormatProblem::HeaderInconsistent(_))
        ));
        let f = b"FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA binary\n";
        assert!(matches!(parse(f, None), Err(FormatProblem::Unsupported(_))));
    }

    #[test]
    fn compressed_with_wrong_sizes_is_an_error() {
        let mut f = header(
            "x y z",
            "4 4 4",
            "F F F",
            "1 1 1",
            1,
            1,
            "binary_compressed",
        );
        f.extend(4u32.to_le_bytes());
        f.extend(999u32.to_le_bytes());
        f.extend([0u8; 4]);
        assert!(matches!(
            parse(&f, None),
            Err(FormatProblem::HeaderInconsistent(_))
        ));
        let mut f = header(
            "x y z",
            "4 4 4",
            "F F F",
            "1 1 1",
            1,
            1,
            "binary_compressed",
        );
        f.extend(100u32.to_le_bytes());
        f.extend(12u32.to_le_bytes());
        f.extend([0u8; 4]);
        assert!(matches!(
            parse(&f, None),
            Err(FormatProblem::Truncated { .. })
        ));
        let mut f = header(
            "x y z",
            "4 4 4",
            "F F F",
            "1 1 1",
            1,
            1,
            "binary_compressed",
        );
        f.extend(3u32.to_le_bytes());
        f.extend(12u32.to_le_bytes());
        f.extend([0x20, 0x05, 0x00]);
        assert!(matches!(
            parse(&f, None),
            Err(FormatProblem::Compression(_))
        ));
    }

    #[test]
    fn ascii_errors_carry_line_numbers() {
        let mut f = header("x y z", "4 4 4", "F F F", "1 1 1", 2, 1, "ascii");
        f.extend(b"0 0 0\n1 zwei 3\n");
        let e = parse(&f, None).unwrap_err().to_string();
        assert!(e.starts_with("line 13: field y"), "{e}");
        let mut f = header("x y z", "4 4 4", "F F F", "1 1 1", 3, 1, "ascii");
        f.extend(b"0 0 0\n");
        assert_eq!(
            parse(&f, None).unwrap_err().to_string(),
            "truncated: header says 3 points, data holds 1"
        );
    }

    #[test]
    fn empty_and_garbage() {
        assert_eq!(parse(b"", None).unwrap_err(), FormatProblem::Empty);
        assert!(parse(b"hello\n", None).is_err());
        assert!(parse(&[0xff, 0xfe, 0, 1], None).is_err());
    }
}
