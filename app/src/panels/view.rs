//! The 3D view: camera input, picking requests, line overlays and the paint callback.

use std::sync::{Arc, Mutex};

use eframe::egui_wgpu;
use glam::{Vec2, Vec3};

use super::Context;
use super::annotate::AnnotateState;
use crate::command::{Command, Commands, HandCommand};
use crate::document::Document;
use crate::hand_view::HandMeshCache;
use crate::settings::Settings;
use crate::theme;
use crate::viewport::{
    FrameRequest, LineSet, LineVertex, OrbitCamera, PickRequest, PickSlot, StandardView,
    ViewportCallback, lines,
};

/// Most normal glyphs drawn (a regular subsample of the kept points).
const MAX_GLYPHS: usize = 5_000;

/// Transient state of the view (not persisted).
#[derive(Default)]
pub struct ViewState {
    /// Where the renderer delivers picks.
    pub pick_slot: Arc<Mutex<PickSlot>>,
    /// Serial of the last pick request.
    pub pick_serial: u64,
    /// Point under the cursor.
    pub hovered: Option<u32>,
    /// Point pinned by a click.
    pub selected: Option<u32>,
    /// Where the view was drawn last frame (screen points).
    pub view_rect: Option<egui::Rect>,
    last_hover_px: Option<egui::Pos2>,
    /// The wrist gizmo's drag in progress.
    pub gizmo_drag: Option<super::gizmo::Drag>,
    lines: Option<(u64, LineSet)>,
    lines_generation: u64,
    /// The hand's triangles, rebuilt when its pose changes.
    pub hand_mesh: HandMeshCache,
}

impl ViewState {
    /// The point the inspector shows: the pinned one, else the hovered one.
    pub fn shown_point(&self) -> Option<u32> {
        self.selected.or(self.hovered)
    }

    /// Forgets picks (when the active cloud changes).
    pub fn clear_pick(&mut self) {
        self.hovered = None;
        self.selected = None;
        self.last_hover_px = None;
    }
}

/// Shows the view in the remaining space.
pub fn show(
    ui: &mut egui::Ui,
    cx: &mut Context<'_>,
    view: &mut ViewState,
    annotate: &mut AnnotateState,
) {
    let bench = cx.bench;
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    view.view_rect = Some(rect);
    let Some(doc) = bench.active_document() else {
        let text = if !bench.jobs.runs(crate::jobs::JobKind::LoadCloud) {
            "Drop a .pcd or .ply file here, type a path above, or use File ▸ Open"
        } else {
            "Loading…"
        };
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            text,
            egui::FontId::proportional(16.0),
            ui.visuals().weak_text_color(),
        );
        return;
    };
    if rect.width() < 2.0 || rect.height() < 2.0 {
        return;
    }
    let aspect = rect.width() / rect.height();
    let bounds = doc.cloud.bounds();
    // The camera is edited as a copy and sent back when it moved.
    let mut camera = doc.camera;
    if doc.needs_fit
        && let Some(b) = bounds
    {
        camera.fit(b.min, b.max, aspect);
    }
    let mut wrist = bench.hand.as_ref().map(|h| h.posing.wrist);
    let gizmo_owns_pointer = match (bench.hand.as_ref(), wrist.as_mut()) {
        (Some(hand), Some(wrist)) => super::gizmo::interact(
            ui,
            &response,
            rect,
            &camera,
            hand,
            wrist,
            &mut view.gizmo_drag,
        ),
        _ => false,
    };
    let annotating = !gizmo_owns_pointer
        && annotate.tool != super::annotate::Tool::Off
        && bench.dataset.is_some()
        && bench.active_is_dataset_view();
    // Drawn after the scene, so that the outline and the brush show over the points.
    let annotation_overlay = if annotating {
        annotate_input(ui, &response, rect, doc, &mut camera, annotate, cx.commands)
    } else {
        Vec::new()
    };
    if !gizmo_owns_pointer && !annotating {
        camera_input(ui, &response, rect, &mut camera, bounds);
    }
    picking(ui, &response, rect, view);

    let mut meshes = None;
    let mut markers = Vec::new();
    if let Some(hand) = bench.hand.as_ref().filter(|h| h.display.visible) {
        meshes = Some(view.hand_mesh.get(hand));
        for c in hand
            .contacts
            .found
            .iter()
            .filter(|c| c.contact.time_s <= hand.playback.time_s + 1e-9)
        {
            markers.push((
                c.contact.tip.clone(),
                hand.tip_colour(&c.contact.tip),
                c.contact.point_cloud.map(|v| v as f32),
            ));
        }
    }
    let lines = overlay_lines(view, doc, &bench.settings, &markers);
    let ppp = ui.ctx().pixels_per_point();
    let size_px = [
        (rect.width() * ppp).round() as u32,
        (rect.height() * ppp).round() as u32,
    ];
    let pick = view
        .last_hover_px
        .filter(|_| response.hovered() && !response.dragged())
        .map(|pos| {
            let local = (pos - rect.min) * ppp;
            PickRequest {
                serial: view.pick_serial,
                x_px: local.x.max(0.0) as u32,
                y_px: local.y.max(0.0) as u32,
            }
        });
    let request = FrameRequest {
        view_proj: camera.view_projection(aspect),
        eye_m: camera.eye(),
        size_px,
        point_size_px: bench.settings.point_size_px * ppp,
        background: theme::BACKGROUND,
        positions: Some(doc.positions.clone()),
        colours: doc.colours.as_ref().map(|(c, _)| c.clone()),
        lines: Some(lines),
        meshes,
        pick,
        pick_slot: view.pick_slot.clone(),
        eye_dome: bench.settings.eye_dome_lighting.then(|| {
            let (near_m, far_m) = camera.clip_planes_m();
            crate::viewport::EyeDome {
                near_m,
                far_m,
                radius_px: 1.5 * ppp,
                strength: 1.0,
            }
        }),
    };
    ui.painter().add(egui_wgpu::Callback::new_paint_callback(
        rect,
        ViewportCallback(request),
    ));
    axis_triad(ui, rect, &camera);
    if let Some(hand) = bench.hand.as_ref() {
        super::gizmo::paint_over(ui, &response, rect, &camera, hand, view.gizmo_drag);
    }
    for (tip, colour, p) in &markers {
        if let Some(px) =
            camera.project(Vec3::from(*p), glam::Vec2::new(rect.width(), rect.height()))
        {
            let at = rect.min + egui::vec2(px.x, px.y) + egui::vec2(8.0, -8.0);
            let [r, g, b, _] = *colour;
            ui.painter_at(rect).text(
                at,
                egui::Align2::LEFT_BOTTOM,
                tip,
                egui::FontId::proportional(13.0),
                egui::Color32::from_rgb(r, g, b),
            );
        }
    }
    ui.painter_at(rect).extend(annotation_overlay);
    // After the callback, so that the buttons paint over the scene; never in exports, which
    // show the scene alone.
    if bench.chrome {
        toolbar(ui, rect, &mut camera, bounds);
    }
    if camera != doc.camera || doc.needs_fit {
        cx.send(Command::Camera {
            document: doc.id,
            camera,
        });
    }
    if let (Some(before), Some(after)) = (bench.hand.as_ref().map(|h| h.posing.wrist), wrist)
        && before != after
    {
        cx.send(Command::Hand(HandCommand::Wrist(after)));
    }
}

/// Brush and lasso strokes on the dataset view shown (primary button; the others still pan
/// and the wheel still zooms). The points hit are sent as [`Command::Mark`].
fn annotate_input(
    ui: &egui::Ui,
    response: &egui::Response,
    rect: egui::Rect,
    doc: &Document,
    camera: &mut OrbitCamera,
    state: &mut AnnotateState,
    commands: &mut Commands,
) -> Vec<egui::Shape> {
    use super::annotate::{Tool, brush_hits, lasso_hits};
    let mut overlay = Vec::new();
    let stroke = egui::Stroke::new(1.5, theme::ANNOTATION_OUTLINE);
    let pointer = ui.input(|i| i.pointer.interact_pos());
    let primary = response.dragged_by(egui::PointerButton::Primary);
    let cloud_points = doc.cloud.len();
    match state.tool {
        Tool::Off => {}
        Tool::Brush => {
            let pos = pointer.filter(|_| primary || response.clicked());
            if let Some(p) = pos {
                let points = brush_hits(camera, rect, doc.cloud.positions(), p, state.brush_px);
                commands.send(Command::Mark {
                    points,
                    value: state.value,
                    cloud_points,
                    extend: state.stroking,
                });
                state.stroking = primary;
            } else {
                state.stroking = false;
            }
            if let Some(p) = response.hover_pos().or(pos) {
                overlay.push(egui::Shape::circle_stroke(p, state.brush_px, stroke));
                ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
            }
        }
        Tool::Lasso => {
            if primary && let Some(p) = pointer {
                // The outline starts where the button went down, not where the drag was
                // recognised.
                if state.lasso.is_empty()
                    && let Some(origin) = ui.input(|i| i.pointer.press_origin())
                {
                    state.lasso.push(origin);
                }
                if state.lasso.last().is_none_or(|l| l.distance(p) > 2.0) {
                    state.lasso.push(p);
                }
            } else if !state.lasso.is_empty() {
                let points = lasso_hits(camera, rect, doc.cloud.positions(), &state.lasso);
                commands.send(Command::Mark {
                    points,
                    value: state.value,
                    cloud_points,
                    extend: false,
                });
                state.lasso.clear();
            }
            if state.lasso.len() > 1 {
                let mut outline = state.lasso.clone();
                outline.push(state.lasso[0]);
                overlay.push(egui::Shape::line(outline, stroke));
            }
            if response.hovered() {
                ui.ctx().set_cursor_icon(egui::CursorIcon::Crosshair);
            }
        }
    }
    // Pan and zoom stay available.
    let delta = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
    {
        camera.pan(Vec2::new(delta.x, delta.y), rect.height());
    }
    overlay
}

fn camera_input(
    ui: &egui::Ui,
    response: &egui::Response,
    rect: egui::Rect,
    camera: &mut OrbitCamera,
    bounds: Option<tactile_core::Aabb>,
) {
    let delta = response.drag_delta();
    let delta = Vec2::new(delta.x, delta.y);
    let shift = ui.input(|i| i.modifiers.shift);
    if response.dragged_by(egui::PointerButton::Primary) && !shift {
        camera.orbit(delta);
    } else if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
        || (response.dragged_by(egui::PointerButton::Primary) && shift)
    {
        camera.pan(delta, rect.height());
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0
            && let Some(pos) = response.hover_pos()
        {
            let ndc = Vec2::new(
                (pos.x - rect.min.x) / rect.width() * 2.0 - 1.0,
                1.0 - (pos.y - rect.min.y) / rect.height() * 2.0,
            );
            camera.zoom_to((-scroll * 0.002).exp(), ndc, rect.width() / rect.height());
        }
    }
    let typing = ui.ctx().memory(|m| m.focused().is_some());
    if !typing
        && ui.input(|i| i.key_pressed(egui::Key::F))
        && let Some(b) = bounds
    {
        camera.fit(b.min, b.max, rect.width() / rect.height());
    }
}

fn toolbar(
    ui: &mut egui::Ui,
    rect: egui::Rect,
    camera: &mut OrbitCamera,
    bounds: Option<tactile_core::Aabb>,
) {
    let bar = egui::Rect::from_min_size(rect.min + egui::vec2(8.0, 8.0), egui::vec2(260.0, 24.0));
    ui.scope_builder(egui::UiBuilder::new().max_rect(bar), |ui| {
        ui.horizontal(|ui| {
            if ui.button("Fit (F)").clicked()
                && let Some(b) = bounds
            {
                camera.fit(b.min, b.max, rect.width() / rect.height());
            }
            for (label, view) in [
                ("Front", StandardView::Front),
                ("Top", StandardView::Top),
                ("Side", StandardView::Side),
            ] {
                if ui.button(label).clicked() {
                    camera.set_view(view);
                }
            }
        });
    });
}

fn picking(ui: &egui::Ui, response: &egui::Response, rect: egui::Rect, view: &mut ViewState) {
    if let Some(pos) = response.hover_pos() {
        if !response.dragged() && view.last_hover_px != Some(pos) && rect.contains(pos) {
            view.last_hover_px = Some(pos);
            view.pick_serial += 1;
        }
    } else {
        view.last_hover_px = None;
        view.hovered = None;
    }
    let latest = view.pick_slot.lock().ok().and_then(|s| s.latest);
    if let Some(result) = latest {
        if response.hover_pos().is_some() {
            view.hovered = result.index;
        }
        if result.serial < view.pick_serial {
            ui.ctx().request_repaint();
        }
    } else if view.pick_serial > 0 {
        ui.ctx().request_repaint();
    }
    if response.clicked() {
        view.selected = view.hovered;
    }
    // Esc unpins, unless it is closing a menu or leaving a text field.
    let typing = ui.ctx().memory(|m| m.focused().is_some());
    if !typing && ui.input(|i| i.key_pressed(egui::Key::Escape)) {
        view.selected = None;
    }
}

/// Grid, axes, normal glyphs, the picked point's sphere and contact markers, rebuilt only when one
/// of them changes.
fn overlay_lines(
    view: &mut ViewState,
    doc: &Document,
    settings: &Settings,
    markers: &[(String, [u8; 4], [f32; 3])],
) -> LineSet {
    let shown = view.shown_point();
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        doc.id.hash(&mut h);
        doc.computed_generation.hash(&mut h);
        settings.show_grid.hash(&mut h);
        settings.show_normals.hash(&mut h);
        shown.hash(&mut h);
        for (tip, colour, p) in markers {
            (tip, colour).hash(&mut h);
            p.map(f32::to_bits).hash(&mut h);
        }
        h.finish()
    };
    if let Some((k, set)) = &view.lines
        && *k == key
    {
        return set.clone();
    }
    let mut out: Vec<LineVertex> = Vec::new();
    if settings.show_grid
        && let Some(b) = doc.cloud.bounds()
    {
        grid(&mut out, b);
    }
    if let Some(computed) = &doc.computed {
        if settings.show_normals {
            let f = &computed.features;
            let step = f.len().div_ceil(MAX_GLYPHS).max(1);
            let length = (computed.key.radius_m * 0.5) as f32;
            for j in (0..f.len()).step_by(step) {
                if f.degenerate[j] {
                    continue;
                }
                let i = computed.kept_indices.as_ref().map_or(j, |k| k[j] as usize);
                let p = Vec3::from(doc.cloud.positions()[i]);
                let n = Vec3::from(f.normals[j]);
                lines::push_segment(
                    &mut out,
                    p.to_array(),
                    (p + n * length).to_array(),
                    theme::NORMALS,
                );
            }
        }
        if let Some(i) = shown
            && let Some(p) = doc.cloud.positions().get(i as usize)
        {
            lines::push_sphere(&mut out, *p, computed.key.radius_m as f32, theme::SPHERE);
        }
    }
    for (_, colour, p) in markers {
        let colour = *colour;
        lines::push_sphere(&mut out, *p, 0.004, colour);
    }
    view.lines_generation += 1;
    let set = LineSet {
        generation: view.lines_generation,
        vertices: out.into(),
    };
    view.lines = Some((key, set.clone()));
    set
}

/// A ground grid under the cloud (at its lowest Y) and the frame's axes at the origin.
fn grid(out: &mut Vec<LineVertex>, b: tactile_core::Aabb) {
    let size = b.size();
    let span = size[0].max(size[2]).max(1e-3);
    let step = nice_step(span / 8.0);
    let x0 = (b.min[0] / step).floor() * step - step;
    let x1 = (b.max[0] / step).ceil() * step + step;
    let z0 = (b.min[2] / step).floor() * step - step;
    let z1 = (b.max[2] / step).ceil() * step + step;
    let y = b.min[1];
    let nx = ((x1 - x0) / step).round() as i32;
    let nz = ((z1 - z0) / step).round() as i32;
    for k in 0..=nx {
        let x = x0 + k as f32 * step;
        lines::push_segment(out, [x, y, z0], [x, y, z1], theme::GRID);
    }
    for k in 0..=nz {
        let z = z0 + k as f32 * step;
        lines::push_segment(out, [x0, y, z], [x1, y, z], theme::GRID);
    }
    let length = step * 2.0;
    for a in 0..3 {
        let mut end = [0.0; 3];
        end[a] = length;
        lines::push_segment(out, [0.0; 3], end, theme::AXES[a]);
    }
}

/// 1, 2 or 5 times a power of ten, at least `x`.
fn nice_step(x: f32) -> f32 {
    let p = 10f32.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= x)
        .unwrap_or(10.0 * p)
}

/// The frame's axes as seen from the camera, in the lower left corner.
fn axis_triad(ui: &egui::Ui, rect: egui::Rect, camera: &OrbitCamera) {
    let centre = egui::pos2(rect.min.x + 44.0, rect.max.y - 44.0);
    let view = camera.view();
    let painter = ui.painter_at(rect);
    for (a, name) in ["X", "Y", "Z"].iter().enumerate() {
        let mut axis = Vec3::ZERO;
        axis[a] = 1.0;
        let v = view.transform_vector3(axis);
        let tip = centre + egui::vec2(v.x, -v.y) * 30.0;
        let [r, g, b, _] = theme::AXES[a];
        let colour = egui::Color32::from_rgb(r, g, b);
        painter.line_segment([centre, tip], egui::Stroke::new(2.0, colour));
        painter.text(
            tip,
            egui::Align2::CENTER_CENTER,
            *name,
            egui::FontId::proportional(12.0),
            colour,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::nice_step;

    #[test]
    fn grid_steps_are_round_numbers() {
        for (x, step) in [
            (0.03, 0.05),
            (0.011, 0.02),
            (0.1, 0.1),
            (3.0, 5.0),
            (0.0004, 0.0005),
        ] {
            let got = nice_step(x);
            assert!(
                (got - step).abs() < step * 1e-5,
                "{x} → {got}, expected {step}"
            );
        }
    }
}
