//! GPU picking: the point under the cursor is read from an id target (instance index + 1).
//!
//! A small window around the cursor is copied into a staging buffer during one frame, mapped
//! during the next (after egui has submitted the copy), and the nearest non-empty texel wins. The
//! result arrives one or two frames after the request, at a cost independent of the point count.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use eframe::wgpu;

/// Half-width of the window searched around the cursor, in physical pixels.
pub const PICK_RADIUS_PX: u32 = 6;
const WINDOW: u32 = 2 * PICK_RADIUS_PX + 1;
/// wgpu requires copy rows to be 256-byte aligned.
const ROW_BYTES: u32 = 256;

/// A request to pick at a pixel of the viewport.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PickRequest {
    /// Increases with every request; results carry it back.
    pub serial: u64,
    /// Pixel, origin top left of the viewport.
    pub x_px: u32,
    /// Pixel, origin top left of the viewport.
    pub y_px: u32,
}

/// The answer to a [`PickRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PickResult {
    /// The request answered.
    pub serial: u64,
    /// Index of the point nearest the cursor within the pick radius (`PICK_RADIUS_PX`), if any.
    pub index: Option<u32>,
}

/// Where the renderer leaves pick results for the UI.
#[derive(Debug, Default)]
pub struct PickSlot {
    /// Latest result.
    pub latest: Option<PickResult>,
}

enum State {
    Idle,
    /// The copy is recorded in this frame's encoder; map it next frame.
    Copied {
        serial: u64,
        offset: [u32; 2],
        size: [u32; 2],
    },
    Mapping {
        serial: u64,
        offset: [u32; 2],
        size: [u32; 2],
        ready: Arc<AtomicBool>,
    },
}

/// Staging buffer and state machine for picking.
pub(super) struct Picker {
    staging: wgpu::Buffer,
    state: State,
    pending: Option<PickRequest>,
    /// Serial of the newest request started; repeats of it are ignored.
    last_started: u64,
}

impl Picker {
    pub(super) fn new(device: &wgpu::Device) -> Self {
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pick staging"),
            size: u64::from(ROW_BYTES * WINDOW),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Picker {
            staging,
            state: State::Idle,
            pending: None,
            last_started: 0,
        }
    }

    /// Remembers the newest request (older ones that were never started are dropped).
    pub(super) fn request(&mut self, request: Option<PickRequest>) {
        if let Some(r) = request
            && r.serial > self.last_started
            && self.pending.is_none_or(|p| p.serial < r.serial)
        {
            self.pending = Some(r);
        }
    }

    /// Advances mapping of an earlier copy and publishes its result.
    pub(super) fn advance(&mut self, device: &wgpu::Device, slot: &Mutex<PickSlot>) {
        match std::mem::replace(&mut self.state, State::Idle) {
            State::Idle => {}
            State::Copied {
                serial,
                offset,
                size,
            } => {
                let ready = Arc::new(AtomicBool::new(false));
                let flag = ready.clone();
                self.staging
                    .slice(..)
                    .map_async(wgpu::MapMode::Read, move |r| {
                        // An error leaves the flag down and the next request retries.
                        if r.is_ok() {
                            flag.store(true, Ordering::Release);
                        }
                    });
                let _ = device.poll(wgpu::PollType::Poll);
                self.state = State::Mapping {
                    serial,
                    offset,
                    size,
                    ready,
                };
                self.try_finish(slot);
            }
            mapping @ State::Mapping { .. } => {
                let _ = device.poll(wgpu::PollType::Poll);
                self.state = mapping;
                self.try_finish(slot);
            }
        }
    }

    fn try_finish(&mut self, slot: &Mutex<PickSlot>) {
        let State::Mapping {
            serial,
            offset,
            size,
            ready,
        } = &self.state
        else {
            return;
        };
        if !ready.load(Ordering::Acquire) {
            return;
        }
        let index = match self.staging.slice(..).get_mapped_range() {
            Ok(view) => nearest_id(&view, *offset, *size),
            Err(_) => None,
        };
        self.staging.unmap();
        if let Ok(mut slot) = slot.lock() {
            slot.latest = Some(PickResult {
                serial: *serial,
                index,
            });
        }
        self.state = State::Idle;
    }

    /// Records the copy for the pending request, if the staging buffer is free.
    pub(super) fn record_copy(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        id_target: &wgpu::Texture,
        target_size: [u32; 2],
    ) {
        if !matches!(self.state, State::Idle) {
            return;
        }
        let Some(request) = self.pending.take() else {
            return;
        };
        self.last_started = request.serial;
        if request.x_px >= target_size[0] || request.y_px >= target_size[1] {
            return;
        }
        let x0 = request.x_px.saturating_sub(PICK_RADIUS_PX);
        let y0 = request.y_px.saturating_sub(PICK_RADIUS_PX);
        let w = (request.x_px + PICK_RADIUS_PX + 1).min(target_size[0]) - x0;
        let h = (request.y_px + PICK_RADIUS_PX + 1).min(target_size[1]) - y0;
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: id_target,
                mip_level: 0,
                origin: wgpu::Origin3d { x: x0, y: y0, z: 0 },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.staging,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(ROW_BYTES),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        // Where the cursor sits inside the copied window.
        let offset = [request.x_px - x0, request.y_px - y0];
        self.state = State::Copied {
            serial: request.serial,
            offset,
            size: [w, h],
        };
    }

    /// True while a request is waiting for its result.
    pub(super) fn busy(&self) -> bool {
        self.pending.is_some() || !matches!(self.state, State::Idle)
    }
}

/// The id nearest the cursor in a copied window of u32 texels (0 = nothing).
fn nearest_id(bytes: &[u8], cursor: [u32; 2], size: [u32; 2]) -> Option<u32> {
    let mut best: Option<(u32, u32)> = None;
    for y in 0..size[1] {
        for x in 0..size[0] {
            let at = (y * ROW_BYTES + x * 4) as usize;
            let Some(texel) = bytes.get(at..at + 4) else {
                continue;
            };
            let id = u32::from_le_bytes([texel[0], texel[1], texel[2], texel[3]]);
            if id == 0 {
                continue;
            }
            let d2 = x.abs_diff(cursor[0]).pow(2) + y.abs_diff(cursor[1]).pow(2);
            if d2 <= PICK_RADIUS_PX * PICK_RADIUS_PX && best.is_none_or(|(bd, _)| d2 < bd) {
                best = Some((d2, id - 1));
            }
        }
    }
    best.map(|(_, index)| index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_non_empty_texel_wins() {
        let mut bytes = vec![0u8; (ROW_BYTES * WINDOW) as usize];
        let mut put = |x: u32, y: u32, id: u32| {
            let at = (y * ROW_BYTES + x * 4) as usize;
            bytes[at..at + 4].copy_from_slice(&id.to_le_bytes());
        };
        put(0, 0, 100); // corner: outside the round window
        put(8, 6, 8); // 2 px right of the cursor
        put(6, 9, 5); // 3 px below
        let window = [WINDOW, WINDOW];
        assert_eq!(nearest_id(&bytes, [6, 6], window), Some(7));
        assert_eq!(nearest_id(&vec![0u8; bytes.len()], [6, 6], window), None);
    }
}
