//! `topvnav episodes`: write or summarise a split, or the oracle's walk of one episode.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use topvnav_sim::oracle::oracle_action;
use topvnav_sim::{Env, House, SimConfig, Split};

/// Write a split to a JSON file, print its summary, or walk one of its episodes with the
/// oracle follower and write the walk as a poses file for `topvnav render --poses`.
#[derive(Debug, Args)]
pub struct EpisodesArgs {
    /// A built-in split (val-mini, val, val-mp3d) or a split file.
    #[arg(long, default_value = "val-mini")]
    split: String,
    /// Write the split as JSON to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Walk this episode (by id) with the oracle follower and write its poses to `--poses-out`.
    #[arg(long, requires = "poses_out")]
    oracle_walk: Option<String>,
    /// Where `--oracle-walk` writes the poses, `[[x, y, heading], ...]`.
    #[arg(long)]
    poses_out: Option<PathBuf>,
}

pub fn run(a: EpisodesArgs) -> Result<()> {
    let split = Split::named_or_file(&a.split)?;
    if let Some(out) = &a.out {
        std::fs::write(out, split.to_json()).with_context(|| format!("cannot write {}", out.display()))?;
        println!("wrote {} episodes to {}", split.episodes.len(), out.display());
    }
    if let Some(id) = &a.oracle_walk {
        let Some(ep) = split.episodes.iter().find(|e| &e.id == id) else {
            bail!(
                "split {} has no episode `{id}` (ids look like `{}`)",
                split.name,
                split.episodes.first().map_or("", |e| &e.id)
            );
        };
        let cfg = SimConfig::default();
        let base = std::path::Path::new(&a.split).parent().map(|p| p.to_path_buf()).unwrap_or_default();
        let house = Arc::new(House::new(ep.scene.load(&base)?, &cfg.agent));
        let mut env = Env::new(house, cfg, ep.clone())?;
        let mut poses = vec![[env.position().x, env.position().y, env.state().pose.heading]];
        while env.end().is_none() {
            env.step(oracle_action(&env));
            let s = env.state().pose;
            poses.push([s.position.x, s.position.y, s.heading]);
        }
        let m = env.metrics();
        let path = a.poses_out.as_ref().context("--poses-out is required with --oracle-walk")?;
        std::fs::write(path, serde_json::to_string(&poses)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "oracle walked {id}: success {} spl {:.3} in {} steps ({:.2} m); {} poses written to {}",
            m.success,
            m.spl,
            m.steps,
            m.path_length,
            poses.len(),
            path.display()
        );
        return Ok(());
    }
    summarise(&split);
    Ok(())
}

fn summarise(split: &Split) {
    let houses: std::collections::BTreeSet<String> = split.episodes.iter().map(|e| e.scene.to_string()).collect();
    let mut per: BTreeMap<&str, (usize, f64)> = BTreeMap::new();
    for e in &split.episodes {
        let s = per.entry(e.goal.name()).or_default();
        s.0 += 1;
        s.1 += e.geodesic_distance;
    }
    println!("split {}: {} episodes in {} houses", split.name, split.episodes.len(), houses.len());
    println!("{:<18} {:>8} {:>14}", "goal", "episodes", "mean geodesic");
    for (goal, (n, d)) in per {
        println!("{goal:<18} {n:>8} {:>12.2} m", d / n as f64);
    }
}
