//! Orbit camera in the cloud's frame (Y up): orbit, pan, zoom to cursor, fit, standard views.

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};

/// Vertical field of view.
const FOV_Y_RAD: f32 = std::f32::consts::FRAC_PI_4;
/// Pitch stays short of the poles so the Y-up frame never flips.
const MAX_PITCH_RAD: f32 = 1.55;

/// Standard views, looking at the target along a principal axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StandardView {
    /// Looking along −Z (from +Z towards the target).
    Front,
    /// Looking down along −Y.
    Top,
    /// Looking along −X (from +X).
    Side,
}

/// An orbit camera: a target, a distance and two angles.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// Point the camera orbits around, cloud frame.
    pub target: [f32; 3],
    /// Distance from the eye to the target, metres.
    pub distance_m: f32,
    /// Rotation about +Y.
    pub yaw_rad: f32,
    /// Elevation above the XZ plane.
    pub pitch_rad: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: [0.0; 3],
            distance_m: 1.0,
            yaw_rad: 0.6,
            pitch_rad: 0.45,
        }
    }
}

impl OrbitCamera {
    /// Unit vector from the target towards the eye.
    fn back(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Eye position, cloud frame.
    pub fn eye(&self) -> Vec3 {
        Vec3::from(self.target) + self.back() * self.distance_m
    }

    /// World → view matrix.
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::from(self.target), Vec3::Y)
    }

    /// Near and far clip distances, metres: they follow the distance to the target.
    pub fn clip_planes_m(&self) -> (f32, f32) {
        let near = (self.distance_m * 1e-3).max(1e-5);
        let far = self.distance_m * 1e3 + 10.0;
        (near, far)
    }

    /// View → clip matrix for wgpu's 0..1 depth range.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        let (near, far) = self.clip_planes_m();
        glam::camera::rh::proj::directx::perspective(FOV_Y_RAD, aspect.max(1e-3), near, far)
    }

    /// World → clip matrix.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }

    /// Rotates by a pointer drag of `delta_px` pixels.
    pub fn orbit(&mut self, delta_px: Vec2) {
        self.yaw_rad -= delta_px.x * 0.008;
        self.pitch_rad = (self.pitch_rad + delta_px.y * 0.008).clamp(-MAX_PITCH_RAD, MAX_PITCH_RAD);
    }

    /// Moves the target in the view plane so that the point under the pointer follows it.
    pub fn pan(&mut self, delta_px: Vec2, viewport_height_px: f32) {
        let metres_per_px = self.metres_per_pixel(viewport_height_px);
        let view = self.view();
        let right = view.row(0).xyz();
        let up = view.row(1).xyz();
        let t = Vec3::from(self.target) - right * delta_px.x * metres_per_px
            + up * delta_px.y * metres_per_px;
        self.target = t.into();
    }

    /// Size of one pixel at the target's depth.
    pub fn metres_per_pixel(&self, viewport_height_px: f32) -> f32 {
        2.0 * self.distance_m * (FOV_Y_RAD / 2.0).tan() / viewport_height_px.max(1.0)
    }

    /// Zooms by `factor` (< 1 moves closer) towards the point under the cursor, given in
    /// normalised device coordinates (−1..1, y up).
    pub fn zoom_to(&mut self, factor: f32, cursor_ndc: Vec2, aspect: f32) {
        let factor = factor.clamp(0.05, 20.0);
        // The point on the target's plane under the cursor stays under the cursor.
        let half_h = self.distance_m * (FOV_Y_RAD / 2.0).tan();
        let view = self.view();
        let right = view.row(0).xyz();
        let up = view.row(1).xyz();
        let under = Vec3::from(self.target)
            + right * cursor_ndc.x * half_h * aspect
            + up * cursor_ndc.y * half_h;
        let t = under + (Vec3::from(self.target) - under) * factor;
        self.target = t.into();
        self.distance_m = (self.distance_m * factor).clamp(1e-4, 1e5);
    }

    /// Frames an axis-aligned box so that it fills the view, centred, keeping the direction
    /// unless it sees a flat box edge-on (then it turns to the default oblique view).
    pub fn fit(&mut self, min: [f32; 3], max: [f32; 3], aspect: f32) {
        let min = Vec3::from(min);
        let max = Vec3::from(max);
        let size = max - min;
        let thin = size.min_element();
        if thin < 0.25 * size.max_element() {
            let axis = if thin == size.x {
                Vec3::X
            } else if thin == size.y {
                Vec3::Y
            } else {
                Vec3::Z
            };
            // Within about 10° of the flat box's plane: a sliver.
            if self.back().dot(axis).abs() < 0.17 {
                let home = OrbitCamera::default();
                self.yaw_rad = home.yaw_rad;
                self.pitch_rad = home.pitch_rad;
            }
        }
        let radius = ((max - min).length() / 2.0).max(1e-3);
        let half_fov = (FOV_Y_RAD / 2.0) * aspect.min(1.0);
        self.target = ((min + max) / 2.0).into();
        self.distance_m = radius / half_fov.sin() * 1.05;
    }

    /// Turns to one of the standard views.
    pub fn set_view(&mut self, view: StandardView) {
        let (yaw, pitch) = match view {
            StandardView::Front => (0.0, 0.0),
            StandardView::Top => (0.0, MAX_PITCH_RAD),
            StandardView::Side => (std::f32::consts::FRAC_PI_2, 0.0),
        };
        self.yaw_rad = yaw;
        self.pitch_rad = pitch;
    }

    /// Projects a point to pixel coordinates in a viewport of `size_px` (origin top left).
    pub fn project(&self, p: Vec3, size_px: Vec2) -> Option<Vec2> {
        let clip = self.view_projection(size_px.x / size_px.y.max(1.0)) * p.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.xy() / clip.w;
        Some(Vec2::new(
            (ndc.x + 1.0) / 2.0 * size_px.x,
            (1.0 - ndc.y) / 2.0 * size_px.y,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_centre_and_fit_keeps_the_box_in_view() {
        let mut camera = OrbitCamera::default();
        camera.fit([-1.0, 0.0, -1.0], [1.0, 2.0, 1.0], 1.5);
        let size = Vec2::new(600.0, 400.0);
        let centre = camera.project(Vec3::new(0.0, 1.0, 0.0), size).unwrap();
        assert!((centre - size / 2.0).length() < 1e-3, "{centre}");
        for corner in [
            [-1.0, 0.0, -1.0],
            [1.0, 2.0, 1.0],
            [1.0, 0.0, -1.0],
            [-1.0, 2.0, 1.0],
        ] {
            let p = camera.project(Vec3::from(corner), size).unwrap();
            assert!(
                p.x >= 0.0 && p.x <= size.x && p.y >= 0.0 && p.y <= size.y,
                "{corner:?} → {p}"
            );
        }
    }

    #[test]
    fn zoom_keeps_the_point_under_the_cursor() {
        let mut camera = OrbitCamera::default();
        camera.set_view(StandardView::Front);
        let size = Vec2::new(400.0, 400.0);
        let cursor = Vec2::new(300.0, 100.0);
        let ndc = Vec2::new(cursor.x / size.x * 2.0 - 1.0, 1.0 - cursor.y / size.y * 2.0);
        // The point on the target plane under the cursor.
        let half_h = camera.distance_m * (FOV_Y_RAD / 2.0).tan();
        let under = Vec3::new(ndc.x * half_h, ndc.y * half_h, 0.0);
        camera.zoom_to(0.5, ndc, 1.0);
        let p = camera.project(under, size).unwrap();
        assert!((p - cursor).length() < 1e-2, "{p}");
        assert!((camera.distance_m - 0.5).abs() < 1e-6);
    }

    #[test]
    fn fit_turns_away_from_an_edge_on_view_of_a_flat_box_and_centres_it() {
        let mut camera = OrbitCamera::default();
        // Wander off: far pan, zoom, and a view level with a table-top scene.
        camera.pan(Vec2::new(5000.0, -3000.0), 400.0);
        camera.zoom_to(20.0, Vec2::new(0.9, 0.9), 1.5);
        camera.set_view(StandardView::Front);
        let (min, max) = ([-0.3, 0.0, -0.2], [0.3, 0.02, 0.2]);
        camera.fit(min, max, 1.5);
        assert!(camera.pitch_rad > 0.3, "{camera:?}");
        let size = Vec2::new(600.0, 400.0);
        let centre = camera.project(Vec3::new(0.0, 0.01, 0.0), size).unwrap();
        assert!((centre - size / 2.0).length() < 1e-2, "{centre}");
        // A view from above the same box is kept.
        camera.set_view(StandardView::Top);
        camera.fit(min, max, 1.5);
        assert_eq!(camera.pitch_rad, MAX_PITCH_RAD);
    }

    #[test]
    fn pitch_is_bounded_and_pan_moves_the_target_in_the_view_plane() {
        let mut camera = OrbitCamera::default();
        camera.orbit(Vec2::new(0.0, 1e6));
        assert!(camera.pitch_rad <= MAX_PITCH_RAD);
        camera.set_view(StandardView::Front);
        camera.pan(Vec2::new(10.0, 0.0), 100.0);
        assert!(
            camera.target[0] < 0.0
                && camera.target[1].abs() < 1e-6
                && camera.target[2].abs() < 1e-6
        );
    }
}
