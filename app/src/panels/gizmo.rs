//! The wrist gizmo: three arrows that move the manual wrist pose along the cloud's axes and
//! three rings that turn it about them, drawn over the 3D view.
//!
//! All of it is screen-space geometry on the camera's projection: a drag along an arrow moves
//! the wrist by the drag's component along the arrow's projection; a drag around a ring turns
//! the wrist by the angle the pointer sweeps around the wrist's projection.

use glam::{Vec2, Vec3};
use tactile_core::hand::Pose;
use tactile_core::hand::recording::WristPose;

use crate::hand_view::HandState;
use crate::theme;
use crate::viewport::OrbitCamera;

/// Arrow length on screen, points.
const ARROW_PX: f32 = 80.0;
/// Ring radius as a fraction of the arrow length.
const RING_FRACTION: f32 = 0.7;
/// How close the pointer must be to a handle to take it, points.
const GRAB_PX: f32 = 7.0;
const RING_SEGMENTS: usize = 48;

/// A part of the gizmo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handle {
    /// Translate along cloud axis 0, 1 or 2.
    Move(usize),
    /// Rotate about cloud axis 0, 1 or 2, through the wrist.
    Turn(usize),
}

/// A drag in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    /// The handle taken.
    pub handle: Handle,
    /// Pointer position last frame, screen points.
    pub last: egui::Pos2,
}

/// The gizmo's geometry this frame, in screen points.
struct Layout {
    /// The wrist, cloud frame.
    wrist: Vec3,
    /// Screen → clip inverse, and the view's rectangle, for pointer rays.
    clip_to_world: glam::Mat4,
    rect: egui::Rect,
    origin: Vec2,
    /// Arrow tips.
    tips: [Vec2; 3],
    /// Ring polylines.
    rings: [Vec<Vec2>; 3],
    /// Arrow length in metres.
    length_m: f32,
    /// Per axis: true when it points towards the viewer.
    towards_viewer: [bool; 3],
}

fn layout(camera: &OrbitCamera, rect: egui::Rect, wrist: Vec3) -> Option<Layout> {
    let size = Vec2::new(rect.width(), rect.height());
    let at = |p: Vec3| {
        camera
            .project(p, size)
            .map(|v| v + Vec2::new(rect.min.x, rect.min.y))
    };
    let origin = at(wrist)?;
    // Metres per screen point at the wrist's depth, from a small step along the camera's right.
    let right = camera.view().row(0).truncate();
    let step_m = (wrist - camera.eye()).length().max(1e-6) * 0.01;
    let px = (at(wrist + right * step_m)? - origin).length();
    if px < 1e-6 {
        return None;
    }
    let length_m = ARROW_PX * step_m / px;
    let back = (camera.eye() - wrist).normalize_or_zero();
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut tips = [origin; 3];
    for k in 0..3 {
        tips[k] = at(wrist + axes[k] * length_m)?;
    }
    let rings = std::array::from_fn(|k| {
        let (u, v) = (axes[(k + 1) % 3], axes[(k + 2) % 3]);
        (0..=RING_SEGMENTS)
            .filter_map(|i| {
                let a = i as f32 / RING_SEGMENTS as f32 * std::f32::consts::TAU;
                at(wrist + (u * a.cos() + v * a.sin()) * length_m * RING_FRACTION)
            })
            .collect()
    });
    Some(Layout {
        wrist,
        clip_to_world: camera
            .view_projection(rect.width() / rect.height().max(1.0))
            .inverse(),
        rect,
        origin,
        tips,
        rings,
        length_m,
        towards_viewer: std::array::from_fn(|k| axes[k].dot(back) > 0.0),
    })
}

impl Layout {
    /// The ray under screen point `p`: origin and unit direction, cloud frame.
    fn ray(&self, p: Vec2) -> (Vec3, Vec3) {
        let x = (p.x - self.rect.min.x) / self.rect.width() * 2.0 - 1.0;
        let y = 1.0 - (p.y - self.rect.min.y) / self.rect.height() * 2.0;
        let near = self.clip_to_world.project_point3(Vec3::new(x, y, 0.0));
        let far = self.clip_to_world.project_point3(Vec3::new(x, y, 1.0));
        (near, (far - near).normalize_or_zero())
    }

    /// Where the ray under `p` passes closest to the axis line through the wrist, as a
    /// distance along the axis; `None` when the ray runs nearly along it.
    fn along_axis(&self, k: usize, p: Vec2) -> Option<f32> {
        let (o, d) = self.ray(p);
        let a = [Vec3::X, Vec3::Y, Vec3::Z][k];
        let w = self.wrist - o;
        let b = a.dot(d);
        let denom = 1.0 - b * b;
        if denom < 1e-3 {
            return None;
        }
        // Closest points of the lines wrist + s·a and o + t·d.
        Some((b * w.dot(d) - w.dot(a)) / denom)
    }

    /// Angle about axis `k` of the point where the ray under `p` meets the ring's plane;
    /// `None` when the plane is seen nearly edge-on.
    fn ring_angle(&self, k: usize, p: Vec2) -> Option<f32> {
        let axes = [Vec3::X, Vec3::Y, Vec3::Z];
        let (n, u, v) = (axes[k], axes[(k + 1) % 3], axes[(k + 2) % 3]);
        let (o, d) = self.ray(p);
        let facing = d.dot(n);
        if facing.abs() < 0.05 {
            return None;
        }
        let t = (self.wrist - o).dot(n) / facing;
        let q = o + d * t - self.wrist;
        Some(q.dot(v).atan2(q.dot(u)))
    }
}

fn wrap_angle(a: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let a = a.rem_euclid(tau);
    if a > std::f32::consts::PI { a - tau } else { a }
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
    (a + ab * t - p).length()
}

fn hit(layout: &Layout, p: Vec2) -> Option<Handle> {
    let mut best: Option<(f32, Handle)> = None;
    let mut consider = |d: f32, h: Handle| {
        if d < GRAB_PX && best.is_none_or(|(b, _)| d < b) {
            best = Some((d, h));
        }
    };
    for k in 0..3 {
        // Arrows that point at the viewer are too short to drag meaningfully.
        if (layout.tips[k] - layout.origin).length() > 8.0 {
            consider(
                segment_distance(p, layout.origin, layout.tips[k]),
                Handle::Move(k),
            );
        }
    }
    for k in 0..3 {
        let d = layout.rings[k]
            .windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f32::INFINITY, f32::min);
        // Arrows win over rings where they cross.
        consider(d + 0.5, Handle::Turn(k));
    }
    best.map(|(_, h)| h)
}

fn v2(p: egui::Pos2) -> Vec2 {
    Vec2::new(p.x, p.y)
}

fn pos(v: Vec2) -> egui::Pos2 {
    egui::pos2(v.x, v.y)
}

/// Applies a drag from `from` to `to` (screen points) on `handle` to the wrist pose.
fn apply(layout: &Layout, handle: Handle, from: Vec2, to: Vec2, w: &mut WristPose) {
    match handle {
        Handle::Move(k) => {
            // Exactly under the pointer where the ray meets the axis; else along the arrow's
            // projection.
            let along_m = match (layout.along_axis(k, from), layout.along_axis(k, to)) {
                (Some(a), Some(b)) => b - a,
                _ => {
                    let s = layout.tips[k] - layout.origin;
                    if s.length_squared() < 1.0 {
                        return;
                    }
                    (to - from).dot(s) / s.length_squared() * layout.length_m
                }
            };
            w.xyz[k] += f64::from(along_m);
        }
        Handle::Turn(k) => {
            let angle = match (layout.ring_angle(k, from), layout.ring_angle(k, to)) {
                (Some(a), Some(b)) => wrap_angle(b - a),
                _ => {
                    // Edge-on ring: the angle swept around the wrist's projection.
                    let (a0, a1) = (from - layout.origin, to - layout.origin);
                    if a0.length() < 2.0 || a1.length() < 2.0 {
                        return;
                    }
                    // Screen y points down: a positive screen angle turns clockwise as seen.
                    let swept = wrap_angle(a1.y.atan2(a1.x) - a0.y.atan2(a0.x));
                    if layout.towards_viewer[k] {
                        -swept
                    } else {
                        swept
                    }
                }
            };
            let mut axis = [0.0; 3];
            axis[k] = 1.0;
            let turned = Pose::from_axis_angle(axis, f64::from(angle))
                * Pose::from_quat_xyzw(w.quat_xyzw, [0.0; 3]);
            w.quat_xyzw = turned.quat_xyzw();
        }
    }
}

/// Handles the gizmo's drags on `wrist_pose` (a copy of the hand's). Returns true while it owns
/// the pointer (the camera must not move then). Only for manual posing: a recording carries its
/// own wrist pose. Paint it with [`paint_over`] after the scene.
pub fn interact(
    ui: &egui::Ui,
    response: &egui::Response,
    rect: egui::Rect,
    camera: &OrbitCamera,
    hand: &HandState,
    wrist_pose: &mut WristPose,
    drag: &mut Option<Drag>,
) -> bool {
    if !(hand.display.visible && hand.display.gizmo && hand.playback.recording.is_none()) {
        *drag = None;
        return false;
    }
    let wrist = Vec3::from(wrist_pose.xyz.map(|v| v as f32));
    let Some(layout) = layout(camera, rect, wrist) else {
        *drag = None;
        return false;
    };
    let pointer = ui.input(|i| i.pointer.interact_pos());
    if response.drag_started_by(egui::PointerButton::Primary) {
        let press = ui.input(|i| i.pointer.press_origin());
        *drag = press.and_then(|p| hit(&layout, v2(p)).map(|handle| Drag { handle, last: p }));
    }
    if let Some(d) = drag.as_mut() {
        if response.dragged_by(egui::PointerButton::Primary)
            && let Some(p) = pointer
        {
            apply(&layout, d.handle, v2(d.last), v2(p), wrist_pose);
            d.last = p;
        }
        if !response.dragged() {
            *drag = None;
        }
    }
    drag.is_some()
}

/// Paints the gizmo over the scene, the handle under the pointer (or dragged) highlighted.
pub fn paint_over(
    ui: &egui::Ui,
    response: &egui::Response,
    rect: egui::Rect,
    camera: &OrbitCamera,
    hand: &HandState,
    drag: Option<Drag>,
) {
    if !(hand.display.visible && hand.display.gizmo && hand.playback.recording.is_none()) {
        return;
    }
    let wrist = Vec3::from(hand.posing.wrist.xyz.map(|v| v as f32));
    let Some(layout) = layout(camera, rect, wrist) else {
        return;
    };
    let active = drag
        .map(|d| d.handle)
        .or_else(|| response.hover_pos().and_then(|p| hit(&layout, v2(p))));
    paint(ui, rect, &layout, active);
}

fn paint(ui: &egui::Ui, rect: egui::Rect, layout: &Layout, active: Option<Handle>) {
    let painter = ui.painter_at(rect);
    for k in 0..3 {
        let [r, g, b, _] = theme::AXES[k];
        let colour = |h: Handle| {
            if active == Some(h) {
                egui::Color32::from_rgb(255, 240, 120)
            } else {
                egui::Color32::from_rgb(r, g, b)
            }
        };
        let ring = colour(Handle::Turn(k));
        painter.add(egui::Shape::line(
            layout.rings[k].iter().copied().map(pos).collect(),
            egui::Stroke::new(
                if active == Some(Handle::Turn(k)) {
                    3.0
                } else {
                    1.5
                },
                ring,
            ),
        ));
        let arrow = colour(Handle::Move(k));
        let (o, t) = (layout.origin, layout.tips[k]);
        painter.line_segment(
            [pos(o), pos(t)],
            egui::Stroke::new(
                if active == Some(Handle::Move(k)) {
                    4.0
                } else {
                    2.5
                },
                arrow,
            ),
        );
        let dir = (t - o).normalize_or_zero();
        if dir != Vec2::ZERO {
            let side = Vec2::new(-dir.y, dir.x) * 5.0;
            let base = t - dir * 12.0;
            painter.add(egui::Shape::convex_polygon(
                vec![pos(t), pos(base + side), pos(base - side)],
                arrow,
                egui::Stroke::NONE,
            ));
        }
    }
    painter.circle_filled(pos(layout.origin), 4.0, egui::Color32::WHITE);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> OrbitCamera {
        OrbitCamera {
            target: [0.0; 3],
            distance_m: 0.5,
            yaw_rad: 0.6,
            pitch_rad: 0.45,
        }
    }

    #[test]
    fn dragging_an_arrow_moves_the_wrist_along_its_axis_by_the_dragged_length() {
        let rect = egui::Rect::from_min_size(egui::pos2(10.0, 20.0), egui::vec2(800.0, 600.0));
        let l = layout(&camera(), rect, Vec3::ZERO).unwrap();
        let mut hand = HandState::new().unwrap();
        // From the wrist to the arrow's tip on screen: exactly the arrow's length in metres,
        // however foreshortened.
        let (from, to) = (l.origin, l.tips[0]);
        apply(&l, Handle::Move(0), from, to, &mut hand.posing.wrist);
        let x = hand.posing.wrist.xyz[0];
        let expected = f64::from(l.length_m);
        assert!(
            (x - expected).abs() < 1e-5 * expected.max(1.0),
            "{x} {expected}"
        );
        assert_eq!(hand.posing.wrist.xyz[1], 0.0);
        assert_eq!(hand.posing.wrist.xyz[2], 0.0);
        // And back.
        apply(&l, Handle::Move(0), to, from, &mut hand.posing.wrist);
        assert!(hand.posing.wrist.xyz[0].abs() < 1e-6);
    }

    #[test]
    fn sweeping_a_ring_turns_the_wrist_about_its_axis() {
        let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(800.0, 600.0));
        let l = layout(&camera(), rect, Vec3::ZERO).unwrap();
        let mut hand = HandState::new().unwrap();
        let a = l.rings[1][0];
        let b = l.rings[1][4];
        apply(&l, Handle::Turn(1), a, b, &mut hand.posing.wrist);
        let pose = Pose::from_quat_xyzw(hand.posing.wrist.quat_xyzw, [0.0; 3]);
        // A rotation about Y only: Y stays, the angle is the ring's 4 segments (30°).
        let y = pose.transform_vector([0.0, 1.0, 0.0]);
        assert!((y[1] - 1.0).abs() < 1e-6, "{y:?}");
        let x = pose.transform_vector([1.0, 0.0, 0.0]);
        // Positive about Y: the ring point under the pointer followed it from Z towards X.
        let angle = (-x[2]).atan2(x[0]);
        assert!((angle - 30f64.to_radians()).abs() < 1e-3, "{angle}");
    }

    #[test]
    fn the_handle_under_the_pointer_is_found() {
        let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(800.0, 600.0));
        let l = layout(&camera(), rect, Vec3::ZERO).unwrap();
        for k in 0..3 {
            let mid = l.origin + (l.tips[k] - l.origin) * 0.8;
            assert_eq!(hit(&l, mid), Some(Handle::Move(k)));
        }
        assert_eq!(hit(&l, Vec2::new(5.0, 5.0)), None);
    }
}
