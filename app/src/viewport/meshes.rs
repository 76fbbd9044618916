//! Mesh primitive: lit triangles (the hand), already in the cloud frame.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;

/// One vertex of a triangle list.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    /// Position, cloud frame.
    pub position: [f32; 3],
    /// Unit normal, cloud frame.
    pub normal: [f32; 3],
    /// sRGB colour.
    pub colour: [u8; 4],
}

/// A triangle list with a generation number.
#[derive(Clone)]
pub struct MeshSet {
    /// Changes whenever the triangles do.
    pub generation: u64,
    /// Three vertices per triangle.
    pub vertices: Arc<[MeshVertex]>,
    /// Blend with what is behind (colour alpha) and leave the depth buffer to the points.
    pub translucent: bool,
}

/// Vertex layout of [`MeshVertex`].
pub(super) fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    const ATTRIBUTES: [wgpu::VertexAttribute; 3] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Unorm8x4];
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<MeshVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &ATTRIBUTES,
    }
}
