//! Reading a prompt as a model would: which question it asks, for which goal, which marker
//! numbers it lists, and — when it states them — the image's range in map metres and
//! whether answers are metres or pixels.

use crate::prompts::Question;
use topvnav_core::Category;

/// What a prompt says.
#[derive(Debug, Clone, PartialEq)]
pub struct Asked {
    /// The question.
    pub question: Question,
    /// The goal category.
    pub goal: Category,
    /// The marker numbers listed, if the prompt lists any.
    pub markers: Option<Vec<u32>>,
    /// The image's range in map metres, `(x_min, x_max, y_min, y_max)`, if stated.
    pub range: Option<(f64, f64, f64, f64)>,
    /// Whether places are asked for in image pixels (the grid is off).
    pub pixels: bool,
}

/// Reads a prompt of the templates under `prompts/` (or one worded like them): None when
/// it asks none of the four questions or names no known goal.
pub fn read(prompt: &str) -> Option<Asked> {
    let question = if prompt.contains("one score per key area") {
        Question::TargetAndScores
    } else if prompt.contains("one entry per key area") {
        Question::ScoreMarkers
    } else if prompt.contains("region's centre") {
        Question::SelectRegion
    } else if prompt.contains("giving the location") {
        Question::PredictTarget
    } else {
        return None;
    };
    let goal = between(prompt, "looking for a ", ".")?.replace(' ', "_").parse().ok()?;
    let markers = between(prompt, "The numbered key areas in the image are: ", ".\n")
        .map(|list| list.split(", ").filter_map(|item| item.split(' ').next()?.parse().ok()).collect::<Vec<u32>>());
    let range = between(prompt, "The image covers x from ", " (metres)").and_then(|s| {
        // "A to B and y from C to D"
        let nums: Vec<f64> = s.split([' ', ',']).filter_map(|w| w.parse().ok()).collect();
        (nums.len() == 4).then(|| (nums[0], nums[1], nums[2], nums[3]))
    });
    Some(Asked { question, goal, markers, range, pixels: prompt.contains("in image pixels") })
}

/// The text between the first `start` and the next `end` after it.
fn between<'a>(text: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let from = text.find(start)? + start.len();
    let len = text[from..].find(end)?;
    Some(&text[from..from + len])
}

/// The map as the text-only prompt describes it (`prompts/text_map.txt`), map metres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TextMap {
    /// The robot.
    pub agent: Option<(f64, f64)>,
    /// Detected objects.
    pub objects: Vec<(Category, (f64, f64))>,
    /// Frontier midpoints.
    pub frontiers: Vec<(f64, f64)>,
    /// Numbered key areas.
    pub markers: Vec<(u32, (f64, f64))>,
}

/// The map a text-only prompt lists, if it is one.
pub fn text_map(prompt: &str) -> Option<TextMap> {
    let agent = between(prompt, "- the robot is at ", ";").and_then(pair);
    let list = |start: &str| between(prompt, start, ";\n").or_else(|| between(prompt, start, ".\n"));
    let items = |s: &str| -> Vec<(String, (f64, f64))> {
        s.split("), ")
            .filter_map(|item| {
                let (name, rest) = item.split_once('(')?;
                Some((name.trim().trim_end_matches(" at").to_string(), pair(&format!("({rest}"))?))
            })
            .collect()
    };
    let objects = list("- detected objects: ")?;
    let objects =
        items(objects).into_iter().filter_map(|(n, p)| Some((n.replace(' ', "_").parse().ok()?, p))).collect();
    let frontiers = list("- frontiers (where explored floor meets the unknown): ")
        .map(|s| items(s).into_iter().map(|(_, p)| p).collect())
        .unwrap_or_default();
    let markers = list("- key areas (numbered): ")
        .map(|s| items(s).into_iter().filter_map(|(n, p)| Some((n.parse().ok()?, p))).collect())
        .unwrap_or_default();
    Some(TextMap { agent, objects, frontiers, markers })
}

/// `(x, y)` as two numbers.
fn pair(s: &str) -> Option<(f64, f64)> {
    let s = s.trim().trim_start_matches('(').trim_end_matches(')');
    let (x, y) = s.split_once(',')?;
    Some((x.trim().parse().ok()?, y.trim().parse().ok()?))
}
