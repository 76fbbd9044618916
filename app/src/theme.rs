//! Every colour the workbench uses, in one place.

use egui::Color32;

/// Viewport background (gamma space, 0..1).
pub const BACKGROUND: [f32; 4] = [0.075, 0.08, 0.095, 1.0];
/// Ground grid lines.
pub const GRID: [u8; 4] = [70, 74, 84, 255];
/// Axis colours: X red, Y green, Z blue.
pub const AXES: [[u8; 4]; 3] = [[225, 70, 70, 255], [90, 200, 90, 255], [80, 130, 235, 255]];
/// The neighbourhood sphere of the picked point.
pub const SPHERE: [u8; 4] = [255, 210, 60, 255];
/// Normal glyphs.
pub const NORMALS: [u8; 4] = [150, 155, 170, 255];
/// The paper's colours: texture points go from blue (dark) to cyan (bright) by grey value.
pub const TEXTURE_DARK: [u8; 3] = [0, 0, 255];
/// Bright end of the texture shading.
pub const TEXTURE_BRIGHT: [u8; 3] = [0, 255, 255];
/// The paper's colour for points that are not texture points.
pub const NOT_TEXTURE: [u8; 3] = [0, 170, 0];
/// Label-only mode: texture points.
pub const LABEL_TEXTURE: [u8; 3] = [255, 120, 40];
/// Label-only mode: other points.
pub const LABEL_OTHER: [u8; 3] = [120, 124, 132];
/// Degenerate points in the "degenerate highlighted" mode.
pub const DEGENERATE: [u8; 3] = [255, 40, 200];
/// Points outside the crop box, when they are shown.
pub const EXCLUDED: [u8; 3] = [58, 60, 66];
/// Error banners.
pub const ERROR_FILL: Color32 = Color32::from_rgb(90, 24, 28);
/// Error text.
pub const ERROR_TEXT: Color32 = Color32::from_rgb(255, 200, 200);
/// Text of a rejected numeric entry.
pub const INVALID_ENTRY: Color32 = Color32::from_rgb(255, 110, 110);
/// Histogram bars.
pub const HISTOGRAM: Color32 = Color32::from_rgb(110, 150, 210);
/// The threshold line on a histogram.
pub const THRESHOLD_LINE: Color32 = Color32::from_rgb(255, 170, 40);

/// Converts an RGB triple into an egui colour.
pub fn color32(rgb: [u8; 3]) -> Color32 {
    Color32::from_rgb(rgb[0], rgb[1], rgb[2])
}

/// Linear interpolation between two RGB colours.
pub fn mix(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    std::array::from_fn(|k| {
        (f32::from(a[k]) + (f32::from(b[k]) - f32::from(a[k])) * t).round() as u8
    })
}

/// Control points of the sequential colormap (viridis, sampled at 0, 0.25, 0.5, 0.75, 1).
const COLORMAP: [[u8; 3]; 5] = [
    [68, 1, 84],
    [59, 82, 139],
    [33, 145, 140],
    [94, 201, 98],
    [253, 231, 37],
];

/// The sequential colormap at `t` in 0..1 (values outside are clamped for display only).
pub fn colormap(t: f32) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (COLORMAP.len() - 1) as f32;
    let i = (x.floor() as usize).min(COLORMAP.len() - 2);
    mix(COLORMAP[i], COLORMAP[i + 1], x - i as f32)
}

/// The hand's links.
pub const HAND: [u8; 4] = [196, 190, 182, 255];
/// Opacity of the hand drawn see-through.
pub const HAND_TRANSLUCENT_ALPHA: u8 = 110;
/// The fingertip pads.
pub const HAND_PAD: [u8; 4] = [232, 150, 80, 255];
/// Links whose meshes are missing.
pub const HAND_PLACEHOLDER: [u8; 4] = [200, 80, 200, 255];
/// Contact markers per finger: thumb, index, middle, ring, little.
pub const FINGERS: [[u8; 4]; 5] = [
    [255, 90, 90, 255],
    [255, 200, 60, 255],
    [120, 230, 120, 255],
    [90, 200, 255, 255],
    [220, 130, 255, 255],
];

/// A point the user marked as texture.
pub const OVERRIDE_TEXTURE: [u8; 3] = [255, 225, 40];
/// A point the user marked as not texture.
pub const OVERRIDE_NOT_TEXTURE: [u8; 3] = [220, 60, 60];
/// A point the user excluded.
pub const OVERRIDE_EXCLUDED: [u8; 3] = [95, 70, 120];
