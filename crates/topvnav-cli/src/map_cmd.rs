//! `topvnav map`: run the exploring agent on one episode and write the AVPG map image and
//! its layout record at every decision step.

use crate::images::save_rgb;
use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use topvnav_core::prompting::avpg::{self, AvpgOptions};
use topvnav_core::prompting::key_area::markers_of;
use topvnav_eval::{assemble, ReasonerKind};
use topvnav_sim::{Env, HouseCache, Split};

/// Run the nearest-frontier agent for a number of steps on one episode and write, at every
/// decision, the AVPG image (`step-NNN.png`) and its layout record (`step-NNN.json`). The
/// simulator, agent, detector, AVPG and key areas are the configuration's, as for `eval`;
/// the `--no-*` flags switch AVPG elements off on top of it.
#[derive(Debug, Args)]
pub struct MapArgs {
    /// A built-in split or a split file.
    #[arg(long, default_value = "val-mini")]
    split: String,
    /// The episode: its index in the split, or its id.
    #[arg(long, default_value = "0")]
    episode: String,
    /// Steps to run.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Output folder.
    #[arg(long, default_value = "out/map")]
    out: PathBuf,
    /// A TOML configuration file, as for `eval` (see docs/config.md).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Presets, as for `eval` (`paper` shows the whole map at 20 px/m).
    #[arg(long)]
    preset: Option<String>,
    /// Leave out the traversed path.
    #[arg(long)]
    no_history: bool,
    /// Leave out obstacles.
    #[arg(long)]
    no_obstacles: bool,
    /// Leave out object text boxes.
    #[arg(long)]
    no_text_boxes: bool,
    /// Leave out the coordinate grid.
    #[arg(long)]
    no_grid: bool,
    /// Leave out the key-area markers.
    #[arg(long)]
    no_markers: bool,
}

pub fn run(a: MapArgs) -> Result<()> {
    let split = Split::named_or_file(&a.split)?;
    let ep = match a.episode.parse::<usize>() {
        Ok(i) => split
            .episodes
            .get(i)
            .with_context(|| format!("split {} has {} episodes", split.name, split.episodes.len()))?,
        Err(_) => split
            .episodes
            .iter()
            .find(|e| e.id == a.episode)
            .with_context(|| format!("no episode `{}` in {}", a.episode, split.name))?,
    };
    let mut cfg = crate::eval::config_with(a.config.as_deref(), a.preset.as_deref())?;
    cfg.reasoner.kind = ReasonerKind::Frontier;
    let base = std::path::Path::new(&a.split).parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let house = HouseCache::default().get(&ep.scene, &base, &cfg.sim.body).map_err(anyhow::Error::msg)?;
    let mut env = Env::new(house, cfg.sim, ep.clone())?;
    let mut agent = assemble::agent(&cfg, ep.goal, &ep.id, &a.out)?;
    let opts = AvpgOptions {
        history: cfg.topvnav.avpg.history && !a.no_history,
        obstacles: cfg.topvnav.avpg.obstacles && !a.no_obstacles,
        text_boxes: cfg.topvnav.avpg.text_boxes && !a.no_text_boxes,
        grid: cfg.topvnav.avpg.grid && !a.no_grid,
        markers: cfg.topvnav.avpg.markers && !a.no_markers,
        ..cfg.topvnav.avpg
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let mut written = 0;
    for step in 0..a.steps {
        if env.end().is_some() {
            break;
        }
        let decisions_before = agent.decisions;
        let action = agent.act(env.observation());
        if agent.decisions > decisions_before || step + 1 == a.steps {
            let markers = markers_of(agent.frontiers(), agent.objects(), &cfg.topvnav.key_areas);
            let Some(scene) = agent.avpg_scene(&markers.areas) else { continue };
            let (img, layout) = avpg::render(&scene, avpg::default_view(&scene, &opts), &opts);
            let stem = a.out.join(format!("step-{step:03}"));
            save_rgb(&img, &stem.with_extension("png"))?;
            let json = serde_json::to_string_pretty(&layout)?;
            topvnav_files::write_atomic(&stem.with_extension("json"), json.as_bytes())?;
            written += 1;
        }
        env.step(action);
    }
    let m = env.metrics();
    println!(
        "episode {} ({}): {} steps, {} map images in {}; success so far: {}",
        ep.id,
        ep.goal,
        m.steps,
        written,
        a.out.display(),
        m.success
    );
    Ok(())
}
