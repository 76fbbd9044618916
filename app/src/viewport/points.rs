//! Point primitive: instanced round splats, positions and colours in separate buffers.

use eframe::wgpu;

/// Vertex layouts: buffer 0 positions (per instance), buffer 1 colours (per instance).
pub(super) fn vertex_layouts() -> [wgpu::VertexBufferLayout<'static>; 2] {
    const POSITION: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x3];
    const COLOUR: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![1 => Unorm8x4];
    [
        wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &POSITION,
        },
        wgpu::VertexBufferLayout {
            array_stride: 4,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &COLOUR,
        },
    ]
}

/// A GPU buffer that grows as needed and remembers which generation it holds.
pub(super) struct GpuBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
    /// Generation of the data in the buffer.
    pub generation: Option<u64>,
    /// Number of elements uploaded.
    pub len: u32,
}

impl GpuBuffer {
    pub(super) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        GpuBuffer {
            label,
            usage,
            buffer: None,
            generation: None,
            len: 0,
        }
    }

    /// Uploads `bytes` unless `generation` is already there.
    pub(super) fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        generation: u64,
        bytes: &[u8],
        len: u32,
    ) {
        if self.generation == Some(generation) {
            return;
        }
        let size = (bytes.len() as u64)
            .max(16)
            .next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT);
        let fits = self.buffer.as_ref().is_some_and(|b| b.size() >= size);
        if !fits {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        if let Some(buffer) = &self.buffer {
            let aligned = bytes.len() - bytes.len() % wgpu::COPY_BUFFER_ALIGNMENT as usize;
            if aligned > 0 {
                queue.write_buffer(buffer, 0, &bytes[..aligned]);
            }
            if aligned < bytes.len() {
                let mut tail = [0u8; 4];
                tail[..bytes.len() - aligned].copy_from_slice(&bytes[aligned..]);
                queue.write_buffer(buffer, aligned as u64, &tail);
            }
        }
        self.generation = Some(generation);
        self.len = len;
    }

    pub(super) fn buffer(&self) -> Option<&wgpu::Buffer> {
        self.buffer.as_ref()
    }
}
