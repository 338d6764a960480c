//! The figures README.md and docs/language.md quote are the build's: each is marked
//! `<!-- figure: MISSION.FIELD -->` in the text, and this test builds every mission named (as bundled,
//! or with one setting changed: [`VARIANTS`]) and checks each figure against its `--report json`, to the
//! precision printed. `AMC_UPDATE_DOCS=1` rewrites the figures from the builds instead. The same reports
//! check that the build report's schema table (docs/language.md § 11) names every field.
//!
//! FIELD is a dotted path into the report (`ee_error_m.compensated_max`), or `flight_s` (`duration_s`
//! without the default 1 s hold, which no bundled mission changes), or `joint_acceleration_deg_s2` (the
//! largest joint acceleration the AMC0806 warnings name). The unit printed after the number converts
//! from the field's unit (its name's suffix: `_m`, `_s`, `_rad`, `_deg_s2`).

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use rayon::prelude::*;
use serde_json::Value;

use crate::cli::amc;
use amc_tests::workspace_root;

/// The documents whose figures are checked.
const DOCS: [&str; 2] = ["README.md", "docs/language.md"];

/// `MISSION~VARIANT`: (name, bundled mission, text in it, replacement).
const VARIANTS: &[(&str, &str, &str, &str)] = &[
    (
        "labyrinth~sharp",
        "labyrinth",
        "goal_bias: 5 %, seed: 1 }",
        "goal_bias: 5 %, seed: 1, corner_blend: 0 }",
    ),
    // The smoothing alone, with the repair loop off (its excesses are then AMC0806 warnings).
    (
        "labyrinth~smoothing_0",
        "labyrinth",
        "trajectory { sample_rate: 100 Hz, smoothing: 500 ms }",
        "trajectory { sample_rate: 100 Hz, smoothing: 0 s }\n  compensate { repair_iterations: 0 }",
    ),
    (
        "peg_in_hole~smoothing_0",
        "peg_in_hole",
        "smoothing: 300 ms }\n  simulate   { dynamics_rate: 1 kHz }\n  compensate { task: position }",
        "smoothing: 0 s }\n  simulate   { dynamics_rate: 1 kHz }\n  compensate { task: position, repair_iterations: 0 }",
    ),
    ("peg_in_hole~smoothing_500ms", "peg_in_hole", "smoothing: 300 ms }", "smoothing: 500 ms }"),
    (
        "greenhouse~no_repair",
        "greenhouse",
        "compensate { task: position }",
        "compensate { task: position, repair_iterations: 0 }",
    ),
    // The time-optimal timing repaired by the loop alone.
    ("peg_in_hole~smoothing_0_repaired", "peg_in_hole", "smoothing: 300 ms }", "smoothing: 0 s }"),
];

/// The default `trajectory { hold }` (s), part of the report's `duration_s`.
const HOLD_S: f64 = 1.0;

/// One marked figure: where its number is in its document, the key, the number and unit as printed.
#[derive(Debug, Clone)]
struct Figure {
    doc: &'static str,
    /// Byte range of the number in the document.
    number: std::ops::Range<usize>,
    mission: String,
    field: String,
    printed: String,
    unit: String,
}

const MARK: &str = "<!-- figure: ";

/// Every marked figure of `text`.
fn figures(doc: &'static str, text: &str) -> Vec<Figure> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(at) = text[from..].find(MARK) {
        let key_start = from + at + MARK.len();
        let key_end =
            key_start + text[key_start..].find(" -->").unwrap_or_else(|| panic!("{doc}: unclosed mark"));
        let key = &text[key_start..key_end];
        let (mission, field) =
            key.split_once('.').unwrap_or_else(|| panic!("{doc}: `{key}` is not MISSION.FIELD"));
        let n0 = key_end + " -->".len();
        let n1 = n0 + text[n0..].find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-')).unwrap_or(0);
        let printed = &text[n0..n1];
        assert!(printed.parse::<f64>().is_ok(), "{doc}: `{key}` marks no number (`{printed}`)");
        let rest = text[n1..].strip_prefix(' ').unwrap_or(&text[n1..]);
        let unit: String = rest.chars().take_while(|c| !c.is_whitespace() && !",;)".contains(*c)).collect();
        let unit = unit.trim_end_matches('.').to_string();
        out.push(Figure {
            doc,
            number: n0..n1,
            mission: mission.to_string(),
            field: field.to_string(),
            printed: printed.to_string(),
            unit,
        });
        from = n1;
    }
    out
}

/// `amc build --report json` of a copy of the bundled mission `key` names (with its variant applied).
fn report_of(key: &str) -> Value {
    let (mission, replace) = match VARIANTS.iter().find(|v| v.0 == key) {
        Some((_, mission, old, new)) => (*mission, Some((*old, *new))),
        None => {
            assert!(!key.contains('~'), "variant `{key}` is not in VARIANTS");
            (key, None)
        }
    };
    let mut text = fs::read_to_string(workspace_root().join(format!("missions/{mission}.mission")))
        .unwrap_or_else(|e| panic!("mission `{mission}`: {e}"));
    if let Some((old, new)) = replace {
        assert!(text.contains(old), "{key}: `{old}` is no longer in missions/{mission}.mission");
        text = text.replace(old, new);
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join(format!("{mission}.mission"));
    fs::write(&file, text).expect("write");
    let out = dir.path().join("out");
    let path = |p: &Path| p.to_str().expect("utf-8").to_string();
    let (status, stdout, stderr) =
        amc(&["build", &path(&file), "-o", &path(&out), "--report", "json", "--quiet", "--no-cache"]);
    assert_eq!(status, 0, "{key}: the build failed\n{stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{key}: not JSON ({e}): {stdout}"))
}

/// The field's value in its own unit (that of its name's suffix).
fn value(report: &Value, field: &str) -> f64 {
    match field {
        "flight_s" => report["duration_s"].as_f64().expect("duration_s") - HOLD_S,
        "joint_acceleration_deg_s2" => report["diagnostics"]
            .as_array()
            .expect("diagnostics")
            .iter()
            .filter(|d| d["code"] == "AMC0806")
            .filter_map(|d| {
                let m = d["message"].as_str()?;
                let after = &m[m.find("needs acceleration ")? + "needs acceleration ".len()..];
                after[..after.find('°')?].parse::<f64>().ok()
            })
            .fold(f64::NAN, f64::max),
        path => {
            let v = path.split('.').fold(report, |v, k| &v[k]);
            v.as_f64().unwrap_or_else(|| panic!("`{path}` is not a number in the report: {v}"))
        }
    }
}

/// The factor from the field's unit to the unit printed.
fn scale(field: &str, unit: &str) -> f64 {
    let suffix = field
        .rsplit('.')
        .find_map(|k| ["_deg_s2", "_rad", "_ms", "_m", "_s"].into_iter().find(|s| k.ends_with(s)))
        .unwrap_or_else(|| panic!("`{field}` has no unit in its name"));
    match (suffix, unit) {
        ("_m", "m") | ("_s", "s") | ("_ms", "ms") | ("_deg_s2", "°/s²") => 1.0,
        ("_m", "mm") | ("_s", "ms") => 1e3,
        ("_m", "cm") => 1e2,
        ("_rad", "°") => 180.0 / std::f64::consts::PI,
        _ => panic!("`{field}` cannot be printed in `{unit}`"),
    }
}

/// `x` printed with as many decimals as `like` has.
fn print_like(x: f64, like: &str) -> String {
    let decimals = like.split_once('.').map_or(0, |(_, d)| d.len());
    format!("{x:.decimals$}")
}

/// Every `field` (`a`, `a.b`, `a[].b`) of a successful report, nested objects and arrays of objects
/// expanded; the warnings' `diagnostics` are `amc check`'s format, documented in § 9.
fn report_fields(report: &Value) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in report.as_object().expect("object") {
        out.push(k.clone());
        if k == "diagnostics" {
            continue;
        }
        let nested = match v {
            Value::Object(o) => Some((format!("{k}."), o)),
            Value::Array(a) => a.first().and_then(Value::as_object).map(|o| (format!("{k}[]."), o)),
            _ => None,
        };
        if let Some((prefix, o)) = nested {
            out.extend(o.keys().map(|n| format!("{prefix}{n}")));
        }
    }
    out
}

#[test]
fn every_figure_the_docs_quote_is_the_builds_and_the_report_is_documented() {
    let root = workspace_root();
    let texts: Vec<(&'static str, String)> =
        DOCS.iter().map(|d| (*d, fs::read_to_string(root.join(d)).expect("doc"))).collect();
    let all: Vec<Figure> = texts.iter().flat_map(|(d, t)| figures(d, t)).collect();
    assert!(all.len() >= 10, "the docs mark only {} figures", all.len());
    let mut keys: Vec<&str> = all.iter().map(|f| f.mission.as_str()).collect();
    keys.push("peg_in_hole"); // for the schema table
    keys.sort_unstable();
    keys.dedup();
    let reports: BTreeMap<&str, Value> = keys.par_iter().map(|k| (*k, report_of(k))).collect();

    let update = std::env::var_os("AMC_UPDATE_DOCS").is_some_and(|v| v == "1");
    let mut wrong = Vec::new();
    let mut rewritten: BTreeMap<&str, String> = texts.iter().map(|(d, t)| (*d, t.clone())).collect();
    // From the end, so that the earlier ranges stay valid while rewriting.
    for f in all.iter().rev() {
        let x = value(&reports[f.mission.as_str()], &f.field) * scale(&f.field, &f.unit);
        assert!(x.is_finite(), "{}: `{}.{}` has no value", f.doc, f.mission, f.field);
        let built = print_like(x, &f.printed);
        if built != f.printed {
            wrong.push(format!(
                "{}: {}.{} is {built} {}, the text says {}",
                f.doc, f.mission, f.field, f.unit, f.printed
            ));
            if let Some(text) = rewritten.get_mut(f.doc) {
                text.replace_range(f.number.clone(), &built);
            }
        }
    }
    if update {
        for (doc, text) in &rewritten {
            fs::write(root.join(doc), text).expect("rewrite the doc");
        }
    } else {
        assert!(
            wrong.is_empty(),
            "figures that are not the build's (AMC_UPDATE_DOCS=1 rewrites them):\n{}",
            wrong.join("\n")
        );
    }

    // The schema table of § 11 names every field of a successful report.
    let language = &texts.iter().find(|(d, _)| *d == "docs/language.md").expect("language").1;
    let table = &language[language.find("## 11. The build report").expect("§ 11")..];
    for field in report_fields(&reports["peg_in_hole"]) {
        assert!(table.contains(&format!("`{field}`")), "docs/language.md § 11 does not document `{field}`");
    }
}

#[test]
fn marks_are_read_with_their_number_and_unit() {
    let text = "takes <!-- figure: labyrinth.flight_s -->14.49 s (<!-- figure: labyrinth~sharp.ee_error_m.compensated_max -->2.80 mm), up to <!-- figure: peg_in_hole~smoothing_0.joint_acceleration_deg_s2 -->2937°/s².";
    let f = figures("doc", text);
    let got: Vec<(&str, &str, &str, &str)> = f
        .iter()
        .map(|f| (f.mission.as_str(), f.field.as_str(), f.printed.as_str(), f.unit.as_str()))
        .collect();
    assert_eq!(
        got,
        [
            ("labyrinth", "flight_s", "14.49", "s"),
            ("labyrinth~sharp", "ee_error_m.compensated_max", "2.80", "mm"),
            ("peg_in_hole~smoothing_0", "joint_acceleration_deg_s2", "2937", "°/s²"),
        ]
    );
    assert_eq!(&text[f[0].number.clone()], "14.49");
    assert_eq!(scale("ee_error_m.compensated_max", "mm"), 1e3);
    assert_eq!(print_like(0.0028049 * 1e3, "2.80"), "2.80");
    assert_eq!(print_like(2936.6, "2900"), "2937");
}
