//! The prompt templates (files under `prompts/`, compiled in as defaults and overridable
//! from a folder), and how a question's numbers are filled into them.
//!
//! The paper publishes no prompt text; these follow its description of each question
//! (interpret the layout, reason about rooms, then answer) and end with a small JSON object
//! whose example is valid JSON with the real marker ids.
//!
//! A prompt says only what its image shows. A template line that starts with a tag is kept
//! only when the image shows that element: `[history]`, `[obstacles]`, `[text_boxes]`,
//! `[markers]`, `[frontiers]`, `[grid]`, and `[no_grid]` (kept when the grid is off); a line
//! may carry several tags and is kept when all hold. `[structured]` and `[free]` pick the
//! answer's form ([`AnswerForm`]): one JSON object whose `reasoning` comes first, under a
//! JSON schema the server enforces, or free text that begins with the JSON (so that a reply
//! cut short has its answer already). With the
//! grid on, places are map metres (from the map's lower-left corner), the numbers printed on
//! the grid; with it off the text holds no map coordinate at all, and places are pixels of the
//! image (x from its left edge, y from its top edge), which the reasoner turns back into
//! metres with the layout record. Markers outside a zoomed view are not listed.

use std::path::Path;
use topvnav_core::reasoning::reasoner::Query;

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

/// How the answer is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AnswerForm {
    /// Free text beginning with the JSON answer (`[free]` lines).
    #[default]
    Free,
    /// One JSON object under the question's schema, its `reasoning` first (`[structured]`
    /// lines; the server is sent the schema as `response_format`).
    Structured,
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
    /// The defaults with any of `system.txt`, `legend.txt`, … found in `dir` replacing them
    /// (each read within the prompt cap of [`topvnav_files::Kind::Prompt`]).
    pub fn load_dir(dir: &Path) -> Result<Self, topvnav_files::FileError> {
        if !dir.is_dir() {
            return Err(topvnav_files::FileError::NotFolder { path: dir.to_path_buf(), what: "missing or a file" });
        }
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
            if std::fs::symlink_metadata(&f).is_ok() {
                *slot = topvnav_files::read_text(&f, topvnav_files::Kind::Prompt)?;
            }
        }
        Ok(p)
    }

    /// The user prompt of `question` about `q`, asking for the answer in `form`; `text_only`
    /// describes the map in words instead of referring to an image.
    pub fn render(&self, question: Question, q: &Query, text_only: bool, form: AnswerForm) -> String {
        let template = match question {
            Question::SelectRegion => &self.select_region,
            Question::PredictTarget => &self.predict_target,
            Question::ScoreMarkers => &self.score_markers,
            Question::TargetAndScores => &self.target_and_scores,
        };
        let legend = if text_only { &self.text_map } else { &self.legend };
        fill(&template.replace("{legend}", legend.trim_end()), q, in_metres(q, text_only), form)
    }
}

fn fmt(v: f64) -> String {
    format!("{v:.1}")
}

/// Whether the places of `q`'s prompts and answers are map metres (the grid is drawn, or
/// the map is described in words) rather than image pixels.
pub fn in_metres(q: &Query, text_only: bool) -> bool {
    text_only || q.layout.drawn.grid
}

/// Keeps the lines whose tags all name an element that is shown, or the answer's form (see
/// the module doc), without their tags.
fn keep_shown(template: &str, q: &Query, metres: bool, form: AnswerForm) -> String {
    let d = &q.layout.drawn;
    let shown = |tag: &str| match tag {
        "history" => Some(d.history),
        "obstacles" => Some(d.obstacles),
        "text_boxes" => Some(d.text_boxes),
        "markers" => Some(d.markers),
        "frontiers" => Some(d.frontiers),
        "grid" => Some(metres),
        "no_grid" => Some(!metres),
        "structured" => Some(form == AnswerForm::Structured),
        "free" => Some(form == AnswerForm::Free),
        _ => None,
    };
    let mut out = String::with_capacity(template.len());
    for line in template.split_inclusive('\n') {
        let (mut body, mut keep) = (line, true);
        while let Some((on, rest)) =
            body.strip_prefix('[').and_then(|r| r.split_once("] ")).and_then(|(tag, rest)| Some((shown(tag)?, rest)))
        {
            keep &= on;
            body = rest;
        }
        if keep {
            out.push_str(body);
        }
    }
    out
}

/// Replaces the placeholders of a template with the query's numbers, keeping only the
/// lines about what the image shows; `metres` (see [`in_metres`]) picks map metres or
/// image pixels for places, and `form` the answer's form.
pub fn fill(template: &str, q: &Query, metres: bool, form: AnswerForm) -> String {
    let l = q.layout;
    let m = |p: topvnav_core::WorldPoint| l.map.to_map_coords(p);
    let (lo, hi) = l.map_range();
    let agent = m(q.context.now.pose.position);
    let visible: Vec<_> = l.visible_markers().collect();
    let markers: Vec<String> = visible
        .iter()
        .map(|mk| {
            if metres {
                let p = m(mk.world);
                format!("{} at ({}, {})", mk.id, fmt(p.x), fmt(p.y))
            } else {
                mk.id.to_string()
            }
        })
        .collect();
    let objects: Vec<String> = q
        .context
        .now
        .objects
        .iter()
        .map(|o| {
            let p = m(o.centroid);
            format!("{} at ({}, {})", o.category.name().replace('_', " "), fmt(p.x), fmt(p.y))
        })
        .collect();
    let frontiers: Vec<String> = q
        .context
        .now
        .frontiers
        .iter()
        .map(|f| {
            let p = m(f.midpoint_world);
            format!("({}, {})", fmt(p.x), fmt(p.y))
        })
        .collect();
    let list = |v: Vec<String>| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    // The example answers: the image's centre (in the units asked for) and every listed
    // marker at 0.5, valid JSON for the model to fill in.
    let (ex, ey) = if metres {
        let c = m(l.view.center());
        (fmt(c.x), fmt(c.y))
    } else {
        ((l.width / 2).to_string(), (l.height / 2).to_string())
    };
    let point_example = format!("[{ex}, {ey}]");
    let point_object_example = format!("{{\"x\": {ex}, \"y\": {ey}}}");
    let scores_example =
        format!("{{{}}}", visible.iter().map(|mk| format!("\"{}\": 0.5", mk.id)).collect::<Vec<_>>().join(", "));
    let text = keep_shown(template, q, metres, form)
        .replace("{goal}", &q.goal.name().replace('_', " "))
        .replace("{width}", &l.width.to_string())
        .replace("{height}", &l.height.to_string())
        .replace("{point_example}", &point_example)
        .replace("{point_object_example}", &point_object_example)
        .replace("{scores_example}", &scores_example)
        .replace("{markers}", &list(markers));
    if !metres {
        return text;
    }
    text.replace("{x_min}", &fmt(lo.x))
        .replace("{x_max}", &fmt(hi.x))
        .replace("{y_min}", &fmt(lo.y))
        .replace("{y_max}", &fmt(hi.y))
        .replace("{grid}", &fmt(l.grid_spacing))
        .replace("{agent_x}", &fmt(agent.x))
        .replace("{agent_y}", &fmt(agent.y))
        .replace("{objects}", &list(objects))
        .replace("{frontiers}", &list(frontiers))
}
