//! The viewport renderer: pipelines, offscreen targets, uploads, the draw and the composite.

use std::borrow::Cow;

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;

use super::FrameRequest;
use super::lines;
use super::meshes;
use super::picking::Picker;
use super::points::{self, GpuBuffer};

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    viewport_px: [f32; 2],
    point_size_px: f32,
    _pad: f32,
    eye: [f32; 3],
    _pad_eye: f32,
}

/// The composite's parameters: eye-dome lighting on or off and its constants.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CompositeUniform {
    near_far_m: [f32; 2],
    radius_px: f32,
    strength: f32,
    enabled: u32,
    _pad: [u32; 3],
}

struct Targets {
    size: [u32; 2],
    colour: wgpu::TextureView,
    id: wgpu::Texture,
    id_view: wgpu::TextureView,
    depth: wgpu::TextureView,
    composite_bind_group: wgpu::BindGroup,
}

/// GPU state of the viewport, kept in egui_wgpu's callback resources.
pub struct ViewportRenderer {
    points_pipeline: wgpu::RenderPipeline,
    lines_pipeline: wgpu::RenderPipeline,
    meshes_pipeline: wgpu::RenderPipeline,
    translucent_meshes_pipeline: wgpu::RenderPipeline,
    composite_pipeline: wgpu::RenderPipeline,
    composite_layout: wgpu::BindGroupLayout,
    composite_uniform: wgpu::Buffer,
    uniform: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    positions: GpuBuffer,
    colours: GpuBuffer,
    lines: GpuBuffer,
    meshes: GpuBuffer,
    targets: Option<Targets>,
    picker: Picker,
    /// Number of position uploads so far (tests check that idle frames upload nothing).
    pub position_uploads: u64,
    /// Number of colour uploads so far.
    pub colour_uploads: u64,
}

impl ViewportRenderer {
    /// Builds the pipelines; `output_format` is the format of egui's render target.
    pub fn new(device: &wgpu::Device, output_format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("viewport shaders"),
            source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(include_str!("shaders.wgsl"))),
        });
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport frame"),
            layout: &uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("viewport scene"),
            bind_group_layouts: &[Some(&uniform_layout)],
            immediate_size: 0,
        });
        let scene_targets = [
            Some(wgpu::ColorTargetState {
                format: COLOUR_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }),
            Some(wgpu::ColorTargetState {
                format: ID_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            }),
        ];
        let line_targets = [
            scene_targets[0].clone(),
            // Lines never hide points from picking.
            Some(wgpu::ColorTargetState {
                format: ID_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::empty(),
            }),
        ];
        let depth = Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        });
        let depth_for_meshes = depth.clone();
        // See-through hand: tested against the points' depth, writes none, blends.
        let depth_translucent = depth.clone().map(|d| wgpu::DepthStencilState {
            depth_write_enabled: Some(false),
            ..d
        });
        let blended_targets = [
            scene_targets[0].clone().map(|t| wgpu::ColorTargetState {
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                ..t
            }),
            line_targets[1].clone(),
        ];
        let point_layouts = points::vertex_layouts();
        let points_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport points"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_points"),
                buffers: &[
                    Some(point_layouts[0].clone()),
                    Some(point_layouts[1].clone()),
                ],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth.clone(),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_points"),
                targets: &scene_targets,
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        let lines_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport lines"),
            layout: Some(&scene_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_lines"),
                buffers: &[Some(lines::vertex_layout())],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::LineList,
                ..wgpu::PrimitiveState::default()
            },
            depth_stencil: depth,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_lines"),
                targets: &line_targets,
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        let mesh_pipeline =
            |label: &str,
             depth: Option<wgpu::DepthStencilState>,
             targets: &[Option<wgpu::ColorTargetState>]| {
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&scene_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs_mesh"),
                        buffers: &[Some(meshes::vertex_layout())],
                        compilation_options: wgpu::PipelineCompilationOptions::default(),
                    },
                    primitive: wgpu::PrimitiveState::default(),
                    depth_stencil: depth,
                    multisample: wgpu::MultisampleState::default(),
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs_mesh"),
                        targets,
                        compilation_options: wgpu::PipelineCompilationOptions::default(),
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
        let meshes_pipeline = mesh_pipeline("viewport meshes", depth_for_meshes, &line_targets);
        let translucent_meshes_pipeline = mesh_pipeline(
            "viewport translucent meshes",
            depth_translucent,
            &blended_targets,
        );
        let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("viewport composite"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let composite_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("viewport composite"),
            size: std::mem::size_of::<CompositeUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let composite_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("viewport composite"),
                bind_group_layouts: &[Some(&composite_layout)],
                immediate_size: 0,
            });
        let composite_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("viewport composite"),
            layout: Some(&composite_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_composite"),
                buffers: &[],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(if output_format.is_srgb() {
                    "fs_composite_linear"
                } else {
                    "fs_composite_gamma"
                }),
                targets: &[Some(wgpu::ColorTargetState {
                    format: output_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        });
        let vertex = wgpu::BufferUsages::VERTEX;
        ViewportRenderer {
            points_pipeline,
            lines_pipeline,
            meshes_pipeline,
            translucent_meshes_pipeline,
            composite_pipeline,
            composite_layout,
            composite_uniform,
            uniform,
            uniform_bind_group,
            positions: GpuBuffer::new("viewport positions", vertex),
            colours: GpuBuffer::new("viewport colours", vertex),
            lines: GpuBuffer::new("viewport lines", vertex),
            meshes: GpuBuffer::new("viewport meshes", vertex),
            targets: None,
            picker: Picker::new(device),
            position_uploads: 0,
            colour_uploads: 0,
        }
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size: [u32; 2]) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let make = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let colour = make(
            "viewport colour",
            COLOUR_FORMAT,
            attach | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&wgpu::TextureViewDescriptor::default());
        let id = make(
            "viewport id",
            ID_FORMAT,
            attach | wgpu::TextureUsages::COPY_SRC,
        );
        let id_view = id.create_view(&wgpu::TextureViewDescriptor::default());
        // The depth is kept for the composite's eye-dome lighting.
        let depth = make(
            "viewport depth",
            DEPTH_FORMAT,
            attach | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .create_view(&wgpu::TextureViewDescriptor::default());
        let composite_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("viewport composite"),
            layout: &self.composite_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&colour),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&depth),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.composite_uniform.as_entire_binding(),
                },
            ],
        });
        self.targets = Some(Targets {
            size,
            colour,
            id,
            id_view,
            depth,
            composite_bind_group,
        });
    }

    /// Uploads what changed, draws the scene offscreen and records the pick copy.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        frame: &FrameRequest,
    ) {
        self.picker.advance(device, &frame.pick_slot);
        self.picker.request(frame.pick);
        let size = [frame.size_px[0].max(1), frame.size_px[1].max(1)];
        self.ensure_targets(device, size);

        let mut point_count = 0;
        if let Some(p) = &frame.positions {
            if self.positions.generation != Some(p.generation) {
                self.position_uploads += 1;
            }
            let len = p.positions.len() as u32;
            self.positions.upload(
                device,
                queue,
                p.generation,
                bytemuck::cast_slice(&p.positions),
                len,
            );
            if let Some(c) = frame
                .colours
                .as_ref()
                .filter(|c| c.colours.len() == p.positions.len())
            {
                if self.colours.generation != Some(c.generation) {
                    self.colour_uploads += 1;
                }
                self.colours.upload(
                    device,
                    queue,
                    c.generation,
                    bytemuck::cast_slice(&c.colours),
                    len,
                );
                point_count = len.min(self.colours.len);
            }
        }
        let mut line_count = 0;
        if let Some(l) = &frame.lines {
            let len = l.vertices.len() as u32;
            self.lines.upload(
                device,
                queue,
                l.generation,
                bytemuck::cast_slice(&l.vertices),
                len,
            );
            line_count = self.lines.len;
        }
        let mut mesh_count = 0;
        let translucent = frame.meshes.as_ref().is_some_and(|m| m.translucent);
        if let Some(m) = &frame.meshes {
            let len = m.vertices.len() as u32;
            self.meshes.upload(
                device,
                queue,
                m.generation,
                bytemuck::cast_slice(&m.vertices),
                len,
            );
            mesh_count = self.meshes.len;
        }
        let uniform = FrameUniform {
            view_proj: frame.view_proj.to_cols_array_2d(),
            viewport_px: [size[0] as f32, size[1] as f32],
            point_size_px: frame.point_size_px,
            _pad: 0.0,
            eye: frame.eye_m.to_array(),
            _pad_eye: 0.0,
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        let composite = match frame.eye_dome {
            Some(e) => CompositeUniform {
                near_far_m: [e.near_m, e.far_m],
                radius_px: e.radius_px,
                strength: e.strength,
                enabled: 1,
                _pad: [0; 3],
            },
            None => CompositeUniform {
                near_far_m: [1.0, 2.0],
                radius_px: 1.0,
                strength: 0.0,
                enabled: 0,
                _pad: [0; 3],
            },
        };
        queue.write_buffer(&self.composite_uniform, 0, bytemuck::bytes_of(&composite));

        let Some(targets) = &self.targets else { return };
        let [r, g, b, a] = frame.background.map(f64::from);
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("viewport scene"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &targets.colour,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                    Some(wgpu::RenderPassColorAttachment {
                        view: &targets.id_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.uniform_bind_group, &[]);
            if line_count > 0
                && let Some(buffer) = self.lines.buffer()
            {
                pass.set_pipeline(&self.lines_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..line_count, 0..1);
            }
            // The hand before the points, so that points behind it fail the depth test and stay
            // out of the id target.
            if mesh_count > 0
                && !translucent
                && let Some(buffer) = self.meshes.buffer()
            {
                pass.set_pipeline(&self.meshes_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..mesh_count, 0..1);
            }
            if point_count > 0
                && let (Some(pos), Some(col)) = (self.positions.buffer(), self.colours.buffer())
            {
                pass.set_pipeline(&self.points_pipeline);
                pass.set_vertex_buffer(0, pos.slice(..));
                pass.set_vertex_buffer(1, col.slice(..));
                pass.draw(0..6, 0..point_count);
            }
            // A see-through hand last, blended over the points it does not hide.
            if mesh_count > 0
                && translucent
                && let Some(buffer) = self.meshes.buffer()
            {
                pass.set_pipeline(&self.translucent_meshes_pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..mesh_count, 0..1);
            }
        }
        self.picker.record_copy(encoder, &targets.id, size);
    }

    /// Copies the offscreen image into egui's pass (the viewport is already set to the rect).
    pub fn paint(&self, render_pass: &mut wgpu::RenderPass<'static>) {
        if let Some(targets) = &self.targets {
            render_pass.set_pipeline(&self.composite_pipeline);
            render_pass.set_bind_group(0, &targets.composite_bind_group, &[]);
            render_pass.draw(0..3, 0..1);
        }
    }

    /// True while a pick is in flight (the UI keeps repainting until it lands).
    pub fn pick_busy(&self) -> bool {
        self.picker.busy()
    }
}
