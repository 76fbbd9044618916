//! Screenshots: PNG encoding (atomic save) and headless rendering of whole frames, with no
//! window and no X server, through the same `Workbench::ui` the window runs.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context as _, bail};
use eframe::{egui_wgpu, wgpu};

use crate::app::Workbench;

/// Encodes an egui image as PNG and writes it atomically.
pub fn save_png(image: &egui::ColorImage, path: &Path) -> Result<(), String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    save_rgba_png(&rgba, [w as u32, h as u32], path)
}

/// Encodes RGBA8 pixels as PNG and writes them atomically.
pub fn save_rgba_png(rgba: &[u8], size: [u32; 2], path: &Path) -> Result<(), String> {
    let mut bytes = Vec::new();
    let encoder = image::codecs::png::PngEncoder::new(&mut bytes);
    image::ImageEncoder::write_image(
        encoder,
        rgba,
        size[0],
        size[1],
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| format!("{}: cannot encode PNG: {e}", path.display()))?;
    tactile_core::io::atomic::write(path, &bytes).map_err(|e| e.to_string())
}

/// A wgpu device without a window, with the viewport renderer installed.
pub fn headless_render_state() -> anyhow::Result<egui_wgpu::RenderState> {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup
        .instance_descriptor
        .backends
        .remove(wgpu::Backends::BROWSER_WEBGPU);
    let setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    let instance = pollster::block_on(setup.new_instance());
    let config = egui_wgpu::WgpuConfiguration {
        wgpu_setup: setup,
        ..Default::default()
    };
    let state = pollster::block_on(egui_wgpu::RenderState::create(
        &config,
        &instance,
        None,
        egui_wgpu::RendererOptions::default(),
    ))
    .map_err(|e| anyhow::anyhow!("no usable wgpu adapter: {e}"))?;
    crate::viewport::install(&state);
    Ok(state)
}

/// One-line description of the adapter.
pub fn adapter_description(state: &egui_wgpu::RenderState) -> String {
    let info = state.adapter.get_info();
    format!("{} ({:?})", info.name, info.backend)
}

/// Runs and paints whole frames of a workbench offscreen.
struct Frames<'a> {
    ctx: egui::Context,
    state: &'a egui_wgpu::RenderState,
    screen: egui::Rect,
    size_px: [u32; 2],
    frame_no: u32,
}

impl<'a> Frames<'a> {
    fn new(state: &'a egui_wgpu::RenderState, size: [u32; 2], pixels_per_point: f32) -> Self {
        let ctx = egui::Context::default();
        ctx.set_pixels_per_point(pixels_per_point);
        let screen =
            egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(size[0] as f32, size[1] as f32));
        let size_px = size.map(|v| (v as f32 * pixels_per_point).round() as u32);
        Frames {
            ctx,
            state,
            screen,
            size_px,
            frame_no: 0,
        }
    }

    /// One frame of `bench`, as RGBA8.
    fn frame(&mut self, bench: &mut Workbench) -> anyhow::Result<Vec<u8>> {
        self.frame_no += 1;
        let input = egui::RawInput {
            screen_rect: Some(self.screen),
            time: Some(f64::from(self.frame_no) / 30.0),
            ..Default::default()
        };
        let output = self.ctx.run_ui(input, |ui| bench.ui(ui));
        paint(&self.ctx, self.state, output, self.size_px)
    }
}

/// Renders frames of `bench` at `size` logical pixels until its jobs are done and the picture
/// is stable, and returns the last one as RGBA8.
pub fn render_frames(
    bench: &mut Workbench,
    state: &egui_wgpu::RenderState,
    size: [u32; 2],
    pixels_per_point: f32,
    timeout: Duration,
    after_load: impl FnOnce(&mut Workbench) -> anyhow::Result<()>,
) -> anyhow::Result<Vec<u8>> {
    let mut frames = Frames::new(state, size, pixels_per_point);
    // Frame 1 lays out and starts jobs; then wait; a few more frames settle layout and picks.
    frames.frame(bench)?;
    if !bench.wait_for_jobs(timeout) {
        bail!(
            "the computation did not finish within {} s",
            timeout.as_secs()
        );
    }
    after_load(bench)?;
    let mut last = None;
    for _ in 0..5 {
        last = Some(frames.frame(bench)?);
    }
    last.context("no frame rendered")
}

/// Renders a replay of the loaded recording: `frames` frames evenly spaced over its duration,
/// each as RGBA8 at `size` logical pixels. `progress(done, total)` is told after each frame;
/// returning false stops the replay with an error ("cancelled").
#[allow(clippy::too_many_arguments)]
pub fn render_replay(
    bench: &mut Workbench,
    state: &egui_wgpu::RenderState,
    size: [u32; 2],
    pixels_per_point: f32,
    timeout: Duration,
    frames: usize,
    after_load: impl FnOnce(&mut Workbench) -> anyhow::Result<()>,
    progress: &dyn Fn(usize, usize) -> bool,
) -> anyhow::Result<Vec<Vec<u8>>> {
    let mut renderer = Frames::new(state, size, pixels_per_point);
    renderer.frame(bench)?;
    if !bench.wait_for_jobs(timeout) {
        bail!(
            "the computation did not finish within {} s",
            timeout.as_secs()
        );
    }
    after_load(bench)?;
    let end = match bench
        .hand
        .as_ref()
        .filter(|h| h.playback.recording.is_some())
    {
        Some(hand) => hand.duration_s(),
        None => bail!("no recording to replay: give one with --recording"),
    };
    let frames = frames.max(2);
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        if let Some(hand) = bench.hand.as_mut() {
            hand.playback.playing = false;
            hand.playback.time_s = end * i as f64 / (frames - 1) as f64;
        }
        // Two passes: the first lays out (and lets background work land), the second is kept.
        renderer.frame(bench)?;
        bench.wait_for_jobs(timeout);
        out.push(renderer.frame(bench)?);
        if !progress(i + 1, frames) {
            bail!("cancelled");
        }
    }
    Ok(out)
}

/// Writes replay frames: the GIF (frame delay from the recording's duration, at least 20 ms)
/// and, if given, `frame_0000.png`, … in `frames_dir`. `size` is in physical pixels.
pub fn write_replay(
    frames: &[Vec<u8>],
    size: [u32; 2],
    duration_s: f64,
    gif: &Path,
    frames_dir: Option<&Path>,
) -> anyhow::Result<()> {
    let delay_ms = ((duration_s * 1000.0) / frames.len().saturating_sub(1).max(1) as f64)
        .round()
        .max(20.0) as u32;
    if let Some(dir) = frames_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (i, rgba) in frames.iter().enumerate() {
            let path = dir.join(format!("frame_{i:04}.png"));
            save_rgba_png(rgba, size, &path).map_err(anyhow::Error::msg)?;
        }
    }
    save_gif(frames, size, delay_ms, gif).map_err(anyhow::Error::msg)
}

/// Writes frames as an animated GIF (looping), `delay_ms` per frame, atomically.
pub fn save_gif(
    frames: &[Vec<u8>],
    size: [u32; 2],
    delay_ms: u32,
    path: &Path,
) -> Result<(), String> {
    let mut bytes = Vec::new();
    {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 10);
        encoder
            .set_repeat(image::codecs::gif::Repeat::Infinite)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        for rgba in frames {
            let buffer = image::RgbaImage::from_raw(size[0], size[1], rgba.clone())
                .ok_or_else(|| format!("{}: a frame has the wrong size", path.display()))?;
            let delay = image::Delay::from_numer_denom_ms(delay_ms, 1);
            encoder
                .encode_frame(image::Frame::from_parts(buffer, 0, 0, delay))
                .map_err(|e| format!("{}: cannot encode GIF: {e}", path.display()))?;
        }
    }
    tactile_core::io::atomic::write(path, &bytes).map_err(|e| e.to_string())
}

fn paint(
    ctx: &egui::Context,
    state: &egui_wgpu::RenderState,
    mut output: egui::FullOutput,
    size_px: [u32; 2],
) -> anyhow::Result<Vec<u8>> {
    let device = &state.device;
    let queue = &state.queue;
    let mut renderer = state.renderer.write();
    for (id, deltas) in output.textures_delta.set.drain() {
        for delta in &deltas {
            renderer.update_texture(device, queue, id, delta);
        }
    }
    let shapes = std::mem::take(&mut output.shapes);
    let jobs = ctx.tessellate(shapes, output.pixels_per_point);
    let screen = egui_wgpu::ScreenDescriptor {
        size_in_pixels: size_px,
        pixels_per_point: output.pixels_per_point,
    };
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("headless frame"),
    });
    let user_buffers = renderer.update_buffers(device, queue, &mut encoder, &jobs, &screen);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("headless frame"),
        size: wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: state.target_format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
    {
        let mut pass = encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("headless egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            })
            .forget_lifetime();
        renderer.render(&mut pass, &jobs, &screen);
    }
    let row_bytes = (size_px[0] * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("headless readback"),
        size: u64::from(row_bytes) * u64::from(size_px[1]),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_bytes),
                rows_per_image: Some(size_px[1]),
            },
        },
        wgpu::Extent3d {
            width: size_px[0],
            height: size_px[1],
            depth_or_array_layers: 1,
        },
    );
    queue.submit(
        user_buffers
            .into_iter()
            .chain(std::iter::once(encoder.finish())),
    );
    for id in output.textures_delta.free.drain() {
        renderer.free_texture(&id);
    }
    drop(renderer);
    let (sender, receiver) = std::sync::mpsc::channel();
    readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(Duration::from_secs(60)),
        })
        .map_err(|e| anyhow::anyhow!("GPU did not finish: {e}"))?;
    receiver
        .recv()
        .context("readback lost")?
        .map_err(|e| anyhow::anyhow!("readback failed: {e}"))?;
    let mapped = readback
        .slice(..)
        .get_mapped_range()
        .map_err(|e| anyhow::anyhow!("readback: {e:?}"))?;
    let bgra = matches!(
        state.target_format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut rgba = Vec::with_capacity((size_px[0] * size_px[1] * 4) as usize);
    for row in mapped.chunks(row_bytes as usize).take(size_px[1] as usize) {
        for px in row[..(size_px[0] * 4) as usize].chunks_exact(4) {
            if bgra {
                rgba.extend_from_slice(&[px[2], px[1], px[0], 255]);
            } else {
                rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
            }
        }
    }
    drop(mapped);
    readback.unmap();
    Ok(rgba)
}
