//! What kind a file is, which decides how large it may be on disk and after decompression.

/// One mebibyte.
pub(crate) const MIB: u64 = 1024 * 1024;

/// What a file is, which decides how large it may be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A TOML configuration (`--config`, `OUT/config.toml`).
    Config,
    /// A prompt template (`[reasoner] prompts_dir`).
    Prompt,
    /// A scene file (docs/scene-format.md).
    Scene,
    /// A split file (`--split FILE`).
    Split,
    /// A poses file (`render --poses`).
    Poses,
    /// A run's `episodes.jsonl`.
    Records,
    /// A run's `summary.json`.
    Summary,
    /// One episode's `trajectory.json`.
    Trajectory,
    /// One decision's JSON under `OUT/maps/`.
    Decision,
    /// One cached model reply under `OUT/cache/`.
    CacheEntry,
    /// A semantic top-down map (`scenes import-semantic-maps`: `*.pbz2`, `*.pkl`, `*.npz`).
    SemanticMap,
    /// A habitat ObjectNav episode file (`episodes --habitat-episodes`: `*.json.gz`).
    EpisodeFile,
}

impl Kind {
    /// Every kind, in the order docs/config.md lists them.
    pub const ALL: [Kind; 12] = [
        Kind::Config,
        Kind::Prompt,
        Kind::Scene,
        Kind::Split,
        Kind::Poses,
        Kind::Records,
        Kind::Summary,
        Kind::Trajectory,
        Kind::Decision,
        Kind::CacheEntry,
        Kind::SemanticMap,
        Kind::EpisodeFile,
    ];

    /// The most bytes a file of this kind may have on disk. Each is far above what the
    /// program writes or a real input holds (a scene's 4,000 entries, 100,000 episodes of a
    /// split, a reply of `reasoner.max_reply_bytes`, SemExp's 25 Gibson train homes at
    /// 334 MB of float64 maps), and far below what would exhaust memory.
    pub const fn limit(self) -> u64 {
        match self {
            Kind::Config | Kind::Prompt => MIB,
            Kind::Scene => 32 * MIB,
            Kind::Split => 64 * MIB,
            Kind::Poses | Kind::Summary | Kind::Trajectory => 16 * MIB,
            Kind::Records => 512 * MIB,
            Kind::Decision => 64 * MIB,
            Kind::CacheEntry => 128 * MIB,
            Kind::SemanticMap => 1024 * MIB,
            Kind::EpisodeFile => 256 * MIB,
        }
    }

    /// The most bytes a compressed file of this kind may inflate to (counted while
    /// inflating, so a small file that would inflate without end is stopped at the cap);
    /// None for kinds that are never compressed.
    pub const fn inflated_limit(self) -> Option<u64> {
        match self {
            Kind::SemanticMap | Kind::EpisodeFile => Some(1024 * MIB),
            _ => None,
        }
    }

    /// What the file is, in words, for errors and docs.
    pub const fn describe(self) -> &'static str {
        match self {
            Kind::Config => "configuration",
            Kind::Prompt => "prompt template",
            Kind::Scene => "scene",
            Kind::Split => "split",
            Kind::Poses => "poses",
            Kind::Records => "episode records",
            Kind::Summary => "summary",
            Kind::Trajectory => "trajectory",
            Kind::Decision => "decision",
            Kind::CacheEntry => "cached reply",
            Kind::SemanticMap => "semantic map",
            Kind::EpisodeFile => "habitat episodes",
        }
    }

    /// Which files are of this kind, for docs/config.md.
    const fn files(self) -> &'static str {
        match self {
            Kind::Config => "`--config`, `OUT/config.toml`",
            Kind::Prompt => "each file of `[reasoner] prompts_dir`",
            Kind::Scene => "a scene file (`render --scene`, a split's `scene.file`, `episodes --scenes`)",
            Kind::Split => "`--split FILE`",
            Kind::Poses => "`render --poses`",
            Kind::Records => "`OUT/episodes.jsonl`",
            Kind::Summary => "`OUT/summary.json`",
            Kind::Trajectory => "`OUT/maps/EPISODE/trajectory.json`",
            Kind::Decision => "`OUT/maps/EPISODE/decision-NNN.json`",
            Kind::CacheEntry => "one file of `OUT/cache/` (a larger one is asked again)",
            Kind::SemanticMap => "a map of `scenes import-semantic-maps` (`*.pbz2`, `*.pkl`, `*.npz`)",
            Kind::EpisodeFile => "an episode file of `episodes --habitat-episodes` (`*.json.gz`, `*.json`)",
        }
    }
}

/// The size caps as the Markdown table of docs/config.md.
pub fn markdown_table() -> String {
    let mut t = String::from("| file | kind | at most | inflated, at most |\n|---|---|---|---|\n");
    for k in Kind::ALL {
        let inflated = k.inflated_limit().map_or("—".to_string(), |l| format!("{} MiB", l / MIB));
        t.push_str(&format!("| {} | {} | {} MiB | {inflated} |\n", k.files(), k.describe(), k.limit() / MIB));
    }
    t
}
