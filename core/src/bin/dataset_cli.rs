//! The dataset subcommands of `tactile`: batch and dataset init.

use std::path::Path;

use anyhow::{Result, bail};
use tactile_core::dataset::batch::{self, BatchOptions, Outcome};
use tactile_core::dataset::{Manifest, init};

/// `tactile dataset init DIR`.
pub fn dataset_init(dir: &Path, name: Option<&str>) -> Result<()> {
    let name = name.map_or_else(
        || {
            dir.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "dataset".to_owned())
        },
        str::to_owned,
    );
    let manifest = init::init(dir, &name)?;
    let views: usize = manifest.objects.iter().map(|o| o.clouds.len()).sum();
    println!(
        "wrote {} with {} objects ({views} clouds), each with the paper's default preset",
        dir.join(tactile_core::dataset::manifest::MANIFEST_NAME)
            .display(),
        manifest.objects.len()
    );
    Ok(())
}

/// `tactile batch DIR`.
pub fn batch(dir: &Path, jobs: usize, out: Option<&Path>, force: bool, json: bool) -> Result<()> {
    let manifest = Manifest::load(dir)?;
    let options = BatchOptions {
        out_dir: out.map_or_else(|| dir.join("out"), Path::to_path_buf),
        jobs,
        force,
    };
    let bar = indicatif::ProgressBar::new(manifest.objects.len() as u64);
    if json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} objects {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let report = batch::run(
        dir,
        &manifest,
        &options,
        &|id, done, _| {
            bar.set_position(done as u64);
            bar.set_message(id.to_owned());
        },
        None,
    )?;
    bar.finish_and_clear();
    let failures: Vec<(&str, &str)> = report.failures().collect();
    if json {
        let objects: Vec<serde_json::Value> = report
            .objects
            .iter()
            .map(|(id, o)| match o {
                Outcome::Processed(s) => {
                    serde_json::json!({"id": id, "status": "processed", "summary": s})
                }
                Outcome::UpToDate(s) => {
                    serde_json::json!({"id": id, "status": "up-to-date", "summary": s})
                }
                Outcome::Failed(m) => serde_json::json!({"id": id, "status": "failed", "error": m}),
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "out_dir": options.out_dir.display().to_string(),
                "objects": objects,
                "localization_by_finger_count": report.by_finger_count,
                "localization_by_material": report.by_material,
            }))?
        );
    } else {
        println!(
            "{:<24} {:<12} {:>8} {:>10} {:>10} {:>9}",
            "object", "status", "views", "points", "texture", "fraction"
        );
        for (id, o) in &report.objects {
            let (status, s) = match o {
                Outcome::Processed(s) => ("processed", Some(s)),
                Outcome::UpToDate(s) => ("up to date", Some(s)),
                Outcome::Failed(_) => ("FAILED", None),
            };
            match s {
                Some(s) => {
                    let points: usize = s.views.iter().map(|v| v.points).sum();
                    let texture: usize = s.views.iter().map(|v| v.texture_points).sum();
                    println!(
                        "{id:<24} {status:<12} {:>8} {points:>10} {texture:>10} {:>8.2}%",
                        s.views.len(),
                        100.0 * texture as f64 / points.max(1) as f64
                    );
                }
                None => println!("{id:<24} {status:<12}"),
            }
        }
        if !report.by_finger_count.is_empty() {
            println!("\nLocalization error (m) by finger count");
            for g in &report.by_finger_count {
                println!(
                    "  {} fingers: {:.5} (RMSE {:.5}, {} fingertips)",
                    g.key, g.mean_m, g.rmse_m, g.fingertips
                );
            }
            println!("Localization error (m) by material");
            for g in &report.by_material {
                println!(
                    "  {}: {:.5} (RMSE {:.5}, {} fingertips)",
                    g.key, g.mean_m, g.rmse_m, g.fingertips
                );
            }
        }
        println!("outputs in {}", options.out_dir.display());
    }
    for (id, m) in &failures {
        eprintln!("tactile: object '{id}': {m}");
    }
    if !failures.is_empty() {
        bail!(
            "{} of {} objects failed",
            failures.len(),
            report.objects.len()
        );
    }
    Ok(())
}
