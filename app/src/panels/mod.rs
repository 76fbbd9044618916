//! One file per panel. A panel draws from the workbench's state and sends what the user asks
//! for as [`Command`]s, applied after the frame ([`crate::Workbench::apply`]); it keeps its own
//! widgets' state (text fields, open forms) in [`PanelStates`] and edits the parameters through
//! [`Context::settings`], a copy applied as one command. Panels do not compute.

pub mod annotate;
pub mod dataset;
pub mod errors;
pub mod gizmo;
pub mod hand;
pub mod histograms;
pub mod import;
pub mod inspector;
pub mod menu;
pub mod numeric;
pub mod params;
pub mod status;
pub mod view;

use crate::app::Workbench;
use crate::command::{Command, Commands};
use crate::settings::Settings;

/// What a panel gets each frame.
pub struct Context<'a> {
    /// The workbench, to read.
    pub bench: &'a Workbench,
    /// The parameters and view options, to edit: a copy, applied after the frame when changed.
    pub settings: &'a mut Settings,
    /// Where what the user asks for goes.
    pub commands: &'a mut Commands,
}

impl Context<'_> {
    /// Sends `command`, applied after the frame.
    pub fn send(&mut self, command: Command) {
        self.commands.send(command);
    }
}

/// The panels' own state, kept between frames.
#[derive(Default)]
pub struct PanelStates {
    /// The top bar's text fields.
    pub menu: menu::MenuState,
    /// The RGB-D import form, while open.
    pub import: Option<import::ImportForm>,
    /// The hand panel's fields.
    pub hand: hand::HandPanel,
    /// The 3D view's picks, drags and caches.
    pub view: view::ViewState,
    /// The annotation tools and the stroke in progress.
    pub annotate: annotate::AnnotateState,
    /// The inspector's tactile-image textures.
    pub readouts: hand::ReadoutCache,
}
