//! The `topvnav` command as a library: the same command line for the `topvnav` binary and
//! for the `topvnav` console script that `pip install ./python` installs (which calls
//! [`run`] through the Python extension).

mod animation;
mod demo;
mod eval;
mod images;
mod map_cmd;
mod merge;
mod render_cmd;
mod report;
mod scenes_cmd;
mod split_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// TopV-Nav: zero-shot object navigation by reasoning on a top-view map.
///
/// Everything runs offline on the built-in simulator (procedurally generated houses with
/// Habitat's sensors, actions and metrics). Start with `topvnav eval --split val-mini`.
#[derive(Debug, Parser)]
#[command(name = "topvnav", version = VERSION, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run an agent over a split of episodes and report SR, SPL, soft SPL and distance to goal.
    Eval(eval::EvalArgs),
    /// Render RGB, depth and semantic images (and a top-down plan) of a scene from given poses.
    Render(render_cmd::RenderArgs),
    /// Write or summarise a split of episodes, or the oracle's walk through one episode.
    Episodes(split_cmd::EpisodesArgs),
    /// Explore one episode and write the AVPG map image and layout at every decision.
    Map(map_cmd::MapArgs),
    /// Join the results of `eval --shard` runs.
    Merge(merge::MergeArgs),
    /// One episode with pictures of every decision and of the trajectory.
    Demo(demo::DemoArgs),
    /// An HTML report of an evaluation, or a comparison of two.
    Report(report::ReportArgs),
    /// Make scene files from other sources (real homes from semantic maps).
    Scenes(scenes_cmd::ScenesArgs),
}

/// The version and the commit it was built from (`git describe` at build time; `unknown`
/// where the sources came without git).
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("TOPVNAV_COMMIT"), ")");

/// Parses `args` (the program's name first) and runs the command. `--help`, `--version`
/// and a usage error print and end the process, as a command line does.
pub fn run<I, T>(args: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = Cli::parse_from(args);
    match cli.command {
        Command::Eval(a) => eval::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::Episodes(a) => split_cmd::run(a),
        Command::Map(a) => map_cmd::run(a),
        Command::Merge(a) => merge::merge(a),
        Command::Demo(a) => demo::demo(a),
        Command::Report(a) => report::run(a),
        Command::Scenes(a) => scenes_cmd::run(a),
    }
}

/// `topvnav report A B | head` closes standard output early: printing then fails, and the
/// standard library panics. That is no error of ours, so the process ends quietly (with the
/// status a shell gives a process whose pipe was closed), and every other panic reports as
/// usual.
pub fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") {
            std::process::exit(141);
        }
        default(info);
    }));
}
