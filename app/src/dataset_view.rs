//! A dataset open in the workbench: its manifest being edited, the objects' annotations, the
//! browser's filters and selection, undo/redo of annotation strokes, autosave and recovery.
//!
//! Nothing is written to the dataset until *Save* (manifest and annotations, atomically).
//! Meanwhile unsaved work is autosaved every few seconds to `.workbench-recovery.json` in the
//! dataset folder; opening a dataset that has one offers to recover it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use tactile_core::dataset::manifest::view_name;
use tactile_core::dataset::{Annotations, Manifest, Override, Preset, Status, ViewOverrides};

/// The recovery file's name in the dataset folder.
pub const RECOVERY_NAME: &str = ".workbench-recovery.json";

/// How often unsaved work is autosaved.
pub const AUTOSAVE_EVERY: Duration = Duration::from_secs(5);

/// One annotation stroke: the points it changed, with their overrides before and after.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    /// Object id.
    pub object: String,
    /// View name.
    pub view: String,
    /// (point, before, after).
    pub changes: Vec<(u32, Option<Override>, Option<Override>)>,
}

/// What the browser shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Filter {
    /// Material, or any.
    pub material: Option<String>,
    /// Shape, or any.
    pub shape: Option<String>,
    /// Finger count, or any.
    pub finger_count: Option<u8>,
    /// Status, or any.
    pub status: Option<Status>,
}

impl Filter {
    /// True when `object` passes.
    pub fn accepts(&self, object: &tactile_core::dataset::Object) -> bool {
        self.material.as_ref().is_none_or(|m| &object.material == m)
            && self.shape.as_ref().is_none_or(|s| &object.shape == s)
            && self
                .finger_count
                .is_none_or(|n| object.finger_count == Some(n))
            && self.status.is_none_or(|s| object.status == s)
    }
}

/// What the recovery file holds.
#[derive(serde::Serialize, serde::Deserialize)]
struct Recovery {
    manifest_toml: String,
    annotations: BTreeMap<String, Annotations>,
    saved_at: String,
}

/// An open dataset.
pub struct DatasetState {
    /// The folder.
    pub dir: PathBuf,
    /// The manifest as edited.
    pub manifest: Manifest,
    /// The manifest as last saved (or loaded).
    saved_manifest: Manifest,
    /// Annotations as edited, by object id (loaded when an object is first shown).
    pub annotations: BTreeMap<String, Annotations>,
    /// Annotations as last saved.
    saved_annotations: BTreeMap<String, Annotations>,
    /// The object shown (index into the manifest).
    pub current: Option<usize>,
    /// The view shown.
    pub view: usize,
    /// Objects ticked for "apply preset".
    pub checked: BTreeSet<usize>,
    /// Browser filter.
    pub filter: Filter,
    /// Annotation strokes that can be undone, newest last.
    pub undo: Vec<Stroke>,
    /// Undone strokes that can be redone, newest last.
    pub redo: Vec<Stroke>,
    /// Changes whenever any override does (colour caches).
    pub overrides_generation: u64,
    /// Changes whenever a point is excluded or re-included (feature computation, which leaves
    /// excluded points out).
    pub exclusions_generation: u64,
    /// A recovery file found on open, waiting for the user's choice.
    pub recovery_offer: Option<String>,
    /// Changes whenever the manifest is edited (see [`DatasetState::edited`]).
    manifest_edits: u64,
    /// [`DatasetState::dirty`]'s answer and the (manifest, overrides) generations it is for:
    /// the full comparison runs once per change, not once per frame.
    dirty_cache: std::cell::Cell<Option<((u64, u64), bool)>>,
    last_autosave: Instant,
}

impl DatasetState {
    /// Opens the dataset in `dir` (its manifest must exist).
    pub fn open(dir: &Path) -> Result<DatasetState, String> {
        let manifest = Manifest::load(dir).map_err(|e| e.to_string())?;
        let recovery = dir.join(RECOVERY_NAME);
        let recovery_offer = std::fs::read(&recovery)
            .ok()
            .and_then(|b| serde_json::from_slice::<Recovery>(&b).ok())
            .map(|r| r.saved_at);
        Ok(DatasetState {
            dir: dir.to_path_buf(),
            saved_manifest: manifest.clone(),
            manifest,
            annotations: BTreeMap::new(),
            saved_annotations: BTreeMap::new(),
            current: None,
            view: 0,
            checked: BTreeSet::new(),
            filter: Filter::default(),
            undo: Vec::new(),
            redo: Vec::new(),
            overrides_generation: 0,
            exclusions_generation: 1,
            recovery_offer,
            manifest_edits: 0,
            dirty_cache: std::cell::Cell::new(None),
            last_autosave: Instant::now(),
        })
    }

    /// True when the manifest or annotations differ from what is on disk.
    pub fn dirty(&self) -> bool {
        let key = (self.manifest_edits, self.overrides_generation);
        if let Some((k, dirty)) = self.dirty_cache.get()
            && k == key
        {
            return dirty;
        }
        let dirty =
            self.manifest != self.saved_manifest || self.annotations != self.saved_annotations;
        self.dirty_cache.set(Some((key, dirty)));
        dirty
    }

    /// Records that the manifest was edited in place (the browser's metadata fields).
    pub fn edited(&mut self) {
        self.manifest_edits += 1;
    }

    /// Takes the autosaved work back.
    pub fn recover(&mut self) -> Result<(), String> {
        let path = self.dir.join(RECOVERY_NAME);
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let r: Recovery = serde_json::from_slice(&bytes)
            .map_err(|e| format!("{}: not a recovery file: {e}", path.display()))?;
        self.manifest = Manifest::parse(&r.manifest_toml, &path).map_err(|e| e.to_string())?;
        for (id, a) in r.annotations {
            self.annotations.insert(id, a);
        }
        self.recovery_offer = None;
        self.overrides_generation += 1;
        self.exclusions_generation += 1;
        self.manifest_edits += 1;
        Ok(())
    }

    /// Drops the autosaved work.
    pub fn discard_recovery(&mut self) {
        let _ = std::fs::remove_file(self.dir.join(RECOVERY_NAME));
        self.recovery_offer = None;
    }

    /// Writes the manifest and the changed annotations (atomically), then removes the
    /// recovery file.
    pub fn save(&mut self) -> Result<(), String> {
        self.manifest.save(&self.dir).map_err(|e| e.to_string())?;
        for (id, a) in &self.annotations {
            if self.saved_annotations.get(id) != Some(a) {
                a.save(&self.dir).map_err(|e| e.to_string())?;
            }
        }
        self.saved_manifest = self.manifest.clone();
        self.saved_annotations = self.annotations.clone();
        self.dirty_cache.set(None);
        let _ = std::fs::remove_file(self.dir.join(RECOVERY_NAME));
        Ok(())
    }

    /// Autosaves unsaved work to the recovery file when due; returns an error to report.
    pub fn autosave_if_due(&mut self) -> Result<bool, String> {
        if !self.dirty()
            || self.recovery_offer.is_some()
            || self.last_autosave.elapsed() < AUTOSAVE_EVERY
        {
            return Ok(false);
        }
        self.autosave()?;
        Ok(true)
    }

    /// Writes the recovery file now.
    pub fn autosave(&mut self) -> Result<(), String> {
        self.last_autosave = Instant::now();
        let r = Recovery {
            manifest_toml: self.manifest.to_toml().map_err(|e| e.to_string())?,
            annotations: self
                .annotations
                .iter()
                .filter(|(id, a)| self.saved_annotations.get(*id) != Some(a))
                .map(|(id, a)| (id.clone(), a.clone()))
                .collect(),
            saved_at: tactile_core::dataset::manifest::now_rfc3339(),
        };
        let bytes = serde_json::to_vec(&r).map_err(|e| e.to_string())?;
        tactile_core::io::atomic::write(&self.dir.join(RECOVERY_NAME), &bytes)
            .map_err(|e| e.to_string())
    }

    /// Indices of the objects the filter accepts.
    pub fn visible(&self) -> Vec<usize> {
        (0..self.manifest.objects.len())
            .filter(|&i| self.filter.accepts(&self.manifest.objects[i]))
            .collect()
    }

    /// The next (`step` = 1) or previous (−1) visible object from the current one.
    pub fn step(&self, step: i32) -> Option<usize> {
        let visible = self.visible();
        if visible.is_empty() {
            return None;
        }
        let Some(current) = self.current else {
            return Some(visible[0]);
        };
        match visible.iter().position(|&v| v == current) {
            Some(p) => Some(visible[(p as i32 + step).clamp(0, visible.len() as i32 - 1) as usize]),
            // The current object is filtered out: the nearest visible one in that direction.
            None if step > 0 => visible
                .iter()
                .copied()
                .find(|&v| v > current)
                .or(visible.last().copied()),
            None => visible
                .iter()
                .rev()
                .copied()
                .find(|&v| v < current)
                .or(visible.first().copied()),
        }
    }

    /// The cloud file of the current object's view.
    pub fn current_cloud(&self) -> Option<PathBuf> {
        let o = self.manifest.objects.get(self.current?)?;
        Some(self.dir.join(&o.clouds.get(self.view)?.path))
    }

    /// The preset of the current view.
    pub fn current_preset(&self) -> Option<&Preset> {
        let o = self.manifest.objects.get(self.current?)?;
        (self.view < o.clouds.len()).then(|| o.preset_for(self.view))
    }

    /// Loads the object's annotations if not loaded yet.
    pub fn ensure_annotations(&mut self, object: usize) -> Result<(), String> {
        let Some(o) = self.manifest.objects.get(object) else {
            return Ok(());
        };
        if self.annotations.contains_key(&o.id) {
            return Ok(());
        }
        let a = Annotations::load(&self.dir, &o.id)
            .map_err(|e| e.to_string())?
            .unwrap_or_else(|| Annotations::new(&o.id));
        self.saved_annotations.insert(o.id.clone(), a.clone());
        self.annotations.insert(o.id.clone(), a);
        Ok(())
    }

    /// The overrides of the current view, if it has any annotations loaded.
    pub fn current_overrides(&self) -> Option<&ViewOverrides> {
        let o = self.manifest.objects.get(self.current?)?;
        self.annotations
            .get(&o.id)?
            .views
            .get(&view_name(o, self.view))
    }

    /// Sets `points` of the current view to `value` (a cloud of `cloud_points`) as one
    /// undoable stroke; returns how many changed.
    pub fn mark(&mut self, points: &[u32], value: Option<Override>, cloud_points: usize) -> usize {
        self.mark_stroke(points, value, cloud_points, false)
    }

    /// Like [`DatasetState::mark`]; with `extend`, the changes join the last stroke (a brush
    /// drag is one stroke however many frames it lasts).
    pub fn mark_stroke(
        &mut self,
        points: &[u32],
        value: Option<Override>,
        cloud_points: usize,
        extend: bool,
    ) -> usize {
        let Some(index) = self.current else { return 0 };
        let Some(o) = self.manifest.objects.get(index) else {
            return 0;
        };
        let (id, view) = (o.id.clone(), view_name(o, self.view));
        let Some(a) = self.annotations.get_mut(&id) else {
            return 0;
        };
        if !a.views.contains_key(&view) {
            // A new (empty) view's overrides are a change too.
            self.overrides_generation += 1;
        }
        let v = a
            .views
            .entry(view.clone())
            .or_insert_with(|| ViewOverrides::new(cloud_points));
        let mut changes = Vec::new();
        for &i in points {
            let before = v.get(i);
            if before != value {
                v.set(i, value);
                changes.push((i, before, value));
            }
        }
        let n = changes.len();
        if changes
            .iter()
            .any(|(_, b, a)| *b == Some(Override::Excluded) || *a == Some(Override::Excluded))
        {
            self.exclusions_generation += 1;
        }
        if n > 0 {
            match self.undo.last_mut() {
                Some(last) if extend && last.object == id && last.view == view => {
                    last.changes.extend(changes);
                }
                _ => self.undo.push(Stroke {
                    object: id.clone(),
                    view: view.clone(),
                    changes,
                }),
            }
            // A new stroke ends this view's redo history, not the other views'.
            self.redo.retain(|s| s.object != id || s.view != view);
            self.overrides_generation += 1;
        }
        n
    }

    fn replay(&mut self, stroke: &Stroke, forward: bool) {
        if let Some(v) = self
            .annotations
            .get_mut(&stroke.object)
            .and_then(|a| a.views.get_mut(&stroke.view))
        {
            if stroke
                .changes
                .iter()
                .any(|(_, b, a)| *b == Some(Override::Excluded) || *a == Some(Override::Excluded))
            {
                self.exclusions_generation += 1;
            }
            if forward {
                for &(i, _, after) in &stroke.changes {
                    v.set(i, after);
                }
            } else {
                for &(i, before, _) in stroke.changes.iter().rev() {
                    v.set(i, before);
                }
            }
            self.overrides_generation += 1;
        }
    }

    /// The (object id, view name) shown.
    fn current_view_key(&self) -> Option<(String, String)> {
        let o = self.current.and_then(|i| self.manifest.objects.get(i))?;
        Some((o.id.clone(), view_name(o, self.view)))
    }

    /// Position in `strokes` of the newest stroke made on the view shown.
    fn newest_here(&self, strokes: &[Stroke]) -> Option<usize> {
        let (object, view) = self.current_view_key()?;
        strokes
            .iter()
            .rposition(|s| s.object == object && s.view == view)
    }

    /// Whether the view shown has a stroke to undo.
    pub fn can_undo(&self) -> bool {
        self.newest_here(&self.undo).is_some()
    }

    /// Whether the view shown has an undone stroke to redo.
    pub fn can_redo(&self) -> bool {
        self.newest_here(&self.redo).is_some()
    }

    /// Undoes the last stroke made on the view shown (each view has its own history, so that
    /// Undo never changes a view the user cannot see).
    pub fn undo(&mut self) -> bool {
        let Some(k) = self.newest_here(&self.undo) else {
            return false;
        };
        let s = self.undo.remove(k);
        self.replay(&s, false);
        self.redo.push(s);
        true
    }

    /// Redoes the last stroke undone on the view shown.
    pub fn redo(&mut self) -> bool {
        let Some(k) = self.newest_here(&self.redo) else {
            return false;
        };
        let s = self.redo.remove(k);
        self.replay(&s, true);
        self.undo.push(s);
        true
    }

    /// Stores `preset` as the current view's preset (the object's, when it has one view or
    /// the view has no preset of its own).
    pub fn set_current_preset(&mut self, preset: Preset) {
        let Some(o) = self.current.and_then(|i| self.manifest.objects.get_mut(i)) else {
            return;
        };
        match o.clouds.get_mut(self.view) {
            Some(c) if c.preset.is_some() => c.preset = Some(preset),
            _ => o.preset = preset,
        }
        o.touch();
        self.manifest_edits += 1;
    }

    /// Applies `preset` to every checked object (as the object preset; views' own presets are
    /// replaced too). Returns how many objects changed.
    pub fn apply_preset_to_checked(&mut self, preset: &Preset) -> usize {
        let mut n = 0;
        for &i in &self.checked {
            if let Some(o) = self.manifest.objects.get_mut(i) {
                o.preset = preset.clone();
                for c in &mut o.clouds {
                    c.preset = None;
                }
                o.touch();
                n += 1;
            }
        }
        self.manifest_edits += 1;
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dataset() -> (tempfile::TempDir, DatasetState) {
        let dir = tempfile::tempdir().unwrap();
        let mut m = Manifest::new("t");
        for (id, material) in [("a", "glass"), ("b", "metal"), ("c", "glass")] {
            let mut o = tactile_core::dataset::Object::new(id);
            o.material = material.to_owned();
            o.clouds.push(tactile_core::dataset::manifest::CloudRef {
                path: format!("{id}.ply").into(),
                view: "front".into(),
                preset: None,
                extra: Default::default(),
            });
            m.objects.push(o);
        }
        m.save(dir.path()).unwrap();
        let state = DatasetState::open(dir.path()).unwrap();
        (dir, state)
    }

    #[test]
    fn strokes_undo_and_redo() {
        let (_dir, mut d) = dataset();
        d.current = Some(0);
        d.ensure_annotations(0).unwrap();
        assert_eq!(d.mark(&[1, 2, 3], Some(Override::Texture), 10), 3);
        assert_eq!(d.mark(&[3, 4], Some(Override::Excluded), 10), 2);
        assert!(d.dirty());
        assert!(d.undo());
        assert_eq!(
            d.current_overrides().unwrap().get(3),
            Some(Override::Texture)
        );
        assert_eq!(d.current_overrides().unwrap().get(4), None);
        assert!(d.redo());
        assert_eq!(
            d.current_overrides().unwrap().get(3),
            Some(Override::Excluded)
        );
        assert!(d.undo() && d.undo());
        assert!(!d.undo());
        assert!(d.current_overrides().unwrap().is_empty());
    }

    #[test]
    fn each_view_undoes_its_own_strokes() {
        let (_dir, mut d) = dataset();
        d.current = Some(0);
        d.ensure_annotations(0).unwrap();
        d.mark(&[1, 2], Some(Override::Texture), 10);
        // On another object: its own history, and object a's stroke untouched by its Undo.
        d.current = Some(1);
        d.ensure_annotations(1).unwrap();
        assert!(!d.can_undo());
        assert!(!d.undo());
        d.mark(&[5], Some(Override::NotTexture), 10);
        assert!(d.can_undo());
        assert!(d.undo());
        assert!(d.current_overrides().unwrap().is_empty());
        assert!(!d.can_undo() && d.can_redo());
        d.current = Some(0);
        assert_eq!(d.current_overrides().unwrap().texture.len(), 2);
        assert!(d.can_undo() && !d.can_redo());
        // A stroke here does not end b's redo.
        d.mark(&[7], Some(Override::Texture), 10);
        d.current = Some(1);
        assert!(d.redo());
        assert_eq!(
            d.current_overrides().unwrap().get(5),
            Some(Override::NotTexture)
        );
    }

    #[test]
    fn filters_and_stepping() {
        let (_dir, mut d) = dataset();
        d.filter.material = Some("glass".into());
        assert_eq!(d.visible(), vec![0, 2]);
        assert_eq!(d.step(1), Some(0));
        d.current = Some(0);
        assert_eq!(d.step(1), Some(2));
        d.current = Some(2);
        assert_eq!(d.step(1), Some(2));
        assert_eq!(d.step(-1), Some(0));
        // From an object the filter hides: the nearest visible one in that direction.
        d.current = Some(1);
        assert_eq!(d.step(1), Some(2));
        assert_eq!(d.step(-1), Some(0));
    }

    #[test]
    fn autosave_recovers_after_a_crash_and_save_clears_it() {
        let (dir, mut d) = dataset();
        d.manifest.objects[1].notes = "scratched".into();
        d.current = Some(1);
        d.ensure_annotations(1).unwrap();
        d.mark(&[5], Some(Override::NotTexture), 8);
        d.autosave().unwrap();
        // "Crash": drop the state without saving, open again.
        drop(d);
        let mut again = DatasetState::open(dir.path()).unwrap();
        assert!(again.recovery_offer.is_some());
        assert_eq!(again.manifest.objects[1].notes, "");
        again.recover().unwrap();
        assert_eq!(again.manifest.objects[1].notes, "scratched");
        assert_eq!(
            again.annotations["b"].views["front"].get(5),
            Some(Override::NotTexture)
        );
        again.save().unwrap();
        assert!(!dir.path().join(RECOVERY_NAME).exists());
        let reopened = DatasetState::open(dir.path()).unwrap();
        assert!(reopened.recovery_offer.is_none());
        assert_eq!(reopened.manifest.objects[1].notes, "scratched");
        let a = Annotations::load(dir.path(), "b").unwrap().unwrap();
        assert_eq!(a.views["front"].get(5), Some(Override::NotTexture));
    }
}
