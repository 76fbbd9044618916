//! The hand-sized demo scene: a lidded cup 8 cm across and 10 cm tall, in metres, on a table,
//! with a knurled band around its wall at grip height — the size of object the RH8D grasps.
//!
//! Captured as the paper's clouds are, by a camera carried round the object: three RealSense D435
//! frames from half a metre, 120° apart, each of rays from a 640 × 480 camera with a 58° field of
//! view, depth with Gaussian noise and quantised to 1 mm, merged in the world frame. Every side
//! of the cup is seen, so a hand wrapping round it touches points all the way round. The band is a diamond knurl
//! (two crossed helical grooves, 0.5 mm deep) whose grooves are dark and crests light, so its grey
//! variance stands out against the plain wall, lid and table. Its preset
//! ([`HandCupScene::preset`]) finds it: a 4 mm radius and, since the band faces sideways, a
//! normal threshold of 0 (texture by grey variance alone).

use super::{Capture, V3, add, generated, mul};
use crate::cloud::PointCloud;
use crate::texture::{FeatureParams, Thresholds};

/// Geometry and camera of the hand-sized cup scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandCupScene {
    /// Cup radius.
    pub cup_radius_m: f64,
    /// Height of the wall; the lid sits on top.
    pub wall_height_m: f64,
    /// Radius of the lid (a cap slightly wider than the cup).
    pub lid_radius_m: f64,
    /// Height of the lid's side.
    pub lid_height_m: f64,
    /// Bottom and top of the knurled band on the wall.
    pub band_m: (f64, f64),
    /// Grooves around the cup, each way.
    pub knurl_grooves: u32,
    /// Depth of the grooves.
    pub knurl_depth_m: f64,
    /// Camera positions, evenly spaced round the cup.
    pub views: u32,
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

impl Default for HandCupScene {
    fn default() -> Self {
        HandCupScene {
            cup_radius_m: 0.04,
            wall_height_m: 0.088,
            lid_radius_m: 0.042,
            lid_height_m: 0.012,
            band_m: (0.03, 0.08),
            knurl_grooves: 90,
            knurl_depth_m: 0.0005,
            views: 3,
            width_px: 640,
            height_px: 480,
            depth_noise_m: 0.0006,
            depth_step_m: 0.001,
            seed: 11,
        }
    }
}

/// What a ray of the hand-cup scene hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CupSurface {
    /// The table top.
    Table,
    /// The plain wall.
    Wall,
    /// The knurled band on the wall.
    Band,
    /// The lid, top or side.
    Lid,
}

/// Half the side of the square table top.
const TABLE_HALF_M: f64 = 0.15;

impl HandCupScene {
    /// Camera position (world) of view `k`: the first in front of the cup and above it, about
    /// 0.5 m away, the others turned round the cup's axis.
    pub fn camera_position(&self, k: u32) -> V3 {
        let [x, y, z] = [0.06, 0.32, 0.40];
        let turn = std::f64::consts::TAU * f64::from(k) / f64::from(self.views.max(1));
        let (sin, cos) = turn.sin_cos();
        [x * cos + z * sin, y, z * cos - x * sin]
    }

    /// The point the camera looks at.
    fn target(&self) -> V3 {
        [0.0, 0.05, 0.0]
    }

    /// The preset that finds the band: radius 4 mm, normal threshold 0, variance threshold
    /// 0.003 (grey²), leaf size 32.
    pub fn preset() -> (FeatureParams, Thresholds) {
        (
            FeatureParams {
                radius_m: 0.004,
                ..FeatureParams::default()
            },
            Thresholds {
                normal: 0.0,
                variance: 0.003,
            },
        )
    }

    /// Knurl phase at height `y` and angle `theta`: the product of the two crossed grooves,
    /// 1 on a crest, −1 in a groove.
    fn knurl(&self, y: f64, theta: f64) -> f64 {
        let n = f64::from(self.knurl_grooves);
        let pitch_m = std::f64::consts::TAU * self.cup_radius_m / n;
        let along = std::f64::consts::TAU * y / pitch_m;
        ((n * theta + along).cos() + (n * theta - along).cos()) * 0.5
    }

    fn in_band(&self, y: f64) -> bool {
        (self.band_m.0..=self.band_m.1).contains(&y)
    }

    /// The wall's radius at height `y` and angle `theta` (the knurl cuts into the band).
    fn wall_radius(&self, y: f64, theta: f64) -> f64 {
        if self.in_band(y) {
            self.cup_radius_m - self.knurl_depth_m * 0.5 * (1.0 - self.knurl(y, theta))
        } else {
            self.cup_radius_m
        }
    }

    /// The surface at a world point of the scene (for tests).
    pub fn surface_at(&self, p: [f32; 3]) -> CupSurface {
        let (x, y, z) = (f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let rho = x.hypot(z);
        if y < 0.002 && rho > self.cup_radius_m + 0.002 {
            CupSurface::Table
        } else if y >= self.wall_height_m - 0.001 {
            CupSurface::Lid
        } else if self.in_band(y) {
            CupSurface::Band
        } else {
            CupSurface::Wall
        }
    }

    /// Casts one ray: distance, surface and grey value of the nearest hit.
    fn cast(&self, o: V3, d: V3) -> Option<(f64, CupSurface, f64)> {
        let mut best: Option<(f64, CupSurface, f64)> = None;
        let mut offer = |t: f64, s: CupSurface, g: f64| {
            if t > 1e-6 && best.is_none_or(|b| t < b.0) {
                best = Some((t, s, g));
            }
        };
        // A vertical cylinder x² + z² = r² between heights, outer side: the nearer root.
        let cylinder = |r: f64| -> Option<f64> {
            let a = d[0] * d[0] + d[2] * d[2];
            let b = 2.0 * (o[0] * d[0] + o[2] * d[2]);
            let c = o[0] * o[0] + o[2] * o[2] - r * r;
            let disc = b * b - 4.0 * a * c;
            (a > 0.0 && disc >= 0.0).then(|| (-b - disc.sqrt()) / (2.0 * a))
        };
        let top = self.wall_height_m + self.lid_height_m;
        if d[1] < 0.0 {
            // The table, outside the cup's footprint.
            let t = -o[1] / d[1];
            let p = add(o, mul(d, t));
            if p[0].abs() <= TABLE_HALF_M
                && p[2].abs() <= TABLE_HALF_M
                && p[0].hypot(p[2]) >= self.cup_radius_m
            {
                let g = 0.55 + 0.01 * (p[0] * 23.0).sin() * (p[2] * 17.0).cos();
                offer(t, CupSurface::Table, g);
            }
            // The lid's top.
            let t = (top - o[1]) / d[1];
            let p = add(o, mul(d, t));
            if p[0].hypot(p[2]) <= self.lid_radius_m {
                offer(t, CupSurface::Lid, 0.60);
            }
        }
        // The lid's side.
        if let Some(t) = cylinder(self.lid_radius_m) {
            let p = add(o, mul(d, t));
            if (self.wall_height_m..=top).contains(&p[1]) {
                offer(t, CupSurface::Lid, 0.61);
            }
        }
        // The wall, the knurl found by fixed-point iteration on the radius from the cylinder.
        if let Some(mut t) = cylinder(self.cup_radius_m) {
            for _ in 0..5 {
                let p = add(o, mul(d, t));
                let r = self.wall_radius(p[1], p[2].atan2(p[0]));
                match cylinder(r) {
                    Some(next) => t = next,
                    None => break,
                }
            }
            let p = add(o, mul(d, t));
            if (0.0..self.wall_height_m).contains(&p[1]) {
                if self.in_band(p[1]) {
                    let k = self.knurl(p[1], p[2].atan2(p[0]));
                    offer(t, CupSurface::Band, 0.45 + 0.30 * k);
                } else {
                    offer(t, CupSurface::Wall, 0.62 + 0.03 * p[1] / self.wall_height_m);
                }
            }
        }
        best
    }

    /// Renders the scene into a cloud, every view's points in turn (deterministic for a given
    /// scene).
    pub fn generate(&self) -> PointCloud {
        let (mut positions, mut rgb) = (Vec::new(), Vec::new());
        for k in 0..self.views.max(1) {
            Capture {
                camera: self.camera_position(k),
                target: self.target(),
                width_px: self.width_px,
                height_px: self.height_px,
                depth_noise_m: self.depth_noise_m,
                depth_step_m: self.depth_step_m,
                seed: self.seed.wrapping_add(u64::from(k)),
            }
            .capture_into(
                |o, d| self.cast(o, d).map(|(t, _, g)| (t, g)),
                &mut positions,
                &mut rgb,
            );
        }
        generated(positions, rgb, "hand-sized cup scene")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Control, classify, compute_features};

    #[test]
    fn the_preset_finds_the_knurled_band_and_little_else() {
        let scene = HandCupScene::default();
        let cloud = scene.generate();
        assert_eq!(
            cloud.positions(),
            scene.generate().positions(),
            "deterministic"
        );
        let (params, thresholds) = HandCupScene::preset();
        let f = compute_features(&cloud, &params, Control::default()).unwrap();
        let labels = classify(&f, &thresholds).unwrap();
        let (mut band, mut band_tex, mut near) = (0, 0, 0);
        for (p, &t) in cloud.positions().iter().zip(&labels.texture) {
            let s = scene.surface_at(*p);
            if s == CupSurface::Band {
                band += 1;
                band_tex += usize::from(t);
            }
            if t {
                // Within the radius of the band's height range.
                let y = f64::from(p[1]);
                let dy = (scene.band_m.0 - y).max(y - scene.band_m.1).max(0.0);
                near += usize::from(dy <= params.radius_m);
            }
        }
        assert!(band > 1500, "{band} band points");
        assert!(
            band_tex as f64 >= 0.95 * band as f64,
            "{band_tex} of {band} band points are texture"
        );
        assert!(
            near as f64 >= 0.99 * labels.texture_count as f64,
            "{near} of {} texture points at the band",
            labels.texture_count
        );
    }
}
