//! The results tables of the README and docs/results.md are made from the files under
//! `results/`: each run's `summary.json` (with the command and commit that made it) and the
//! paired comparisons `topvnav report A B` printed. This test renders every table of
//! `results/tables.toml` and checks that each document's block between `<!-- results:NAME -->`
//! and `<!-- /results:NAME -->` is exactly it; `TOPVNAV_BLESS_DOCS=1` writes them anew.

use serde_json::Value;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn summary(run: &str) -> Value {
    let dir = root().join("results/runs").join(run);
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .unwrap_or_else(|e| panic!("results/runs/{run}/summary.json: {e}"));
    let command = std::fs::read_to_string(dir.join("command.txt")).unwrap_or_default();
    assert!(
        command.contains("topvnav ") && command.contains("commit "),
        "results/runs/{run}/command.txt must give the command and the commit that made the run"
    );
    serde_json::from_str(&text).unwrap()
}

/// The paired comparison of runs `a` and `b` as `topvnav report A B` printed it: ΔSR, ΔSPL
/// (each "+6.8 [+2.0, +11.6]", bold where the interval excludes 0), "only A / only B", McNemar p.
fn pair(a: &str, b: &str) -> [String; 4] {
    let path = root().join("results/pairs").join(format!("{a}--{b}.txt"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let delta = |metric: &str| -> String {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{metric} ")))
            .unwrap_or_else(|| panic!("{}: no {metric} line", path.display()));
        let after = line.split("B − A ").nth(1).unwrap_or_else(|| panic!("{}: {line}", path.display()));
        let value = after.split_whitespace().next().unwrap_or_default();
        let interval = &after[after.find('[').unwrap_or(0)..=after.find(']').unwrap_or(0)];
        let s = format!("{value} {interval}").replace('-', "−");
        if line.contains("excludes 0") {
            format!("**{s}**")
        } else {
            s
        }
    };
    let solved = text
        .lines()
        .find(|l| l.contains("solved by A only"))
        .unwrap_or_else(|| panic!("{}: no McNemar line", path.display()));
    let num = |after: &str| -> String {
        solved
            .split(after)
            .nth(1)
            .unwrap_or_default()
            .trim_start()
            .split([',', ';'])
            .next()
            .unwrap_or_default()
            .trim()
            .to_string()
    };
    let p = solved.split("p = ").nth(1).or_else(|| solved.split("p ").nth(1)).unwrap_or_default().trim().to_string();
    // Four decimals print a p below 0.00005 as 0.0000.
    let p = if p == "0.0000" { "< 0.0001".to_string() } else { p };
    [delta("SR"), delta("SPL"), format!("{} / {}", num("A only"), num("B only")), p]
}

fn f(v: &Value, k: &str) -> f64 {
    v.get(k).and_then(Value::as_f64).unwrap_or_else(|| panic!("summary.json has no {k}"))
}

/// Labels and marker numbers read correctly, of those present, as "68% / 79%".
fn legibility(s: &Value) -> String {
    let Some(l) = s.get("legibility").filter(|l| !l.is_null()) else { return "– (no picture)".into() };
    let share = |read: &str, present: &str| {
        let (r, p) = (f(l, read), f(l, present));
        if p > 0.0 {
            format!("{:.0}%", 100.0 * r / p)
        } else {
            "–".into()
        }
    };
    format!("{} / {}", share("labels_read", "labels_present"), share("markers_read", "markers_present"))
}

fn render(table: &toml::Value) -> String {
    let kind = table["kind"].as_str().unwrap();
    let rows = table["row"].as_array().unwrap();
    let s = |r: &toml::Value, k: &str| {
        r.get(k).and_then(toml::Value::as_str).unwrap_or_else(|| panic!("a row without {k}: {r}")).to_string()
    };
    let mut out = String::new();
    match kind {
        "runs" => {
            out.push_str("| split | detector | reasoner | episodes | SR | SPL | soft SPL | DTG (m) |\n|---|---|---|---|---|---|---|---|\n");
            for r in rows {
                let v = summary(&s(r, "run"));
                out.push_str(&format!(
                    "{} {} | {:.1}% | {:.3} | {:.3} | {:.2} |\n",
                    s(r, "label"),
                    v["episodes"],
                    100.0 * f(&v, "sr"),
                    f(&v, "spl"),
                    f(&v, "soft_spl"),
                    f(&v, "distance_to_goal")
                ));
            }
        }
        "pairs" => {
            out.push_str(
                "| A → B | ΔSR (points) | ΔSPL | only A / only B solved | McNemar p |\n|---|---|---|---|---|\n",
            );
            for r in rows {
                let [sr, spl, only, p] = pair(&s(r, "a"), &s(r, "b"));
                out.push_str(&format!("| {} | {sr} | {spl} | {only} | {p} |\n", s(r, "label")));
            }
        }
        "ablation" => {
            out.push_str(
                "| table | row (`--preset`, all with `--reasoner reader`) | paper SR / SPL | reader SR / SPL | Δ SR vs full (points) | Δ SPL vs full | labels / markers read |\n|---|---|---|---|---|---|---|\n",
            );
            let base = table["base"].as_str().unwrap();
            for r in rows {
                let run = s(r, "run");
                let v = summary(&run);
                let (dsr, dspl) = if run == base {
                    ("(base)".to_string(), "(base)".to_string())
                } else {
                    let [sr, spl, ..] = pair(base, &run);
                    (sr, spl)
                };
                out.push_str(&format!(
                    "{} {} | {:.1} / {:.3} | {dsr} | {dspl} | {} |\n",
                    s(r, "label"),
                    s(r, "paper"),
                    100.0 * f(&v, "sr"),
                    f(&v, "spl"),
                    legibility(&v)
                ));
            }
        }
        k => panic!("results/tables.toml: unknown kind {k}"),
    }
    out
}

#[test]
fn the_results_tables_are_made_from_the_committed_results() {
    let spec: toml::Value =
        toml::from_str(&std::fs::read_to_string(root().join("results/tables.toml")).unwrap()).unwrap();
    let tables = spec["table"].as_array().unwrap();
    let bless = std::env::var("TOPVNAV_BLESS_DOCS").is_ok_and(|v| v == "1");
    let docs = ["README.md", "docs/results.md", "docs/deviations.md"];
    let mut texts: Vec<String> = docs.iter().map(|d| std::fs::read_to_string(root().join(d)).unwrap()).collect();
    let mut stale = Vec::new();
    for t in tables {
        let name = t["name"].as_str().unwrap();
        let rendered = render(t);
        let (open, close) = (format!("<!-- results:{name} -->\n"), format!("<!-- /results:{name} -->"));
        let mut found = false;
        for (d, text) in docs.iter().zip(texts.iter_mut()) {
            let mut from = 0;
            while let Some(start) = text[from..].find(&open).map(|i| from + i + open.len()) {
                let end = start + text[start..].find(&close).unwrap_or_else(|| panic!("{d}: {open} is never closed"));
                found = true;
                if text[start..end] != rendered {
                    if bless {
                        text.replace_range(start..end, &rendered);
                    } else {
                        stale.push(format!("{d}: results:{name}"));
                    }
                }
                from = start + rendered.len().min(text.len() - start);
            }
        }
        assert!(found, "results/tables.toml's table {name} is in no document");
    }
    if bless {
        for (d, text) in docs.iter().zip(&texts) {
            std::fs::write(root().join(d), text).unwrap();
        }
    }
    assert!(stale.is_empty(), "tables that differ from results/ (TOPVNAV_BLESS_DOCS=1 to rewrite): {stale:?}");
}
