//! `topvnav`: evaluate, render and make episodes on the built-in simulator.

fn main() -> anyhow::Result<()> {
    topvnav_cli::quiet_on_closed_stdout();
    topvnav_cli::run(std::env::args_os())
}
