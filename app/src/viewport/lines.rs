//! Line primitives: grid, axes, normal glyphs and neighbourhood spheres, as a line list.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;

/// One end of a line segment.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// Position, cloud frame.
    pub position: [f32; 3],
    /// sRGB colour.
    pub colour: [u8; 4],
}

/// A line list (pairs of vertices) with a generation number.
#[derive(Clone)]
pub struct LineSet {
    /// Changes whenever the lines do.
    pub generation: u64,
    /// Segment end points, two per segment.
    pub vertices: Arc<[LineVertex]>,
}

/// Vertex layout of [`LineVertex`].
pub(super) fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    const ATTRIBUTES: [wgpu::VertexAttribute; 2] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Unorm8x4];
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<LineVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &ATTRIBUTES,
    }
}

/// Appends a segment.
pub fn push_segment(out: &mut Vec<LineVertex>, a: [f32; 3], b: [f32; 3], colour: [u8; 4]) {
    out.push(LineVertex {
        position: a,
        colour,
    });
    out.push(LineVertex {
        position: b,
        colour,
    });
}

/// Appends a wireframe sphere: three great circles and two latitude rings.
pub fn push_sphere(out: &mut Vec<LineVertex>, centre: [f32; 3], radius_m: f32, colour: [u8; 4]) {
    const SEGMENTS: usize = 48;
    let c = glam::Vec3::from(centre);
    let rings: [(glam::Vec3, glam::Vec3, f32, f32); 5] = [
        (glam::Vec3::X, glam::Vec3::Z, 1.0, 0.0),
        (glam::Vec3::X, glam::Vec3::Y, 1.0, 0.0),
        (glam::Vec3::Y, glam::Vec3::Z, 1.0, 0.0),
        (
            glam::Vec3::X,
            glam::Vec3::Z,
            std::f32::consts::FRAC_1_SQRT_2,
            std::f32::consts::FRAC_1_SQRT_2,
        ),
        (
            glam::Vec3::X,
            glam::Vec3::Z,
            std::f32::consts::FRAC_1_SQRT_2,
            -std::f32::consts::FRAC_1_SQRT_2,
        ),
    ];
    for (u, v, scale, lift) in rings {
        let point = |k: usize| {
            let a = k as f32 / SEGMENTS as f32 * std::f32::consts::TAU;
            (c + (u * a.cos() + v * a.sin()) * radius_m * scale + glam::Vec3::Y * radius_m * lift)
                .to_array()
        };
        for k in 0..SEGMENTS {
            push_segment(out, point(k), point(k + 1), colour);
        }
    }
}
