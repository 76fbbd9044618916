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
/// The lasso's outline and the brush's circle while annotating.
pub const ANNOTATION_OUTLINE: Color32 = Color32::from_rgb(255, 240, 120);
/// Error banners.
pub const ERROR_FILL: Color32 = Color32::from_rgb(90, 24, 28);
/// Error text.
pub const ERROR_TEXT: Color32 = Color32::from_rgb(255, 200, 200);
/// Text of a rejected numeric entry.
pub const INVALID_ENTRY: Color32 = Color32::from_rgb(255, 110, 110);
/// Warnings that need no action to dismiss (a recording made for another cloud).
pub const WARNING: Color32 = Color32::from_rgb(255, 190, 70);
/// A live link that is up.
pub const OK: Color32 = Color32::from_rgb(120, 220, 130);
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
    std::array::from_fn(|k| round_u8(f32::from(a[k]) + (f32::from(b[k]) - f32::from(a[k])) * t))
}

/// `x.round() as u8` (to the nearest, halves away from zero; saturating, NaN to 0) without
/// `f32::round`, which on baseline x86-64 (no rounding instruction) is a call into libm, three
/// a point: the main cost of colouring a large cloud.
pub fn round_u8(x: f32) -> u8 {
    // Truncation (saturating: below zero and NaN give 0), then up where the rest is a half or
    // more; the rest of a float that is not below 1 and its truncation is exact.
    let whole = x as u32;
    let up = x - whole as f32 >= 0.5;
    whole.saturating_add(u32::from(up)).min(255) as u8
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
    // (x is not negative: truncation is the floor, without libm's call.)
    let i = (x as usize).min(COLORMAP.len() - 2);
    mix(COLORMAP[i], COLORMAP[i + 1], x - i as f32)
}

/// The hand's links: the dark shell of the RH8D.
pub const HAND: [u8; 4] = [84, 87, 94, 255];
/// The hand drawn see-through: light, so that it stays visible over the cloud and the dark
/// background.
pub const HAND_GHOST: [u8; 4] = [196, 190, 182, 255];
/// Opacity of the hand drawn see-through.
pub const HAND_TRANSLUCENT_ALPHA: u8 = 110;
/// The fingertip pads, lighter than the shell.
pub const HAND_PAD: [u8; 4] = [222, 214, 198, 255];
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

/// The actuator curves, in the order of the actuators (bus IDs 31–38).
pub const ACTUATORS: [Color32; 8] = [
    Color32::from_rgb(230, 95, 85),
    Color32::from_rgb(240, 160, 60),
    Color32::from_rgb(225, 215, 80),
    Color32::from_rgb(120, 210, 110),
    Color32::from_rgb(70, 200, 190),
    Color32::from_rgb(90, 150, 240),
    Color32::from_rgb(170, 120, 240),
    Color32::from_rgb(230, 120, 200),
];

/// A point the user marked as texture.
pub const OVERRIDE_TEXTURE: [u8; 3] = [255, 225, 40];
/// A point the user marked as not texture.
pub const OVERRIDE_NOT_TEXTURE: [u8; 3] = [220, 60, 60];
/// A point the user excluded.
pub const OVERRIDE_EXCLUDED: [u8; 3] = [95, 70, 120];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_u8_is_round_then_a_saturating_cast() {
        let mut xs = vec![
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            4_294_967_296.0,
            16_777_217.0,
            -0.0,
            0.0,
            f32::MIN_POSITIVE,
        ];
        // Every integer and half between -2 and 300 and the floats on either side of them,
        // and a dense sweep between.
        for k in -4..=600 {
            let x = k as f32 * 0.5;
            xs.extend([x.next_down(), x, x.next_up()]);
        }
        xs.extend((0..1_000_000).map(|k| -2.0 + k as f32 * 3.02e-4));
        for x in xs {
            assert_eq!(round_u8(x), x.round() as u8, "{x:e}");
        }
    }

    #[test]
    fn colormap_ends_and_control_points() {
        assert_eq!(colormap(0.0), COLORMAP[0]);
        assert_eq!(colormap(1.0), COLORMAP[4]);
        assert_eq!(colormap(0.5), COLORMAP[2]);
        assert_eq!(colormap(0.25), COLORMAP[1]);
        assert_eq!(colormap(-3.0), COLORMAP[0]);
        assert_eq!(colormap(f32::NAN), COLORMAP[0]);
        assert_eq!(colormap(7.0), COLORMAP[4]);
        assert_eq!(mix([0, 0, 0], [255, 255, 255], 0.5), [128; 3]);
    }
}
