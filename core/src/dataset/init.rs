//! `tactile dataset init`: a manifest for a folder of clouds.
//!
//! Every `.pcd` and `.ply` file under the folder (recursively, hidden folders and the batch
//! output `out/` skipped) becomes a view. Files whose names differ only by a trailing
//! `_<number>` (`cup_1.pcd`, `cup_2.pcd`) are views of one object named by the common stem,
//! the views named by the numbers; any other file is an object of its own. Every object
//! gets the paper's default preset, to be tuned in the app or by editing the manifest.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::{DatasetError, ManifestProblem};
use super::manifest::{CloudRef, MANIFEST_NAME, Manifest, Object, now_rfc3339};
use crate::error::Error;

fn is_cloud(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pcd") || e.eq_ignore_ascii_case("ply"))
}

fn collect(dir: &Path, root: &Path, out: &mut Vec<PathBuf>, depth: usize) -> Result<(), Error> {
    if depth > 16 {
        return Ok(());
    }
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if name.starts_with('.') {
            continue;
        }
        if p.is_dir() {
            if depth == 0 && (name == "out" || name == "annotations") {
                continue;
            }
            collect(&p, root, out, depth + 1)?;
        } else if is_cloud(&p)
            && let Ok(rel) = p.strip_prefix(root)
        {
            out.push(rel.to_path_buf());
        }
    }
    Ok(())
}

/// A valid object id from a file stem.
fn id_of(stem: &str) -> String {
    let id: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let id = id.trim_start_matches('.').to_owned();
    if id.is_empty() {
        "object".to_owned()
    } else {
        id
    }
}

/// Builds a manifest for the clouds under `dir` (not written; see [`init`]).
pub fn manifest_for_folder(dir: &Path, name: &str) -> Result<Manifest, Error> {
    let mut files = Vec::new();
    collect(dir, dir, &mut files, 0)?;
    // Group by (folder, stem without a trailing _<digits>).
    let mut groups: BTreeMap<(PathBuf, String), Vec<(String, PathBuf)>> = BTreeMap::new();
    for rel in files {
        let stem = rel
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let folder = rel.parent().map(Path::to_path_buf).unwrap_or_default();
        let (base, view) = match stem.rsplit_once('_') {
            Some((b, v))
                if !b.is_empty() && !v.is_empty() && v.chars().all(|c| c.is_ascii_digit()) =>
            {
                (b.to_owned(), v.to_owned())
            }
            _ => (stem.clone(), String::new()),
        };
        groups.entry((folder, base)).or_default().push((view, rel));
    }
    let mut manifest = Manifest::new(name);
    let now = now_rfc3339();
    for ((folder, base), mut views) in groups {
        views.sort();
        // A lone numbered file, or an unnumbered one: an object of its own, named by the file.
        let single = views.len() == 1;
        let mut id = if single {
            id_of(
                &views[0]
                    .1
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
            )
        } else {
            id_of(&base)
        };
        // The folder disambiguates objects of the same name in different folders.
        if !folder.as_os_str().is_empty() && manifest.objects.iter().any(|o| o.id == id) {
            let prefix = id_of(&folder.to_string_lossy().replace(['/', '\\'], "-"));
            id = format!("{prefix}-{id}");
        }
        let mut unique = id.clone();
        let mut n = 2;
        while manifest.objects.iter().any(|o| o.id == unique) {
            unique = format!("{id}-{n}");
            n += 1;
        }
        let mut object = Object::new(&unique);
        object.name = if single { unique.clone() } else { base.clone() };
        object.modified = now.clone();
        for (view, rel) in views {
            object.clouds.push(CloudRef {
                path: rel,
                view: if single || view.is_empty() {
                    "front".to_owned()
                } else {
                    view
                },
                preset: None,
                extra: toml::Table::new(),
            });
        }
        manifest.objects.push(object);
    }
    manifest.check().map_err(|problem| {
        Error::Dataset(DatasetError::Manifest {
            path: dir.to_path_buf(),
            problem,
        })
    })?;
    Ok(manifest)
}

/// Writes a new manifest for the clouds under `dir`; refuses to replace an existing one.
pub fn init(dir: &Path, name: &str) -> Result<Manifest, Error> {
    let path = dir.join(MANIFEST_NAME);
    if path.exists() {
        return Err(Error::Dataset(DatasetError::Manifest {
            path,
            problem: ManifestProblem::AlreadyExists,
        }));
    }
    let manifest = manifest_for_folder(dir, name)?;
    if manifest.objects.is_empty() {
        return Err(Error::Dataset(DatasetError::Manifest {
            path: dir.to_path_buf(),
            problem: ManifestProblem::NoClouds,
        }));
    }
    manifest.save(dir)?;
    Ok(manifest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbered_files_become_views_of_one_object() {
        let dir = tempfile::tempdir().unwrap();
        for f in [
            "cup_1.pcd",
            "cup_2.pcd",
            "scene.ply",
            "vc_1.pcd",
            "notes.txt",
        ] {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join("more")).unwrap();
        std::fs::write(dir.path().join("more/cup_1.pcd"), b"x").unwrap();
        std::fs::write(dir.path().join("more/scene.ply"), b"x").unwrap();
        let m = init(dir.path(), "t").unwrap();
        let ids: Vec<&str> = m.objects.iter().map(|o| o.id.as_str()).collect();
        assert_eq!(ids, ["cup", "scene", "vc_1", "cup_1", "more-scene"]);
        assert_eq!(m.objects[0].clouds.len(), 2);
        assert_eq!(m.objects[0].clouds[1].view, "2");
        assert_eq!(m.objects[3].clouds[0].path, Path::new("more/cup_1.pcd"));
        let again = Manifest::load(dir.path()).unwrap();
        assert_eq!(again, m);
        let e = init(dir.path(), "t").unwrap_err().to_string();
        assert!(e.contains("already exists"), "{e}");
    }
}
