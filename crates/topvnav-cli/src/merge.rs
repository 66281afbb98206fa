//! `topvnav merge`: the results of shards (`topvnav eval --shard I/N`) joined into one
//! folder, which is locked as a run's is; inputs are only read.

use anyhow::{bail, Result};
use clap::Args;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use topvnav_eval::record::write_records;
use topvnav_eval::run_dir::RunDir;
use topvnav_eval::{load_finished, read_records, repair_for_resume, summarise, EvalConfig, Summary};

/// Join the results of shards (`topvnav eval --shard I/N` runs) into one folder. The inputs
/// are only read; the output folder is locked as `eval` locks it, and an output that
/// already holds records is refused unless `--append` keeps them.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Result folders to join (each a `topvnav eval --out` folder; never the output itself).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep the records already in OUT and add those of the inputs that it lacks (an
    /// episode already there is not taken again); without it, an OUT with records is refused.
    #[arg(long)]
    pub append: bool,
}

/// Whether two paths name the same folder (both resolved; a missing one is itself).
fn same_folder(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    resolve(a) == resolve(b)
}

pub fn merge(a: MergeArgs) -> Result<()> {
    if let Some(same) = a.inputs.iter().find(|i| same_folder(i, &a.out)) {
        bail!(
            "{} is both an input and --out: merge writes a new folder from its inputs (or adds to one with --append, not listed among them)",
            same.display()
        );
    }
    let run = RunDir::new(&a.out);
    let _lock = run.lock(|pid| {
        eprintln!("taking over {}: the run that held it (process {pid}) is no longer running", a.out.display())
    })?;
    run.refuse_links()?;
    // What the output holds already: kept only with --append, its bad lines moved aside as
    // a resuming `eval` moves them.
    let existing = if a.append { repair_for_resume(&run.episodes())? } else { read_records(&run.episodes())? };
    if !existing.records.is_empty() && !a.append {
        bail!(
            "{} already holds {} episode records; pass --append to keep them and add the inputs' others, or choose another --out",
            run.episodes().display(),
            existing.records.len()
        );
    }
    if let Some(w) = existing.warning(&run.episodes()) {
        eprintln!("{w} (unreadable lines moved to {})", run.rejected().display());
    }
    let mut seen: HashSet<String> = existing.records.iter().map(|r| r.episode_id.clone()).collect();
    let mut all = existing.records;
    let (mut split, mut label, mut config): (Option<String>, Option<String>, Option<(PathBuf, EvalConfig)>) =
        (None, None, None);
    for dir in &a.inputs {
        let recs = load_finished(&dir.join("episodes.jsonl"))?;
        if recs.is_empty() {
            bail!("{} has no episodes.jsonl with results", dir.display());
        }
        if let Ok(text) = topvnav_files::read_own_text(&dir.join("summary.json"), topvnav_files::Kind::Summary) {
            if let Ok(s) = serde_json::from_str::<Summary>(&text) {
                split.get_or_insert(s.split);
                label.get_or_insert(s.agent);
            }
        }
        // Shards of one run share one configuration; results of two are not one run.
        let path = dir.join("config.toml");
        if path.exists() {
            let cfg = EvalConfig::load(&path)?;
            match &config {
                Some((first, c)) => {
                    if let Some(d) = c.first_difference(&cfg) {
                        bail!(
                            "{} and {} hold runs of different configurations ({d}); merge joins shards of one run",
                            first.display(),
                            path.display()
                        );
                    }
                }
                None => config = Some((path, cfg)),
            }
        }
        for r in recs {
            if seen.insert(r.episode_id.clone()) {
                all.push(r);
            }
        }
    }
    all.sort_by(|x, y| x.episode_id.cmp(&y.episode_id));
    if let Some((_, cfg)) = &config {
        if run.config().exists() {
            topvnav_eval::run::session::same_configuration(&run, cfg, all.len())?;
        }
        topvnav_files::write_atomic(&run.config(), toml::to_string(cfg).unwrap_or_default().as_bytes())?;
    }
    write_records(&run.episodes(), &all)?;
    let mut summary = summarise(split.as_deref().unwrap_or_default(), label.as_deref().unwrap_or_default(), &all);
    summary.forced_stop_counts = config.as_ref().is_some_and(|(_, c)| c.sim.success.forced_stop_counts);
    topvnav_files::write_atomic(&run.summary(), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    crate::eval::print_table(&summary);
    Ok(())
}
