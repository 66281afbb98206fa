//! `topvnav demo`: one episode with pictures, through the same evaluation loop as `eval`.

use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};
use topvnav_eval::run::builtin::{run_split, SplitRun, WatcherFactory};
use topvnav_eval::run::SessionOptions;
use topvnav_eval::{assemble, ReasonerKind};
use topvnav_sim::{HouseCache, Split};

/// One episode with pictures: every decision's AVPG image, DMS view and value map, and the
/// trajectory over the ground-truth plan.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// A built-in split or a split file.
    #[arg(long, default_value = "val-mini")]
    pub split: String,
    /// The episode: its index in the split, or its id.
    #[arg(long, default_value = "0")]
    pub episode: String,
    /// Who decides (overrides the configuration's `[reasoner] kind`).
    #[arg(long, value_enum)]
    pub reasoner: Option<ReasonerKind>,
    /// A TOML configuration file, as for `eval` (see docs/config.md): to look at one
    /// episode of a run with the same settings, pass the run's `OUT/config.toml`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Presets, as for `eval` (`--list-presets` there lists them).
    #[arg(long)]
    pub preset: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
}

pub fn demo(a: DemoArgs) -> Result<()> {
    let split = Split::named_or_file(&a.split)?;
    let ep = split.episode(&a.episode).map_err(anyhow::Error::msg)?.clone();
    let mut cfg = crate::eval::config_with(a.config.as_deref(), a.preset.as_deref())?;
    if let Some(k) = a.reasoner {
        cfg.reasoner.kind = k;
    }
    let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
    let houses = HouseCache::default();
    let animation = |dir: &Path| crate::animation::Animation::watcher(&dir.join("episode.gif"));
    let opts = SplitRun {
        jobs: Some(1),
        session: SessionOptions { fresh: true, quiet: true },
        save_maps: true,
        watcher: Some(&animation as &WatcherFactory),
        houses: &houses,
        oracle: false,
        remote: false,
        base,
    };
    let label = assemble::label(&cfg, a.preset.as_deref());
    let summary = run_split(&cfg, &split.name, &label, std::slice::from_ref(&ep), &a.out, &opts)?;
    let dir = topvnav_eval::episode_dir(&a.out, &ep.id);
    println!(
        "episode {} (find a {}): {} — SPL {:.3}",
        ep.id,
        ep.goal,
        if summary.overall.sr > 0.0 { "success" } else { "failure" },
        summary.overall.spl
    );
    println!("decision images (avpg, dms, value map, answers): {}", dir.display());
    println!("trajectory over the ground-truth plan: {}", dir.join("trajectory.png").display());
    Ok(())
}
