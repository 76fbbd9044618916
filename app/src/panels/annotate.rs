//! Manual annotation in the 3D view: a brush (every point within a radius of the pointer while
//! dragging) and a lasso (every point inside the drawn outline, on release) mark points of the
//! dataset's current view as texture, not texture, excluded, or clear their override.
//!
//! Selection is by screen position: it goes through the object (points behind are marked too),
//! as in CloudCompare's segmentation tool; turn the view to reach one side only.

use glam::{Vec2, Vec4Swizzles};
use tactile_core::dataset::Override;

use crate::viewport::OrbitCamera;

/// The tool in use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tool {
    /// The view orbits as usual.
    #[default]
    Off,
    /// Paint with a circle.
    Brush,
    /// Draw an outline.
    Lasso,
}

/// The tool's settings and the drag in progress.
#[derive(Debug, Clone)]
pub struct AnnotateState {
    /// Tool.
    pub tool: Tool,
    /// What the tool marks (`None` clears).
    pub value: Option<Override>,
    /// Brush radius, screen points.
    pub brush_px: f32,
    /// The lasso's outline so far, screen points.
    pub lasso: Vec<egui::Pos2>,
    /// A brush drag is under way (its frames join one undo stroke).
    pub stroking: bool,
}

impl Default for AnnotateState {
    /// Brush of 20 points marking texture.
    fn default() -> Self {
        AnnotateState {
            tool: Tool::Off,
            value: Some(Override::Texture),
            brush_px: 20.0,
            lasso: Vec::new(),
            stroking: false,
        }
    }
}

/// Screen positions (points, in `rect`) of `positions` under `camera`; `None` behind the eye.
fn project_all(
    camera: &OrbitCamera,
    rect: egui::Rect,
    positions: &[[f32; 3]],
) -> Vec<Option<Vec2>> {
    let vp = camera.view_projection(rect.width() / rect.height().max(1.0));
    positions
        .iter()
        .map(|p| {
            let clip = vp * glam::Vec3::from(*p).extend(1.0);
            (clip.w > 0.0).then(|| {
                let ndc = clip.xy() / clip.w;
                Vec2::new(
                    rect.min.x + (ndc.x + 1.0) / 2.0 * rect.width(),
                    rect.min.y + (1.0 - ndc.y) / 2.0 * rect.height(),
                )
            })
        })
        .collect()
}

/// Points within `radius_px` of `at`.
pub fn brush_hits(
    camera: &OrbitCamera,
    rect: egui::Rect,
    positions: &[[f32; 3]],
    at: egui::Pos2,
    radius_px: f32,
) -> Vec<u32> {
    let at = Vec2::new(at.x, at.y);
    project_all(camera, rect, positions)
        .into_iter()
        .enumerate()
        .filter(|(_, p)| p.is_some_and(|p| p.distance_squared(at) <= radius_px * radius_px))
        .map(|(i, _)| i as u32)
        .collect()
}

/// Even–odd test of `p` against the closed polygon `outline`.
fn inside(outline: &[Vec2], p: Vec2) -> bool {
    let mut c = false;
    let n = outline.len();
    for i in 0..n {
        let (a, b) = (outline[i], outline[(i + n - 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            c = !c;
        }
    }
    c
}

/// Points inside the outline.
pub fn lasso_hits(
    camera: &OrbitCamera,
    rect: egui::Rect,
    positions: &[[f32; 3]],
    outline: &[egui::Pos2],
) -> Vec<u32> {
    if outline.len() < 3 {
        return Vec::new();
    }
    let poly: Vec<Vec2> = outline.iter().map(|p| Vec2::new(p.x, p.y)).collect();
    let (lo, hi) = poly.iter().fold(
        (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    project_all(camera, rect, positions)
        .into_iter()
        .enumerate()
        .filter(|(_, p)| {
            p.is_some_and(|p| {
                p.x >= lo.x && p.y >= lo.y && p.x <= hi.x && p.y <= hi.y && inside(&poly, p)
            })
        })
        .map(|(i, _)| i as u32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lasso_selects_what_is_inside_and_brush_what_is_near() {
        let camera = OrbitCamera {
            target: [0.0; 3],
            distance_m: 1.0,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
        };
        let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(400.0, 400.0));
        // Looking down −Z: x to the right, y up.
        let positions = [
            [0.0, 0.0, 0.0],
            [0.2, 0.0, 0.0],
            [-0.2, 0.0, 0.0],
            [0.0, 0.2, 0.0],
        ];
        let centre = egui::pos2(200.0, 200.0);
        assert_eq!(brush_hits(&camera, rect, &positions, centre, 10.0), vec![0]);
        let square = [
            egui::pos2(190.0, 150.0),
            egui::pos2(400.0, 150.0),
            egui::pos2(400.0, 250.0),
            egui::pos2(190.0, 250.0),
        ];
        assert_eq!(lasso_hits(&camera, rect, &positions, &square), vec![0, 1]);
        assert!(lasso_hits(&camera, rect, &positions, &square[..2]).is_empty());
    }
}
