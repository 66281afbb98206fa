//! Presets: the paper's own setup and one per row of its ablation tables, each a named
//! change to the configuration, composed left to right (`--preset paper,no-grid`).

use super::EvalConfig;
use topvnav_core::acting::confirm::GoalCheck;
use topvnav_core::prompting::avpg::ViewExtent;
use topvnav_core::reasoning::ptd::Fusion;
use topvnav_mllm::openai::Reasoning;

/// A named change to the configuration: the paper's own setup, or one row of its ablation
/// tables. Presets compose left to right (`--preset paper,no-grid`).
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// What `--preset` calls it.
    pub name: &'static str,
    /// What it changes, as `--list-presets` prints it.
    pub description: &'static str,
    /// The change.
    pub apply: fn(&mut EvalConfig),
}

/// The full method's components on: DMS and PTD (`full`, `avpg-dms-ptd`).
fn dms_and_ptd(c: &mut EvalConfig) {
    c.topvnav.dms = true;
    c.topvnav.ptd = true;
}

/// Every preset, in the order `--list-presets` shows them.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        description: "TopV-Nav as the paper describes it and nothing else: the whole 1000 x 1000 map at 20 px/m, \
                      DMS, three separate questions, Eq. 8 with no bound on sigma, the argmax over every reachable \
                      cell (no minimum distance, no visited filter, no commitment), DBSCAN's outliers dropped (no \
                      lone-frontier markers, no markers from every frontier when no area is left), every frontier \
                      kept, the goal believed when first seen and no confirmation before STOP; the built-in \
                      reasoner's tried-frontier rule off (docs/deviations.md)",
        apply: |c| {
            let t = &mut c.topvnav;
            t.avpg.view = ViewExtent::Full;
            t.dms = true;
            t.ptd = true;
            t.fused_query = false;
            t.fusion.mode = Fusion::Gaussian;
            t.fusion.max_sigma = 0.0;
            t.min_goal_distance = 0.0;
            t.visited_radius = 0.0;
            t.frontier_reach = 0.0;
            t.commitment = 0.0;
            t.explore_below = 0.0;
            t.path_scale = 0.0;
            t.key_areas.lone_frontiers = false;
            t.key_areas.frontier_fallback = false;
            let a = &mut c.agent;
            a.min_frontier_cells = 1;
            a.confirm_observations = 1;
            a.confirm = GoalCheck::off();
            c.reasoner.prior.tried_radius = 0.0;
            c.reasoner.prior.full_frontier = 0.0;
        },
    },
    Preset {
        name: "full",
        description:
            "TopV-Nav: AVPG + DMS + PTD (Gaussian fusion, beta = 0.5) with this project's decision rules; the default",
        apply: dms_and_ptd,
    },
    Preset {
        name: "text-baseline",
        description: "the LLM-based baseline: the map as text, no DMS, no PTD (meant for --reasoner openai)",
        apply: |c| {
            c.reasoner.reasoning = Reasoning::Text;
            c.topvnav.dms = false;
            c.topvnav.ptd = false;
        },
    },
    Preset {
        name: "avpg",
        description: "+AVPG: the map image, markers scored, go to the best marker; no DMS, no PTD",
        apply: |c| {
            c.topvnav.dms = false;
            c.topvnav.ptd = false;
        },
    },
    Preset {
        name: "avpg-dms",
        description: "+DMS: AVPG with Dynamic Map Scaling, no PTD",
        apply: |c| {
            c.topvnav.dms = true;
            c.topvnav.ptd = false;
        },
    },
    Preset { name: "avpg-dms-ptd", description: "+PTD: AVPG, DMS and PTD all on (as full)", apply: dms_and_ptd },
    Preset {
        name: "no-dms",
        description: "DMS off: PTD's questions are asked on the unzoomed map image",
        apply: |c| c.topvnav.dms = false,
    },
    Preset {
        name: "no-history",
        description: "AVPG without the traversed path",
        apply: |c| c.topvnav.avpg.history = false,
    },
    Preset { name: "no-obstacles", description: "AVPG without obstacles", apply: |c| c.topvnav.avpg.obstacles = false },
    Preset {
        name: "no-text-boxes",
        description: "AVPG without object text boxes",
        apply: |c| c.topvnav.avpg.text_boxes = false,
    },
    Preset { name: "no-grid", description: "AVPG without the coordinate grid", apply: |c| c.topvnav.avpg.grid = false },
    Preset {
        name: "max-fusion",
        description: "PTD's Max variant instead of Gaussian fusion",
        apply: |c| c.topvnav.fusion.mode = Fusion::Max,
    },
    Preset { name: "beta-0.4", description: "beta = 0.4", apply: |c| c.topvnav.fusion.beta = 0.4 },
    Preset { name: "beta-0.5", description: "beta = 0.5", apply: |c| c.topvnav.fusion.beta = 0.5 },
    Preset { name: "beta-0.6", description: "beta = 0.6", apply: |c| c.topvnav.fusion.beta = 0.6 },
    Preset {
        name: "semexp",
        description: "SemExp's success rule for its Gibson episodes: a stop within 1 m of the goal object on the map \
                      (success_dist), walls or not, nothing visible; for episodes on imported semantic maps",
        apply: |c| c.sim.success = topvnav_sim::SuccessRule::semexp(),
    },
    Preset {
        name: "uniform-prior",
        description:
            "the built-in reasoner without its object-room table (every place alike): what its commonsense is worth",
        apply: |c| c.reasoner.prior.uniform = true,
    },
];

/// Settings the `paper` preset leaves at this implementation's defaults although the paper says
/// otherwise or gives no value, each a choice that shapes the result: docs/deviations.md has a
/// row for every one of them, and for every setting the preset changes (tested).
#[cfg(test)]
pub const PAPER_KEEPS: &[&str] = &[
    "sim.body.max_steps",
    "agent.decision_interval",
    "agent.initial_turns",
    "agent.search_turns",
    "agent.stop_distance",
    "agent.stop_reach",
    "agent.stuck_steps",
    "agent.stuck_distance",
    "agent.squeeze_steps",
    "agent.manhattan_alignment",
    "agent.map.floor_height",
    "agent.map.obstacle_height",
    "agent.planner.clearance",
    "topvnav.goal_tolerance",
    "topvnav.fusion.spread",
    "topvnav.fusion.default_sigma",
    "detector.kind",
];

/// The preset called `name`.
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}
