//! The harness every kittest test file builds: the whole workbench on wgpu (lavapipe in CI).
#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]

use std::time::Duration;

pub mod window;

use egui_kittest::Harness;
use tactile_workbench::Workbench;
use tactile_workbench::settings::Settings;

/// Window size of the tests.
pub const SIZE: egui::Vec2 = egui::vec2(1280.0, 800.0);

/// A workbench set up by `open`, in a harness with its wgpu render state, settled.
pub fn harness(
    open: impl FnOnce(&mut Workbench),
    render_every_step: bool,
) -> (Harness<'static, Workbench>, eframe::egui_wgpu::RenderState) {
    let render_state = egui_kittest::wgpu::create_render_state(
        egui_kittest::wgpu::default_wgpu_setup(),
        eframe::egui_wgpu::RendererOptions::PREDICTABLE,
    );
    tactile_workbench::viewport::install(&render_state);
    let mut bench = Workbench::new(Settings::default(), "test adapter".to_owned());
    open(&mut bench);
    let mut harness = Harness::builder()
        .with_size(SIZE)
        .with_render_cursor(false)
        .with_render_every_step(render_every_step)
        .renderer(egui_kittest::wgpu::WgpuTestRenderer::from_render_state(
            render_state.clone(),
        ))
        .build_ui_state(|ui, bench: &mut Workbench| bench.ui(ui), bench);
    settle(&mut harness);
    (harness, render_state)
}

/// Lets background jobs finish and the UI catch up.
pub fn settle(harness: &mut Harness<'static, Workbench>) {
    for _ in 0..3 {
        harness.step();
        assert!(
            harness.state_mut().wait_for_jobs(Duration::from_secs(300)),
            "jobs did not finish"
        );
    }
    harness.run_steps(3);
}
