//! `topvnav`: evaluate, render and make episodes on the built-in simulator.

mod animation;
mod demo;
mod eval;
mod images;
mod map_cmd;
mod merge;
mod render_cmd;
mod report;
mod split_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// TopV-Nav: zero-shot object navigation by reasoning on a top-view map.
///
/// Everything runs offline on the built-in simulator (procedurally generated houses with
/// Habitat's sensors, actions and metrics). Start with `topvnav eval --split val-mini`.
#[derive(Debug, Parser)]
#[command(name = "topvnav", version, about, long_about)]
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
}

fn main() -> Result<()> {
    quiet_on_closed_stdout();
    let cli = Cli::parse();
    match cli.command {
        Command::Eval(a) => eval::run(a),
        Command::Render(a) => render_cmd::run(a),
        Command::Episodes(a) => split_cmd::run(a),
        Command::Map(a) => map_cmd::run(a),
        Command::Merge(a) => merge::merge(a),
        Command::Demo(a) => demo::demo(a),
        Command::Report(a) => report::run(a),
    }
}

/// `topvnav report A B | head` closes standard output early: printing then fails, and the
/// standard library panics. That is no error of ours, so the process ends quietly (with the
/// status a shell gives a process whose pipe was closed), and every other panic reports as
/// usual.
fn quiet_on_closed_stdout() {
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
