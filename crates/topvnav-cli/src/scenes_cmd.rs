//! `topvnav scenes`: scene files from other sources, checked as `topvnav episodes --scenes`
//! checks them.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::time::Instant;
use topvnav_core::category::HM3D_GOALS;
use topvnav_semmap::import::{import, ImportConfig};
use topvnav_semmap::map::read_maps;
use topvnav_sim::habitat_episodes::{scene_stem, MAX_STEM_BYTES};

/// A name from a file as it may be printed: control characters escaped, at most 60 characters.
fn printable(s: &str) -> String {
    s.chars().flat_map(char::escape_debug).take(60).collect()
}

/// Make scene files from other sources.
#[derive(Debug, Args)]
pub struct ScenesArgs {
    #[command(subcommand)]
    command: ScenesCommand,
}

#[derive(Debug, Subcommand)]
enum ScenesCommand {
    /// Real homes: every floor of top-down semantic maps (SemExp's `*_info.pbz2`, as SemExp,
    /// PONI and L3MVN publish them for Gibson, MP3D and HM3D; or the `.npz` form of
    /// docs/real-homes.md) as one `topvnav-scene/1` file, `DIR/SCENE_FLOOR.json`. Prints what
    /// each became (rooms, walls, objects by category, categories with no name of ours), then
    /// checks the scenes as `topvnav episodes --scenes DIR` does.
    ImportSemanticMaps(ImportArgs),
}

/// `topvnav scenes import-semantic-maps`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// Map files (`*.pbz2`, `*.pkl` or `*.npz`).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The folder to write the scenes to (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Grow the floor channel by this much, metres (SemExp's planner grows it by 0.10 m).
    #[arg(long, default_value_t = 0.10)]
    growth: f64,
    /// Also write the split the check draws (5 episodes per scene, HM3D's six goals) here.
    #[arg(long, value_name = "FILE")]
    split_out: Option<PathBuf>,
}

pub fn run(a: ScenesArgs) -> Result<()> {
    match a.command {
        ScenesCommand::ImportSemanticMaps(a) => import_semantic_maps(a),
    }
}

fn import_semantic_maps(a: ImportArgs) -> Result<()> {
    if !(a.growth >= 0.0 && a.growth <= 1.0) {
        bail!("--growth {} m: give 0 to 1 m", a.growth);
    }
    let cfg = ImportConfig { growth: a.growth, ..ImportConfig::default() };
    if let Some(out) = &a.split_out {
        topvnav_files::refuse_input(out, &a.files)?;
    }
    // Every map is read and named before anything is written: two floors that would be
    // written as one file are an error naming both, and no output is an input.
    let started = Instant::now();
    let mut named: Vec<(PathBuf, PathBuf, topvnav_semmap::map::SemanticMap)> = Vec::new();
    let mut by_name: std::collections::HashMap<PathBuf, String> = std::collections::HashMap::new();
    for file in &a.files {
        for map in read_maps(file)? {
            let label = format!("{} floor {:?} of {}", printable(&map.scene), printable(&map.floor), file.display());
            let stem = scene_stem(&map.scene, Some(&map.floor)).with_context(|| {
                format!("{label}: the scene's name and floor make a file name over {MAX_STEM_BYTES} bytes")
            })?;
            let path = a.out.join(format!("{stem}.json"));
            if let Some(first) = by_name.insert(path.clone(), label.clone()) {
                bail!(
                    "{first} and {label} would both be written as {} (names keep ASCII letters, digits, - and _; \
                     every other character is written _): rename one, or import them into separate folders",
                    path.display()
                );
            }
            topvnav_files::refuse_input(&path, &a.files)?;
            named.push((file.clone(), path, map));
        }
    }
    topvnav_files::create_dir(&a.out, &a.out)?;
    let (mut written, mut failed) = (0usize, 0usize);
    let mut unmapped = std::collections::BTreeMap::<String, usize>::new();
    for (file, path, map) in named {
        let label = format!("{} floor {}", printable(&map.scene), printable(&map.floor));
        match import(&map, &cfg) {
            Ok(done) => {
                let r = &done.report;
                topvnav_files::write_atomic(&path, done.scene.to_json().as_bytes())?;
                let objects: Vec<String> = r.objects.iter().map(|(c, n)| format!("{n} {c}")).collect();
                println!(
                    "{}: {:.1} m² of floor in {} room{}, {} wall pieces, {} unnamed low obstacles, objects: {}{}",
                    path.display(),
                    r.floor_area,
                    r.rooms,
                    if r.rooms == 1 { "" } else { "s" },
                    r.walls,
                    r.obstacles,
                    if objects.is_empty() { "none".to_string() } else { objects.join(", ") },
                    if r.dropped_parts > 0 {
                        format!(" ({} floor crumbs left out)", r.dropped_parts)
                    } else {
                        String::new()
                    }
                );
                if r.objects_off_floor > 0 {
                    println!("  {} object parts lay on no kept floor and were left out", r.objects_off_floor);
                }
                for (c, n) in &r.unmapped {
                    *unmapped.entry(c.clone()).or_default() += n;
                }
                written += 1;
            }
            Err(e) => {
                eprintln!("skipped {} of {}: {e}", label, file.display());
                failed += 1;
            }
        }
    }
    if !unmapped.is_empty() {
        let list: Vec<String> = unmapped.iter().map(|(c, n)| format!("{c} ({n} parts)")).collect();
        println!("categories with no name of ours, left as obstacles and not made objects: {}", list.join(", "));
    }
    println!(
        "wrote {written} scene{} to {} in {:.1} s{}",
        if written == 1 { "" } else { "s" },
        a.out.display(),
        started.elapsed().as_secs_f64(),
        if failed > 0 { format!("; {failed} floors skipped (above)") } else { String::new() }
    );
    if written == 0 {
        bail!("no floor gave a scene");
    }
    // The same check as `topvnav episodes --scenes`: every skipped scene or goal named.
    println!("checking the scenes as `topvnav episodes --scenes {}` does:", a.out.display());
    let split_path = a.split_out.clone().unwrap_or_else(|| a.out.join("split.json"));
    let split =
        crate::split_cmd::split_of_scenes(&a.out, &split_path, &HM3D_GOALS, 5, 0, &topvnav_sim::SimConfig::default())
            .context("no scene gave an episode")?;
    println!("{} episodes drawn on the scenes", split.episodes.len());
    if let Some(out) = &a.split_out {
        topvnav_files::write_atomic(out, split.to_json().as_bytes())?;
        println!("wrote them to {}", out.display());
    }
    Ok(())
}
