//! RGB-D import against synthetic images rendered from known geometry: every deprojected
//! point lies on the plane or sphere it was rendered from, within 1 mm.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use tactile_core::io::rgbd::{self, Extrinsics, Frame, Intrinsics};

const W: u32 = 160;
const H: u32 = 120;
/// 0.1 mm per depth unit: quantisation far below the 1 mm tolerance.
const SCALE: f64 = 0.0001;

fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) {
    let mut bytes = Vec::new();
    {
        let mut e = png::Encoder::new(&mut bytes, width, height);
        e.set_color(colour);
        e.set_depth(depth);
        let mut w = e.write_header().unwrap();
        w.write_image_data(data).unwrap();
    }
    std::fs::write(path, bytes).unwrap();
}

fn intrinsics_json(dir: &Path) -> PathBuf {
    let p = dir.join("intrinsics.json");
    std::fs::write(
        &p,
        format!(
            r#"{{"width": {W}, "height": {H}, "ppx": 81.5, "ppy": 58.25, "fx": 140.0, "fy": 141.0,
               "model": "Brown Conrady", "coeffs": [0, 0, 0, 0, 0], "depth_scale": {SCALE}}}"#
        ),
    )
    .unwrap();
    p
}

/// Renders a depth image of `depth_at(ray)` (camera-frame distance along z, or None) and a
/// colour image; returns the frame.
fn render(
    dir: &Path,
    name: &str,
    k: &Intrinsics,
    extrinsics: Extrinsics,
    depth_at: impl Fn([f64; 3]) -> Option<f64>,
) -> Frame {
    let mut depth = Vec::new();
    let mut colour = Vec::new();
    for v in 0..H {
        for u in 0..W {
            // The pixel's ray in the camera frame, at z = 1.
            let ray = [
                (f64::from(u) - k.ppx) / k.fx,
                (f64::from(v) - k.ppy) / k.fy,
                1.0,
            ];
            let raw = depth_at(ray).map_or(0u16, |z| (z / SCALE).round() as u16);
            depth.extend(raw.to_be_bytes());
            colour.extend([(u * 255 / W) as u8, (v * 255 / H) as u8, 128]);
        }
    }
    let d = dir.join(format!("{name}_depth.png"));
    let c = dir.join(format!("{name}_color.png"));
    write_png(
        &d,
        W,
        H,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &depth,
    );
    write_png(&c, W, H, png::ColorType::Rgb, png::BitDepth::Eight, &colour);
    Frame {
        depth: d,
        colour: c,
        extrinsics,
    }
}

fn rotation_y(angle: f64) -> [[f64; 3]; 3] {
    let (s, c) = angle.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// Camera-frame z where the ray hits a sphere (centre and radius in the camera frame).
fn sphere_hit(ray: [f64; 3], centre: [f64; 3], radius: f64) -> Option<f64> {
    let a: f64 = ray.iter().map(|x| x * x).sum();
    let b: f64 = -2.0 * (0..3).map(|k| ray[k] * centre[k]).sum::<f64>();
    let c: f64 = centre.iter().map(|x| x * x).sum::<f64>() - radius * radius;
    let disc = b * b - 4.0 * a * c;
    (disc >= 0.0).then(|| (-b - disc.sqrt()) / (2.0 * a))
}

fn camera_point(e: &Extrinsics, world: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|j| e.r[i][j] * world[j]).sum::<f64>() + e.t[i])
}

#[test]
fn a_plane_deprojects_onto_itself_with_the_papers_extrinsics() {
    let dir = tempfile::tempdir().unwrap();
    let k = Intrinsics::load(&intrinsics_json(dir.path())).unwrap();
    // A plane facing the camera at 0.6 m, with a hole of zero depth in the middle.
    let frame = render(dir.path(), "plane", &k, Extrinsics::default(), |ray| {
        let z = 0.6;
        let (x, y) = (ray[0] * z, ray[1] * z);
        (x.abs() > 0.02 || y.abs() > 0.02).then_some(z)
    });
    let cloud = rgbd::import(std::slice::from_ref(&frame), &k, None).unwrap();
    let hole = (0..H)
        .flat_map(|v| (0..W).map(move |u| (u, v)))
        .filter(|&(u, v)| {
            let (x, y) = (
                (f64::from(u) - k.ppx) / k.fx * 0.6,
                (f64::from(v) - k.ppy) / k.fy * 0.6,
            );
            x.abs() <= 0.02 && y.abs() <= 0.02
        })
        .count();
    assert_eq!(
        cloud.len(),
        (W * H) as usize - hole,
        "zero depth is dropped"
    );
    // R = diag(1, −1, −1): the camera's +z is the world's −z, its +y the world's −y.
    for p in cloud.positions() {
        assert!((f64::from(p[2]) + 0.6).abs() < 1e-3, "{p:?}");
    }
    let top_left = cloud.positions()[0];
    assert!(top_left[0] < 0.0 && top_left[1] > 0.0, "{top_left:?}");
    assert!(cloud.rgb().is_some());
}

#[test]
fn spheres_seen_from_two_poses_merge_on_the_sphere() {
    let dir = tempfile::tempdir().unwrap();
    let k = Intrinsics::load(&intrinsics_json(dir.path())).unwrap();
    let (centre_w, radius) = ([0.01, 0.02, 0.0], 0.08);
    let mut frames = Vec::new();
    for (i, angle) in [0.0f64, 0.5].into_iter().enumerate() {
        // The camera 0.5 m from the sphere's centre, turned about the world's vertical.
        let r = rotation_y(angle);
        let base = Extrinsics::default();
        let rr: [[f64; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|b| (0..3).map(|c| base.r[a][c] * r[c][b]).sum())
        });
        let mut e = Extrinsics { r: rr, t: [0.0; 3] };
        let c = camera_point(&e, centre_w);
        e.t = [-c[0], -c[1], 0.5 - c[2]];
        e.check().unwrap();
        let centre_c = camera_point(&e, centre_w);
        frames.push(render(dir.path(), &format!("s{i}"), &k, e, |ray| {
            sphere_hit(ray, centre_c, radius)
        }));
    }
    let single = rgbd::import(&frames[..1], &k, None).unwrap();
    let merged = rgbd::import(&frames, &k, Some(0.002)).unwrap();
    for cloud in [&single, &merged] {
        assert!(cloud.len() > 500, "{} points", cloud.len());
        for p in cloud.positions() {
            let d = (0..3)
                .map(|a| (f64::from(p[a]) - centre_w[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!((d - radius).abs() < 1e-3, "{p:?} is {d} m from the centre");
        }
    }
    let second = rgbd::import(&frames[1..], &k, None).unwrap();
    assert!(
        merged.len() < single.len() + second.len(),
        "the overlap is de-duplicated: {} vs {} + {}",
        merged.len(),
        single.len(),
        second.len()
    );
}

#[test]
fn bad_inputs_name_the_file_and_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = Intrinsics::load(&intrinsics_json(d)).unwrap();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let e = Intrinsics::load(&write(
        "i1.json",
        r#"{"width": 10, "height": 10, "ppx": 5, "ppy": 5, "fx": 0, "fy": 1}"#,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("i1.json") && e.contains("focal"), "{e}");
    let e = Intrinsics::load(&write(
        "i2.json",
        r#"{"width": 10, "height": 10, "ppx": 5, "fx": 1, "fy": 1}"#,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("'ppy' is missing"), "{e}");
    let e = Extrinsics::load(&write(
        "e1.json",
        r#"{"R": [[1,0,0],[0,1,0],[0,0,-1]], "T": [0,0,0]}"#,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("e1.json") && e.contains("reflection"), "{e}");
    let e = Extrinsics::load(&write(
        "e2.json",
        r#"{"R": [[1,0,0],[0,1,0],[0,0,1]], "T": [0,0,600]}"#,
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("millimetres"), "{e}");
    // The SDK's column-major form is read.
    let sdk = Extrinsics::load(&write(
        "e3.json",
        r#"{"rotation": [0,1,0, -1,0,0, 0,0,1], "translation": [0.1,0,0]}"#,
    ))
    .unwrap();
    assert_eq!(sdk.r[0], [0.0, -1.0, 0.0]);
    // An 8-bit image as depth, and a size mismatch.
    let frame = render(d, "ok", &k, Extrinsics::default(), |_| Some(0.5));
    let bad = Frame {
        depth: frame.colour.clone(),
        ..frame.clone()
    };
    let e = rgbd::import(&[bad], &k, None).unwrap_err().to_string();
    assert!(e.contains("ok_color.png") && e.contains("16-bit"), "{e}");
    let small = d.join("small.png");
    write_png(
        &small,
        4,
        4,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &[0; 48],
    );
    let bad = Frame {
        colour: small,
        ..frame.clone()
    };
    let e = rgbd::import(&[bad], &k, None).unwrap_err().to_string();
    assert!(e.contains("small.png") && e.contains("align"), "{e}");
    let empty = render(d, "empty", &k, Extrinsics::default(), |_| None);
    let e = rgbd::import(&[empty], &k, None).unwrap_err().to_string();
    assert!(e.contains("zero depth"), "{e}");
    std::fs::write(
        d.join("trunc.png"),
        &std::fs::read(&frame.depth).unwrap()[..100],
    )
    .unwrap();
    let bad = Frame {
        depth: d.join("trunc.png"),
        ..frame
    };
    let e = rgbd::import(&[bad], &k, None).unwrap_err().to_string();
    assert!(e.contains("trunc.png"), "{e}");
}

/// Every intrinsics layout of another lab's export gives the same camera as the flat
/// RealSense layout; one in none of them is refused naming the key and the layouts.
#[test]
fn intrinsics_in_every_layout_read_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let flat = Intrinsics::load(&intrinsics_json(d)).unwrap();
    let write = |name: &str, text: String| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let pinhole = |k: &Intrinsics| (k.width, k.height, k.ppx, k.ppy, k.fx, k.fy);
    let stream = format!(
        r#"{{"width": {W}, "height": {H}, "ppx": 81.5, "ppy": 58.25, "fx": 140.0, "fy": 141.0}}"#
    );
    let layouts = [
        // The principal point under cx/cy.
        format!(
            r#"{{"width": {W}, "height": {H}, "cx": 81.5, "cy": 58.25, "fx": 140.0, "fy": 141.0, "depth_scale": {SCALE}}}"#
        ),
        // Per stream, the scale beside the streams or with the depth stream.
        format!(r#"{{"color": {{"intrinsics": {stream}}}, "depth_scale": {SCALE}}}"#),
        format!(
            r#"{{"color": {{"intrinsics": {stream}}}, "depth": {{"intrinsics": {stream}, "depth_scale": {SCALE}}}}}"#
        ),
        format!(r#"{{"depth": {{"intrinsics": {stream}, "depth_scale": {SCALE}}}}}"#),
        // Open3D's PinholeCameraIntrinsic: the matrix column by column.
        format!(
            r#"{{"width": {W}, "height": {H}, "intrinsic_matrix": [140.0, 0, 0, 0, 141.0, 0, 81.5, 58.25, 1], "depth_scale": {SCALE}}}"#
        ),
    ];
    for (n, text) in layouts.into_iter().enumerate() {
        let k = Intrinsics::load(&write(&format!("layout{n}.json"), text)).unwrap();
        assert_eq!(pinhole(&k), pinhole(&flat), "layout {n}");
        assert_eq!(k.depth_scale, SCALE, "layout {n}");
    }
    let e = Intrinsics::load(&write(
        "bad.json",
        format!(r#"{{"width": {W}, "height": {H}, "focal": 140.0}}"#),
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("bad.json")
            && e.contains("'ppx' is missing")
            && e.contains("PinholeCameraIntrinsic"),
        "{e}"
    );
    let e = Intrinsics::load(&write(
        "row_major.json",
        format!(
            r#"{{"width": {W}, "height": {H}, "intrinsic_matrix": [140.0, 0, 81.5, 0, 141.0, 58.25, 0, 0, 1]}}"#
        ),
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("column-major"), "{e}");
}

/// A JPEG colour image gives the same points as the PNG, and nearly the same colours.
#[test]
fn jpeg_colour_images_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let k = Intrinsics::load(&intrinsics_json(d)).unwrap();
    let frame = render(d, "plane", &k, Extrinsics::default(), |_| Some(0.5));
    let png_colours = image::open(&frame.colour).unwrap().to_rgb8();
    let jpeg = d.join("plane_color.jpg");
    let mut out = std::fs::File::create(&jpeg).unwrap();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95)
        .encode_image(&png_colours)
        .unwrap();
    let from_png = rgbd::import(std::slice::from_ref(&frame), &k, None).unwrap();
    let from_jpeg = rgbd::import(
        &[Frame {
            colour: jpeg,
            ..frame.clone()
        }],
        &k,
        None,
    )
    .unwrap();
    assert_eq!(from_jpeg.positions(), from_png.positions());
    let worst = from_jpeg
        .rgb()
        .unwrap()
        .iter()
        .zip(from_png.rgb().unwrap())
        .flat_map(|(a, b)| (0..3).map(move |c| a[c].abs_diff(b[c])))
        .max()
        .unwrap();
    assert!(worst <= 16, "JPEG colours differ by up to {worst}");
    // Not an image at all: the formats accepted are named.
    let junk = d.join("junk.png");
    std::fs::write(&junk, b"not an image").unwrap();
    let e = rgbd::import(
        &[Frame {
            colour: junk,
            ..frame
        }],
        &k,
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("junk.png") && e.contains("PNG or JPEG"), "{e}");
}
