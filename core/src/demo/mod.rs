//! The embedded demo scene: a synthetic RealSense-like capture of a lidded cup on a table.
//!
//! Rays are cast from a depth camera above and in front of the cup (world Y up, table at
//! `y = 0`); each pixel that hits the table, the cup wall or the lid gives one point. Depth gets
//! Gaussian noise and is quantised to 1 mm, as a RealSense does. The lid carries a raised ridge
//! band with alternating dark and light ridges, so the paper's default parameters find texture
//! points there and almost nowhere else.
//!
//! Sizes follow the paper's public dataset, whose coordinates are in nominal units where a cup is
//! about 0.3 × 0.6: that way the paper's radius (0.05) means the same thing on the demo as on
//! the real clouds.

pub mod hand_cup;

use crate::cloud::{CloudOrigin, PointCloud};
use crate::texture::{FeatureParams, Thresholds};

/// The demo scenes `tactile demo --scene` and the app's File ▸ Demo scenes offer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DemoKind {
    /// A lidded cup in the paper's nominal units, a ridge band on its lid (the default).
    LidCup,
    /// A hand-sized lidded cup in metres, a knurled band around its wall.
    HandCup,
}

impl DemoKind {
    /// Every scene, the default first.
    pub const ALL: [DemoKind; 2] = [DemoKind::LidCup, DemoKind::HandCup];

    /// The name `--scene` takes.
    pub fn name(self) -> &'static str {
        match self {
            DemoKind::LidCup => "lid-cup",
            DemoKind::HandCup => "hand-cup",
        }
    }

    /// What the scene is, for menus.
    pub fn title(self) -> &'static str {
        match self {
            DemoKind::LidCup => "Lidded cup, ridges on the lid (paper's units)",
            DemoKind::HandCup => "Hand-sized cup, knurled wall (metres)",
        }
    }

    /// The file name recordings made over the scene give as their cloud.
    pub fn file_name(self) -> &'static str {
        match self {
            DemoKind::LidCup => DEMO_FILE_NAME,
            DemoKind::HandCup => "hand-cup.ply",
        }
    }

    /// The scene as a cloud.
    pub fn cloud(self) -> PointCloud {
        match self {
            DemoKind::LidCup => demo_cloud(),
            DemoKind::HandCup => hand_cup::HandCupScene::default().generate(),
        }
    }

    /// The parameters that find the scene's band: the paper's for the lid cup.
    pub fn preset(self) -> (FeatureParams, Thresholds) {
        match self {
            DemoKind::LidCup => (FeatureParams::default(), Thresholds::default()),
            DemoKind::HandCup => hand_cup::HandCupScene::preset(),
        }
    }
}

impl std::str::FromStr for DemoKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        DemoKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = DemoKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown scene '{s}': use {}", names.join(" or "))
            })
    }
}

/// Geometry and camera of the demo scene. `Default` is the scene the app opens with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoScene {
    /// Cup radius.
    pub cup_radius_m: f64,
    /// Cup wall height (the lid sits on top).
    pub cup_height_m: f64,
    /// Inner radius of the ridge band on the lid.
    pub band_inner_m: f64,
    /// Outer radius of the ridge band.
    pub band_outer_m: f64,
    /// Ridge height above the lid.
    pub ridge_height_m: f64,
    /// Number of ridges around the band.
    pub ridges: u32,
    /// Image width in pixels.
    pub width_px: u32,
    /// Image height in pixels.
    pub height_px: u32,
    /// Depth noise standard deviation.
    pub depth_noise_m: f64,
    /// Depth quantisation step.
    pub depth_step_m: f64,
    /// Random seed.
    pub seed: u64,
}

impl Default for DemoScene {
    fn default() -> Self {
        DemoScene {
            cup_radius_m: 0.13,
            cup_height_m: 0.45,
            band_inner_m: 0.075,
            band_outer_m: 0.115,
            ridge_height_m: 0.008,
            ridges: 28,
            width_px: 320,
            height_px: 240,
            depth_noise_m: 0.0008,
            depth_step_m: 0.001,
            seed: 7,
        }
    }
}

type V3 = [f64; 3];

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: V3) -> V3 {
    mul(a, 1.0 / dot(a, a).sqrt())
}

/// SplitMix64 with Box–Muller normals: deterministic across platforms.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.unit(), self.unit());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// What a camera ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The table top.
    Table,
    /// The cup's side wall.
    Wall,
    /// The lid, outside the ridge band.
    Lid,
    /// The ridge band on the lid.
    Band,
}

impl DemoScene {
    /// Camera position (world).
    pub fn camera_position(&self) -> V3 {
        [0.04, 0.98, 0.78]
    }

    fn ridge(&self, x: f64, z: f64) -> (f64, f64) {
        // Height above the lid and grey value of the lid at (x, z).
        let rho = (x * x + z * z).sqrt();
        if rho < self.band_inner_m || rho > self.band_outer_m {
            return (0.0, 0.52);
        }
        let theta = z.atan2(x);
        let c = (f64::from(self.ridges) * theta).cos();
        let h = self.ridge_height_m * 0.5 * (1.0 + c);
        let grey = if c > 0.0 { 0.78 } else { 0.28 };
        (h, grey)
    }

    /// The surface seen at a world point of the scene (for tests and colouring).
    pub fn surface_at(&self, p: [f32; 3]) -> Surface {
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let rho = (x * x + z * z).sqrt();
        if y < 0.02 && rho > self.cup_radius_m + 0.006 {
            Surface::Table
        } else if y >= self.cup_height_m - 0.003 && rho <= self.cup_radius_m - 0.002 {
            if rho >= self.band_inner_m && rho <= self.band_outer_m {
                Surface::Band
            } else {
                Surface::Lid
            }
        } else {
            Surface::Wall
        }
    }

    /// Casts one ray; returns the distance along it, the surface and its grey value.
    fn cast(&self, o: V3, d: V3) -> Option<(f64, Surface, f64)> {
        let mut best: Option<(f64, Surface, f64)> = None;
        let mut offer = |t: f64, s: Surface, g: f64| {
            if t > 1e-6 && best.is_none_or(|b| t < b.0) {
                best = Some((t, s, g));
            }
        };
        let r = self.cup_radius_m;
        let h = self.cup_height_m;
        // Table: y = 0 within a finite top.
        if d[1] < 0.0 {
            let t = -o[1] / d[1];
            let p = add(o, mul(d, t));
            if p[0].abs() <= 0.42
                && p[2] >= -0.3
                && p[2] <= 0.42
                && p[0] * p[0] + p[2] * p[2] >= r * r
            {
                // Slow wood-like shading with low contrast.
                let g = 0.48 + 0.008 * (p[0] * 9.0).sin() * (p[2] * 7.0).cos();
                offer(t, Surface::Table, g);
            }
        }
        // Wall: x² + z² = r², 0 <= y <= h (outer side).
        let a = d[0] * d[0] + d[2] * d[2];
        let b = 2.0 * (o[0] * d[0] + o[2] * d[2]);
        let c = o[0] * o[0] + o[2] * o[2] - r * r;
        let disc = b * b - 4.0 * a * c;
        if a > 0.0 && disc >= 0.0 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let p = add(o, mul(d, t));
            if p[1] >= 0.0 && p[1] <= h {
                // A gentle vertical gradient, as lighting from above gives.
                let g = 0.46 + 0.05 * p[1] / h;
                offer(t, Surface::Wall, g);
            }
        }
        // Lid: heightfield y = h + ridge(x, z), solved by fixed-point iteration from y = h.
        if d[1] < 0.0 {
            let mut t = (h - o[1]) / d[1];
            for _ in 0..4 {
                let p = add(o, mul(d, t));
                t = (h + self.ridge(p[0], p[2]).0 - o[1]) / d[1];
            }
            let p = add(o, mul(d, t));
            if p[0] * p[0] + p[2] * p[2] <= r * r {
                let (_, g) = self.ridge(p[0], p[2]);
                let rho = (p[0] * p[0] + p[2] * p[2]).sqrt();
                let s = if rho >= self.band_inner_m && rho <= self.band_outer_m {
                    Surface::Band
                } else {
                    Surface::Lid
                };
                offer(t, s, g);
            }
        }
        best
    }

    /// Renders the scene into a cloud (deterministic for a given scene).
    pub fn generate(&self) -> PointCloud {
        Capture {
            camera: self.camera_position(),
            target: [0.0, 0.2, 0.0],
            width_px: self.width_px,
            height_px: self.height_px,
            depth_noise_m: self.depth_noise_m,
            depth_step_m: self.depth_step_m,
            seed: self.seed,
        }
        .render(|o, d| self.cast(o, d).map(|(t, _, g)| (t, g)), "demo scene")
    }
}

/// A RealSense-like depth camera over a synthetic scene: a 58° horizontal field of view, one ray
/// per pixel, depth along the optical axis with Gaussian noise, quantised, and grey with a little
/// noise of its own.
struct Capture {
    camera: V3,
    target: V3,
    width_px: u32,
    height_px: u32,
    depth_noise_m: f64,
    depth_step_m: f64,
    seed: u64,
}

impl Capture {
    /// The cloud seen through the camera; `cast` gives the distance along a ray from a point in
    /// a direction, and the grey value it meets, or `None` for a miss.
    fn render(&self, cast: impl Fn(V3, V3) -> Option<(f64, f64)>, format: &str) -> PointCloud {
        let (mut positions, mut rgb) = (Vec::new(), Vec::new());
        self.capture_into(cast, &mut positions, &mut rgb);
        generated(positions, rgb, format)
    }

    /// Appends the points the camera sees and their colours (see [`Capture::render`]).
    fn capture_into(
        &self,
        cast: impl Fn(V3, V3) -> Option<(f64, f64)>,
        positions: &mut Vec<[f32; 3]>,
        rgb: &mut Vec<[u8; 3]>,
    ) {
        let cam = self.camera;
        let forward = norm(sub(self.target, cam));
        let right = norm(cross(forward, [0.0, 1.0, 0.0]));
        let down = cross(forward, right);
        let (w, h) = (f64::from(self.width_px), f64::from(self.height_px));
        let fx = 0.5 * w / (0.5 * 58f64.to_radians()).tan();
        let (cx, cy) = (0.5 * w, 0.5 * h);
        let mut rng = Rng(self.seed);
        for v in 0..self.height_px {
            for u in 0..self.width_px {
                let dx = (f64::from(u) + 0.5 - cx) / fx;
                let dy = (f64::from(v) + 0.5 - cy) / fx;
                let d = norm(add(forward, add(mul(right, dx), mul(down, dy))));
                let Some((t, grey)) = cast(cam, d) else {
                    continue;
                };
                // Depth along the optical axis, with sensor noise and quantisation.
                let cos = dot(d, forward);
                let z = t * cos + self.depth_noise_m * rng.normal();
                let zq = (z / self.depth_step_m).round() * self.depth_step_m;
                let p = add(cam, mul(d, zq / cos));
                let g = (grey + 0.004 * rng.normal()).clamp(0.0, 1.0);
                let g8 = (g * 255.0).round() as u8;
                positions.push([p[0] as f32, p[1] as f32, p[2] as f32]);
                rgb.push([g8, g8, g8]);
            }
        }
    }
}

/// A generated cloud of one colour per position, its origin named `format`. Every generated
/// value is finite and in range, so the invariants hold; it degrades to an empty cloud rather
/// than panic should that ever change.
fn generated(positions: Vec<[f32; 3]>, rgb: Vec<[u8; 3]>, format: &str) -> PointCloud {
    let origin = CloudOrigin {
        format: format.into(),
        ..CloudOrigin::default()
    };
    PointCloud::from_rgb(positions, rgb, origin)
        .unwrap_or_else(|_| PointCloud::empty(CloudOrigin::default()))
}

/// The file name recordings made over the demo scene give as their cloud (`tactile demo --out
/// demo.ply`): the app treats the embedded scene as this file.
pub const DEMO_FILE_NAME: &str = "demo.ply";

/// The default demo scene as a cloud.
pub fn demo_cloud() -> PointCloud {
    DemoScene::default().generate()
}

/// A wavy sheet of `side × side` points `spacing_m` apart in X and Z, with a grey stripe
/// pattern: a synthetic cloud of any size for benchmarks and scale tests (1000 × 1000 at 1 mm
/// is the million-point cloud of the benchmarks).
pub fn wavy_sheet(side: usize, spacing_m: f32) -> PointCloud {
    let mut positions = Vec::with_capacity(side * side);
    let mut rgb = Vec::with_capacity(side * side);
    for i in 0..side {
        for j in 0..side {
            let (x, z) = (i as f32 * spacing_m, j as f32 * spacing_m);
            positions.push([x, 0.01 * (x * 40.0).sin() * (z * 30.0).cos(), z]);
            let g = (128.0 + 100.0 * (x * 300.0).sin()) as u8;
            rgb.push([g, g, g]);
        }
    }
    generated(positions, rgb, "wavy sheet")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Control, FeatureParams, Thresholds, classify, compute_features};

    #[test]
    fn deterministic_and_realsense_like() {
        let a = demo_cloud();
        let b = demo_cloud();
        assert_eq!(a.positions(), b.positions());
        assert!(a.len() > 20_000, "{}", a.len());
        // Depth is quantised: points lie on 1 mm depth steps from the camera (up to f32 rounding).
        let scene = DemoScene::default();
        let cam = scene.camera_position();
        let forward = norm(sub([0.0, 0.2, 0.0], cam));
        for p in a.positions().iter().step_by(97) {
            let d = dot(
                sub([f64::from(p[0]), f64::from(p[1]), f64::from(p[2])], cam),
                forward,
            );
            assert!(
                (d * 1000.0 - (d * 1000.0).round()).abs() < 1e-3,
                "depth {d}"
            );
        }
        assert_eq!(a.grey_source(), crate::cloud::GreySource::Grey);
    }

    #[test]
    fn texture_points_form_the_ridge_band() {
        let scene = DemoScene::default();
        let cloud = scene.generate();
        let f = compute_features(&cloud, &FeatureParams::default(), Control::default()).unwrap();
        let labels = classify(&f, &Thresholds::default()).unwrap();
        assert!(labels.texture_count > 1000, "{}", labels.texture_count);
        let (mut band, mut band_tex, mut near) = (0, 0, 0);
        for (p, &t) in cloud.positions().iter().zip(&labels.texture) {
            let s = scene.surface_at(*p);
            if s == Surface::Band {
                band += 1;
                band_tex += usize::from(t);
            }
            if t {
                assert_ne!(s, Surface::Table, "texture on the table at {p:?}");
                // Distance from the ridge band (an annulus on the lid).
                let rho = f64::from(p[0]).hypot(f64::from(p[2]));
                let dr = (scene.band_inner_m - rho)
                    .max(rho - scene.band_outer_m)
                    .max(0.0);
                let dy = f64::from(p[1]) - scene.cup_height_m;
                near += usize::from(dr.hypot(dy) <= 0.05);
            }
        }
        assert!(band > 500);
        assert!(
            band_tex as f64 >= 0.95 * band as f64,
            "{band_tex} of {band} band points are texture"
        );
        assert!(
            near as f64 >= 0.99 * labels.texture_count as f64,
            "{near} of {} within the band's reach",
            labels.texture_count
        );
    }
}
