//! The 3D viewport: a wgpu renderer that knows only positions, colours, lines and a camera.
//!
//! The scene is drawn into an offscreen colour + depth + id target inside an egui paint
//! callback's `prepare` step and then copied into egui's own render pass, so the same code runs
//! in the window, in egui_kittest (whose pass has no depth attachment) and in headless screenshots.
//! GPU buffers are uploaded only when the data's generation number changes, so an idle frame does
//! no work proportional to the number of points.

mod camera;
pub mod lines;
mod meshes;
mod picking;
mod points;
mod renderer;

use std::sync::{Arc, Mutex};

use eframe::egui_wgpu;

pub use camera::{OrbitCamera, StandardView};
pub use lines::{LineSet, LineVertex};
pub use meshes::{MeshSet, MeshVertex};
pub use picking::{PickRequest, PickResult, PickSlot};
pub use renderer::ViewportRenderer;

/// Positions of one cloud, with a generation number that changes when the positions do.
#[derive(Clone)]
pub struct PositionsHandle {
    /// Changes whenever the data changes; the renderer re-uploads when it differs.
    pub generation: u64,
    /// Positions in the cloud's frame, metres.
    pub positions: Arc<[[f32; 3]]>,
}

/// Per-point colours (RGBA, alpha 0 hides a point), same length as the positions.
#[derive(Clone)]
pub struct ColoursHandle {
    /// Changes whenever the data changes.
    pub generation: u64,
    /// sRGB colours; alpha 0 hides the point.
    pub colours: Arc<[[u8; 4]]>,
}

/// Everything the renderer needs for one frame.
#[derive(Clone)]
pub struct FrameRequest {
    /// World → clip.
    pub view_proj: glam::Mat4,
    /// The camera's position, world frame, metres: the meshes' highlights follow it.
    pub eye_m: glam::Vec3,
    /// Size of the viewport in physical pixels.
    pub size_px: [u32; 2],
    /// Splat diameter in physical pixels.
    pub point_size_px: f32,
    /// Clear colour (gamma space, 0..1).
    pub background: [f32; 4],
    /// The points, if a cloud is loaded.
    pub positions: Option<PositionsHandle>,
    /// Their colours; ignored unless as long as the positions.
    pub colours: Option<ColoursHandle>,
    /// Grid, axes, glyphs and markers.
    pub lines: Option<LineSet>,
    /// Lit triangles (the hand).
    pub meshes: Option<MeshSet>,
    /// Pick the point under this pixel.
    pub pick: Option<PickRequest>,
    /// Shade by eye-dome lighting, when set.
    pub eye_dome: Option<EyeDome>,
    /// Where pick results are delivered.
    pub pick_slot: Arc<Mutex<PickSlot>>,
}

/// Eye-dome lighting (Boucheny's, as CloudCompare and Potree shade points): each pixel is
/// darkened by how much nearer than it its neighbours at `radius_px` are, in log depth, so that
/// depth edges and the shape of a surface read without normals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeDome {
    /// The camera's near clip distance, metres (to make the depth linear again).
    pub near_m: f32,
    /// The camera's far clip distance, metres.
    pub far_m: f32,
    /// Distance of the neighbours looked at, physical pixels.
    pub radius_px: f32,
    /// How dark a given depth step shades (1 is the usual strength).
    pub strength: f32,
}

/// The paint callback that carries a [`FrameRequest`] to the [`ViewportRenderer`].
pub struct ViewportCallback(pub FrameRequest);

impl egui_wgpu::CallbackTrait for ViewportCallback {
    fn prepare(
        &self,
        device: &eframe::wgpu::Device,
        queue: &eframe::wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut eframe::wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<eframe::wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<ViewportRenderer>() {
            renderer.prepare(device, queue, encoder, &self.0);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut eframe::wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(renderer) = resources.get::<ViewportRenderer>() {
            renderer.paint(render_pass);
        }
    }
}

/// Installs the renderer into a wgpu render state (the window's, kittest's or a headless one).
pub fn install(render_state: &egui_wgpu::RenderState) {
    let renderer = ViewportRenderer::new(&render_state.device, render_state.target_format);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(renderer);
}
