//! The prompt templates (files under `prompts/`, compiled in as defaults and overridable
//! from a folder), and how a question's numbers are filled into them.
//!
//! Every prompt keeps the paper's chain: interpret the layout, reason about rooms, then
//! answer with a small JSON object. Coordinates are map metres (from the map's lower-left
//! corner), the numbers printed on the image's grid.

use std::path::Path;
use topvnav_core::reasoner::Query;

/// The templates.
#[derive(Debug, Clone, PartialEq)]
pub struct Prompts {
    /// The system message.
    pub system: String,
    /// How to read the map image (`{legend}` in the others).
    pub legend: String,
    /// DMS region selection.
    pub select_region: String,
    /// PTD target prediction.
    pub predict_target: String,
    /// PTD marker scoring.
    pub score_markers: String,
    /// PTD target and scores in one question.
    pub target_and_scores: String,
    /// The map in words, for the text-only baseline (replaces `{legend}`).
    pub text_map: String,
}

impl Default for Prompts {
    fn default() -> Self {
        Self {
            system: include_str!("../../../prompts/system.txt").into(),
            legend: include_str!("../../../prompts/legend.txt").into(),
            select_region: include_str!("../../../prompts/select_region.txt").into(),
            predict_target: include_str!("../../../prompts/predict_target.txt").into(),
            score_markers: include_str!("../../../prompts/score_markers.txt").into(),
            target_and_scores: include_str!("../../../prompts/target_and_scores.txt").into(),
            text_map: include_str!("../../../prompts/text_map.txt").into(),
        }
    }
}

/// Which question a prompt asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Question {
    /// DMS p_center.
    SelectRegion,
    /// PTD p_target.
    PredictTarget,
    /// PTD α_i.
    ScoreMarkers,
    /// PTD p_target and α_i together.
    TargetAndScores,
}

impl Prompts {
    /// The defaults with any of `system.txt`, `legend.txt`, … found in `dir` replacing them.
    pub fn load_dir(dir: &Path) -> std::io::Result<Self> {
        let mut p = Self::default();
        for (name, slot) in [
            ("system.txt", &mut p.system),
            ("legend.txt", &mut p.legend),
            ("select_region.txt", &mut p.select_region),
            ("predict_target.txt", &mut p.predict_target),
            ("score_markers.txt", &mut p.score_markers),
            ("target_and_scores.txt", &mut p.target_and_scores),
            ("text_map.txt", &mut p.text_map),
        ] {
            let f = dir.join(name);
            if f.exists() {
                *slot = std::fs::read_to_string(&f)?;
            }
        }
        if !dir.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} is not a folder", dir.display()),
            ));
        }
        Ok(p)
    }

    /// The user prompt of `question` about `q`; `text_only` describes the map in words
    /// instead of referring to an image.
    pub fn render(&self, question: Question, q: &Query, text_only: bool) -> String {
        let template = match question {
            Question::SelectRegion => &self.select_region,
            Question::PredictTarget => &self.predict_target,
            Question::ScoreMarkers => &self.score_markers,
            Question::TargetAndScores => &self.target_and_scores,
        };
        let legend = if text_only { &self.text_map } else { &self.legend };
        fill(&template.replace("{legend}", legend.trim_end()), q)
    }
}

fn fmt(v: f64) -> String {
    format!("{v:.1}")
}

/// Replaces the placeholders of a template with the query's numbers.
pub fn fill(template: &str, q: &Query) -> String {
    let l = q.layout;
    let m = |p: topvnav_core::WorldPoint| l.map.to_map_coords(p);
    let (lo, hi) = l.map_range();
    let agent = m(q.context.agent.position);
    let markers: Vec<String> = l
        .markers
        .iter()
        .map(|mk| {
            let p = m(mk.world);
            format!("{} at ({}, {})", mk.id, fmt(p.x), fmt(p.y))
        })
        .collect();
    let objects: Vec<String> = q
        .context
        .objects
        .iter()
        .map(|o| {
            let p = m(o.centroid);
            format!("{} at ({}, {})", o.category.name().replace('_', " "), fmt(p.x), fmt(p.y))
        })
        .collect();
    let frontiers: Vec<String> = q
        .context
        .frontiers
        .iter()
        .map(|f| {
            let p = m(f.midpoint_world);
            format!("({}, {})", fmt(p.x), fmt(p.y))
        })
        .collect();
    let list = |v: Vec<String>| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    template
        .replace("{goal}", &q.goal.name().replace('_', " "))
        .replace("{x_min}", &fmt(lo.x))
        .replace("{x_max}", &fmt(hi.x))
        .replace("{y_min}", &fmt(lo.y))
        .replace("{y_max}", &fmt(hi.y))
        .replace("{grid}", &fmt(l.grid_spacing))
        .replace("{agent_x}", &fmt(agent.x))
        .replace("{agent_y}", &fmt(agent.y))
        .replace("{markers}", &list(markers))
        .replace("{objects}", &list(objects))
        .replace("{frontiers}", &list(frontiers))
}
