//! RGB-D import (paper §3.1.1, equations 1–4): aligned depth and colour images and the
//! camera's intrinsics and extrinsics give a coloured cloud in the world frame.
//!
//! For a pixel (u, v) with depth d (metres, `raw × depth_scale`):
//! `x_c = (u − ppx)·d / fx`, `y_c = (v − ppy)·d / fy`, `z_c = d` (equation 1, after the
//! distortion model), and the camera frame relates to the world by `p_c = R·p_w + T`
//! (equation 2), so `p_w = Rᵀ·(p_c − T)`. The paper's extrinsics are `R = diag(1, −1, −1)`,
//! `T = 0` (equations 3–4): the default. Pixels of zero depth carry no measurement and are
//! dropped.
//!
//! Files:
//! - depth: a 16-bit greyscale PNG, aligned to the colour image;
//! - colour: an 8-bit RGB, RGBA or grey PNG, or a JPEG, of the same size;
//! - intrinsics: JSON in one of the layouts of [`INTRINSICS_LAYOUTS`]: the RealSense SDK's
//!   `rs2_intrinsics` names (`width`, `height`, `ppx`, `ppy`, `fx`, `fy`, optionally `model`
//!   — `"none"`, `"brown_conrady"`, `"inverse_brown_conrady"`; default none — with `coeffs`, 5
//!   numbers), the same with `cx`/`cy` for the principal point, either nested per stream
//!   (`{"color": {"intrinsics": {…}}}`, the colour stream's first since the depth is aligned to
//!   it), or Open3D's `PinholeCameraIntrinsic` (`width`, `height`, `intrinsic_matrix`: the 3×3
//!   matrix column-major); optionally `depth_scale` (metres per unit, at the top or in the
//!   stream; default 0.001, the D400 series');
//! - extrinsics: JSON `{"R": [[..], [..], [..]], "T": [x, y, z]}` (rows, world → camera, the
//!   paper's convention), or the SDK's `rs2_extrinsics` form `{"rotation": [9 numbers,
//!   column-major], "translation": [3]}`.
//!
//! Several frames of one object (the camera moved around it on the arm) merge into one cloud
//! with a voxel grid: the points of a voxel become their centroid, with their mean colour.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::cloud::{CloudOrigin, PointCloud};
use crate::error::Error;

/// Largest image accepted, pixels (a 4K frame is 8.3 M).
pub const MAX_PIXELS: u64 = 64 * 1024 * 1024;

/// Lens distortion model, as the RealSense SDK names it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distortion {
    /// Pinhole.
    None,
    /// Brown–Conrady: deprojection undistorts iteratively.
    BrownConrady([f64; 5]),
    /// The SDK's inverse Brown–Conrady: deprojection applies the polynomial directly.
    InverseBrownConrady([f64; 5]),
}

/// Camera intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Principal point x, pixels.
    pub ppx: f64,
    /// Principal point y, pixels.
    pub ppy: f64,
    /// Focal length x, pixels.
    pub fx: f64,
    /// Focal length y, pixels.
    pub fy: f64,
    /// Distortion.
    pub distortion: Distortion,
    /// Metres per depth unit.
    pub depth_scale: f64,
}

/// World → camera: `p_c = R·p_w + T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrinsics {
    /// Rotation, rows.
    pub r: [[f64; 3]; 3],
    /// Translation, metres.
    pub t: [f64; 3],
}

impl Default for Extrinsics {
    /// The paper's: `R = diag(1, −1, −1)`, `T = 0`.
    fn default() -> Self {
        Extrinsics {
            r: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            t: [0.0; 3],
        }
    }
}

fn problem(path: &Path, message: impl Into<String>) -> Error {
    Error::Model {
        source_name: path.display().to_string(),
        message: message.into(),
    }
}

fn json(path: &Path) -> Result<serde_json::Value, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| problem(path, format!("not valid JSON: {e}")))
}

fn number(v: &serde_json::Value, key: &str, path: &Path) -> Result<f64, Error> {
    match v.get(key).and_then(serde_json::Value::as_f64) {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(problem(
            path,
            format!("'{key}' is {x}, not a finite number"),
        )),
        None => Err(problem(path, format!("'{key}' is missing or not a number"))),
    }
}

fn numbers(v: &serde_json::Value, key: &str, n: usize, path: &Path) -> Result<Vec<f64>, Error> {
    let a = v
        .get(key)
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| problem(path, format!("'{key}' is missing or not an array")))?;
    let flat: Vec<f64> = a
        .iter()
        .flat_map(|x| match x.as_array() {
            Some(row) => row
                .iter()
                .map(serde_json::Value::as_f64)
                .collect::<Vec<_>>(),
            None => vec![x.as_f64()],
        })
        .map(|x| x.filter(|x| x.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| {
            problem(
                path,
                format!("'{key}' holds something that is not a finite number"),
            )
        })?;
    if flat.len() != n {
        return Err(problem(
            path,
            format!("'{key}' has {} numbers, expected {n}", flat.len()),
        ));
    }
    Ok(flat)
}

/// The intrinsics layouts [`Intrinsics::load`] understands, as its errors list them.
pub const INTRINSICS_LAYOUTS: &str = "the RealSense layout (width, height, ppx, ppy, fx, fy), \
the same with cx, cy, either nested per stream ({\"color\": {\"intrinsics\": {…}}}), or \
Open3D's PinholeCameraIntrinsic (width, height, intrinsic_matrix)";

/// The object that holds the intrinsics: the document itself, or its `intrinsics` member, or a
/// stream's (`color`, `colour`, `depth`; each maybe with its own `intrinsics` member).
fn intrinsics_object(v: &serde_json::Value) -> &serde_json::Value {
    let holds = |o: &serde_json::Value| {
        o.get("fx").is_some() || o.get("intrinsic_matrix").is_some() || o.get("width").is_some()
    };
    if holds(v) {
        return v;
    }
    for key in ["intrinsics", "color", "colour", "rgb", "depth"] {
        if let Some(o) = v.get(key)
            && let Some(inner) = o.get("intrinsics").or(Some(o))
            && holds(inner)
        {
            return inner;
        }
    }
    v
}

impl Intrinsics {
    /// Reads intrinsics JSON in any of [`INTRINSICS_LAYOUTS`]; a file in none of them is
    /// refused naming the key it lacks and listing the layouts.
    pub fn load(path: &Path) -> Result<Intrinsics, Error> {
        let root = json(path)?;
        let v = intrinsics_object(&root).clone();
        let layout_problem = |key: &str| {
            problem(
                path,
                format!("'{key}' is missing: the intrinsics must be in {INTRINSICS_LAYOUTS}"),
            )
        };
        let dim = |key: &str| -> Result<u32, Error> {
            if v.get(key).is_none() {
                return Err(layout_problem(key));
            }
            let x = number(&v, key, path)?;
            if x < 1.0 || x.fract() != 0.0 || x > 65_535.0 {
                return Err(problem(path, format!("'{key}' = {x} is not an image size")));
            }
            Ok(x as u32)
        };
        let (width, height) = (dim("width")?, dim("height")?);
        let (ppx, ppy, fx, fy) = if v.get("intrinsic_matrix").is_some() {
            // Open3D: [fx, 0, 0, 0, fy, 0, cx, cy, 1], the matrix column by column.
            let k = numbers(&v, "intrinsic_matrix", 9, path)?;
            if k[1] != 0.0 || k[2] != 0.0 || k[5] != 0.0 || k[8] != 1.0 {
                return Err(problem(
                    path,
                    format!(
                        "'intrinsic_matrix' {k:?} is not a pinhole matrix [fx, 0, 0, 0, fy, 0, cx, cy, 1] (column-major)"
                    ),
                ));
            }
            (k[6], k[7], k[0], k[4])
        } else {
            let pick = |a: &str, b: &str| -> Result<f64, Error> {
                match (v.get(a), v.get(b)) {
                    (Some(_), _) => number(&v, a, path),
                    (None, Some(_)) => number(&v, b, path),
                    (None, None) => Err(layout_problem(a)),
                }
            };
            let focal = |key: &str| -> Result<f64, Error> {
                if v.get(key).is_none() {
                    return Err(layout_problem(key));
                }
                number(&v, key, path)
            };
            (
                pick("ppx", "cx")?,
                pick("ppy", "cy")?,
                focal("fx")?,
                focal("fy")?,
            )
        };
        if fx <= 0.0 || fy <= 0.0 {
            return Err(problem(
                path,
                format!("focal lengths must be > 0, got fx {fx}, fy {fy}"),
            ));
        }
        let coeffs = match v.get("coeffs") {
            Some(_) => {
                let c = numbers(&v, "coeffs", 5, path)?;
                [c[0], c[1], c[2], c[3], c[4]]
            }
            None => [0.0; 5],
        };
        let model = v
            .get("model")
            .and_then(serde_json::Value::as_str)
            .unwrap_or("none")
            .to_ascii_lowercase()
            .replace([' ', '-'], "_");
        let distortion = match model
            .trim_start_matches("distortion.")
            .trim_start_matches("rs2_distortion_")
        {
            _ if coeffs.iter().all(|c| *c == 0.0) => Distortion::None,
            "none" => Distortion::None,
            "brown_conrady" | "modified_brown_conrady" => Distortion::BrownConrady(coeffs),
            "inverse_brown_conrady" => Distortion::InverseBrownConrady(coeffs),
            other => {
                return Err(problem(
                    path,
                    format!(
                        "distortion model '{other}' is not supported (none, brown_conrady, inverse_brown_conrady)"
                    ),
                ));
            }
        };
        // The scale sits beside the intrinsics, at the top, or with the depth stream.
        let scale_holder = [Some(&v), Some(&root), root.get("depth")]
            .into_iter()
            .flatten()
            .find(|o| o.get("depth_scale").is_some());
        let depth_scale = match scale_holder {
            Some(o) => number(o, "depth_scale", path)?,
            None => 0.001,
        };
        if !(depth_scale > 0.0 && depth_scale < 1.0) {
            return Err(problem(
                path,
                format!("depth_scale {depth_scale} m per unit is not plausible (0 < scale < 1)"),
            ));
        }
        Ok(Intrinsics {
            width,
            height,
            ppx,
            ppy,
            fx,
            fy,
            distortion,
            depth_scale,
        })
    }

    /// The camera-frame point of pixel (u, v) at depth `d_m`.
    pub fn deproject(&self, u: f64, v: f64, d_m: f64) -> [f64; 3] {
        let mut x = (u - self.ppx) / self.fx;
        let mut y = (v - self.ppy) / self.fy;
        match self.distortion {
            Distortion::None => {}
            Distortion::InverseBrownConrady(c) => {
                let r2 = x * x + y * y;
                let f = 1.0 + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2;
                let ux = x * f + 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
                let uy = y * f + 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
                x = ux;
                y = uy;
            }
            Distortion::BrownConrady(c) => {
                // Undistort by fixed-point iteration (the SDK's approach).
                let (xd, yd) = (x, y);
                for _ in 0..10 {
                    let r2 = x * x + y * y;
                    let icdist = 1.0 / (1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2);
                    let dx = 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
                    let dy = 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
                    x = (xd - dx) * icdist;
                    y = (yd - dy) * icdist;
                }
            }
        }
        [x * d_m, y * d_m, d_m]
    }
}

impl Extrinsics {
    /// Reads extrinsics JSON; the rotation must be a proper rotation (orthonormal, det +1).
    pub fn load(path: &Path) -> Result<Extrinsics, Error> {
        let v = json(path)?;
        let (r, t) = if v.get("R").is_some() {
            let r = numbers(&v, "R", 9, path)?;
            let t = numbers(&v, "T", 3, path)?;
            (
                [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]],
                [t[0], t[1], t[2]],
            )
        } else {
            // rs2_extrinsics: column-major.
            let r = numbers(&v, "rotation", 9, path)?;
            let t = numbers(&v, "translation", 3, path)?;
            (
                [[r[0], r[3], r[6]], [r[1], r[4], r[7]], [r[2], r[5], r[8]]],
                [t[0], t[1], t[2]],
            )
        };
        let e = Extrinsics { r, t };
        e.check().map_err(|m| problem(path, m))?;
        Ok(e)
    }

    /// Checks that R is a rotation.
    pub fn check(&self) -> Result<(), String> {
        let r = &self.r;
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                if (dot - want).abs() > 1e-4 {
                    return Err(format!(
                        "R is not orthonormal (row {} · row {} = {dot:.6})",
                        i + 1,
                        j + 1
                    ));
                }
            }
        }
        let det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
            - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
            + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        if det < 0.0 {
            return Err(format!(
                "R has determinant {det:.4}: a reflection, not a rotation"
            ));
        }
        if self.t.iter().any(|t| t.abs() > 100.0) {
            return Err(format!(
                "T = {:?} is more than 100 m away: are the units millimetres? T is in metres",
                self.t
            ));
        }
        Ok(())
    }

    /// World point of a camera-frame point: `Rᵀ·(p_c − T)`.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [p[0] - self.t[0], p[1] - self.t[1], p[2] - self.t[2]];
        std::array::from_fn(|j| (0..3).map(|i| self.r[i][j] * d[i]).sum())
    }
}

/// A decoded image: width, height, and samples (one per pixel for depth, RGB for colour).
struct Image<T> {
    width: u32,
    height: u32,
    pixels: Vec<T>,
}

/// A PNG's pixels; `accepted` names the formats the file could have been, for the error.
fn decode_png(
    path: &Path,
    bytes: &[u8],
    accepted: &str,
) -> Result<(png::OutputInfo, Vec<u8>), Error> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_limits(png::Limits {
        bytes: (MAX_PIXELS * 8) as usize,
    });
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder
        .read_info()
        .map_err(|e| problem(path, format!("not a readable {accepted}: {e}")))?;
    let info = reader.info();
    if u64::from(info.width) * u64::from(info.height) > MAX_PIXELS {
        return Err(problem(
            path,
            format!(
                "{}×{} pixels is larger than accepted",
                info.width, info.height
            ),
        ));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| problem(path, "the image is too large to decode"))?;
    let mut buf = vec![0; size];
    let out = reader
        .next_frame(&mut buf)
        .map_err(|e| problem(path, format!("cannot decode the PNG: {e}")))?;
    buf.truncate(out.buffer_size());
    Ok((out, buf))
}

fn load_depth(path: &Path) -> Result<Image<u16>, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (info, buf) = decode_png(path, &bytes, "16-bit PNG")?;
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        return Err(problem(
            path,
            format!(
                "a depth image must be 16-bit greyscale, this one is {:?} {:?}",
                info.bit_depth, info.color_type
            ),
        ));
    }
    let pixels = buf
        .chunks_exact(2)
        .map(|b| u16::from_be_bytes([b[0], b[1]]))
        .collect();
    Ok(Image {
        width: info.width,
        height: info.height,
        pixels,
    })
}

/// A JPEG colour image, decoded to 8-bit RGB.
fn load_jpeg(path: &Path, bytes: &[u8]) -> Result<Image<[u8; 3]>, Error> {
    use zune_core::colorspace::ColorSpace;
    use zune_core::options::DecoderOptions;
    let side = 65_535;
    let options = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::RGB)
        .set_max_width(side)
        .set_max_height(side);
    let mut decoder =
        zune_jpeg::JpegDecoder::new_with_options(std::io::Cursor::new(bytes), options);
    decoder
        .decode_headers()
        .map_err(|e| problem(path, format!("not a readable JPEG: {e}")))?;
    let info = decoder
        .info()
        .ok_or_else(|| problem(path, "not a readable JPEG"))?;
    let (width, height) = (u32::from(info.width), u32::from(info.height));
    if u64::from(width) * u64::from(height) > MAX_PIXELS {
        return Err(problem(
            path,
            format!("{width}×{height} pixels is larger than accepted"),
        ));
    }
    let rgb = decoder
        .decode()
        .map_err(|e| problem(path, format!("cannot decode the JPEG: {e}")))?;
    if rgb.len() != width as usize * height as usize * 3 {
        return Err(problem(path, "the JPEG decoded to an unexpected size"));
    }
    Ok(Image {
        width,
        height,
        pixels: rgb.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    })
}

fn load_colour(path: &Path) -> Result<Image<[u8; 3]>, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return load_jpeg(path, &bytes);
    }
    let (info, buf) = decode_png(path, &bytes, "PNG or JPEG")?;
    if info.bit_depth != png::BitDepth::Eight {
        return Err(problem(
            path,
            format!(
                "a colour image must be 8-bit, this one is {:?}",
                info.bit_depth
            ),
        ));
    }
    let pixels: Vec<[u8; 3]> = match info.color_type {
        png::ColorType::Rgb => buf.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        png::ColorType::Rgba => buf.chunks_exact(4).map(|c| [c[0], c[1], c[2]]).collect(),
        png::ColorType::Grayscale => buf.iter().map(|&g| [g, g, g]).collect(),
        png::ColorType::GrayscaleAlpha => buf.chunks_exact(2).map(|c| [c[0], c[0], c[0]]).collect(),
        other => return Err(problem(path, format!("unsupported colour type {other:?}"))),
    };
    Ok(Image {
        width: info.width,
        height: info.height,
        pixels,
    })
}

/// World points and their colours.
pub type ColouredPoints = (Vec<[f32; 3]>, Vec<[u8; 3]>);

/// One captured frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The 16-bit depth PNG.
    pub depth: PathBuf,
    /// The colour PNG aligned to it.
    pub colour: PathBuf,
    /// World → camera for this frame.
    pub extrinsics: Extrinsics,
}

/// Deprojects one frame into world points and colours.
pub fn deproject_frame(frame: &Frame, intrinsics: &Intrinsics) -> Result<ColouredPoints, Error> {
    let depth = load_depth(&frame.depth)?;
    let colour = load_colour(&frame.colour)?;
    if (depth.width, depth.height) != (colour.width, colour.height) {
        return Err(problem(
            &frame.colour,
            format!(
                "{}×{} pixels, but the depth image {} is {}×{}: align colour to depth first",
                colour.width,
                colour.height,
                frame.depth.display(),
                depth.width,
                depth.height
            ),
        ));
    }
    if (depth.width, depth.height) != (intrinsics.width, intrinsics.height) {
        return Err(problem(
            &frame.depth,
            format!(
                "{}×{} pixels, but the intrinsics are for {}×{}",
                depth.width, depth.height, intrinsics.width, intrinsics.height
            ),
        ));
    }
    let mut positions = Vec::new();
    let mut rgb = Vec::new();
    for v in 0..depth.height {
        for u in 0..depth.width {
            let k = (v * depth.width + u) as usize;
            let raw = depth.pixels[k];
            if raw == 0 {
                continue;
            }
            let d = f64::from(raw) * intrinsics.depth_scale;
            let pc = intrinsics.deproject(f64::from(u), f64::from(v), d);
            let pw = frame.extrinsics.to_world(pc);
            positions.push(pw.map(|x| x as f32));
            rgb.push(colour.pixels[k]);
        }
    }
    Ok((positions, rgb))
}

/// Merges points on a voxel grid of `voxel_m`: each occupied voxel becomes the centroid of its
/// points with their mean colour, in order of first occupation.
pub fn voxel_merge(positions: &[[f32; 3]], rgb: &[[u8; 3]], voxel_m: f64) -> ColouredPoints {
    let mut index: HashMap<[i64; 3], usize> = HashMap::new();
    let mut sums: Vec<([f64; 3], [u64; 3], u64)> = Vec::new();
    for (p, c) in positions.iter().zip(rgb) {
        let key = p.map(|x| (f64::from(x) / voxel_m).floor() as i64);
        let slot = *index.entry(key).or_insert_with(|| {
            sums.push(([0.0; 3], [0; 3], 0));
            sums.len() - 1
        });
        let s = &mut sums[slot];
        for k in 0..3 {
            s.0[k] += f64::from(p[k]);
            s.1[k] += u64::from(c[k]);
        }
        s.2 += 1;
    }
    sums.into_iter()
        .map(|(p, c, n)| {
            (
                p.map(|x| (x / n as f64) as f32),
                c.map(|x| ((x + n / 2) / n) as u8),
            )
        })
        .unzip()
}

/// Imports frames into one coloured world-frame cloud; with several frames (or `voxel_m`),
/// points are merged on a voxel grid (default 1 mm for several frames).
pub fn import(
    frames: &[Frame],
    intrinsics: &Intrinsics,
    voxel_m: Option<f64>,
) -> Result<PointCloud, Error> {
    let first = frames.first().ok_or_else(|| Error::Cloud {
        cloud: "RGB-D import".to_owned(),
        message: "no frame given".to_owned(),
    })?;
    let mut positions = Vec::new();
    let mut rgb = Vec::new();
    for f in frames {
        let (p, c) = deproject_frame(f, intrinsics)?;
        positions.extend(p);
        rgb.extend(c);
    }
    if positions.is_empty() {
        return Err(problem(
            &first.depth,
            "every pixel has zero depth: no point to import",
        ));
    }
    let voxel = voxel_m.or((frames.len() > 1).then_some(0.001));
    if let Some(v) = voxel {
        if !(v.is_finite() && v > 0.0 && v < 1.0) {
            return Err(Error::Cloud {
                cloud: first.depth.display().to_string(),
                message: format!("voxel size {v} m must be in (0, 1)"),
            });
        }
        (positions, rgb) = voxel_merge(&positions, &rgb, v);
    }
    let origin = CloudOrigin {
        path: Some(first.depth.clone()),
        format: format!("RGB-D import ({} frame(s))", frames.len()),
        ..CloudOrigin::default()
    };
    PointCloud::from_rgb(positions, rgb, origin).map_err(|e| Error::Cloud {
        cloud: first.depth.display().to_string(),
        message: e.to_string(),
    })
}

/// Frames from lists of files: one colour image per depth image, and no extrinsics (the
/// paper's for every frame), one for every frame, or one per frame.
pub fn frames(
    depth: &[PathBuf],
    colour: &[PathBuf],
    extrinsics: &[PathBuf],
) -> Result<Vec<Frame>, Error> {
    let usage = |message: String| Error::Cloud {
        cloud: "RGB-D import".to_owned(),
        message,
    };
    if depth.is_empty() {
        return Err(usage("give a depth image".to_owned()));
    }
    if depth.len() != colour.len() {
        return Err(usage(format!(
            "{} depth image(s) but {} colour image(s): give one colour image per depth image",
            depth.len(),
            colour.len()
        )));
    }
    if !(extrinsics.is_empty() || extrinsics.len() == 1 || extrinsics.len() == depth.len()) {
        return Err(usage(format!(
            "{} extrinsics for {} frame(s): give none, one, or one per frame",
            extrinsics.len(),
            depth.len()
        )));
    }
    let ext: Vec<Extrinsics> = extrinsics
        .iter()
        .map(|p| Extrinsics::load(p))
        .collect::<Result<_, _>>()?;
    Ok(depth
        .iter()
        .zip(colour)
        .enumerate()
        .map(|(i, (d, c))| Frame {
            depth: d.clone(),
            colour: c.clone(),
            extrinsics: match ext.len() {
                0 => Extrinsics::default(),
                1 => ext[0],
                _ => ext[i],
            },
        })
        .collect())
}
