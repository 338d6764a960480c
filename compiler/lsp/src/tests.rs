//! Tests of the handlers through [`Server::handle`]: the messages an editor sends, the answers it gets.

use amc_compiler::load::{LoadError, Loader};
use lsp_server::Message;
use lsp_types as lsp;
use serde_json::{Value, json};

use crate::{Server, notification, request};

const PEG: &str = include_str!("../../../missions/peg_in_hole.mission");
const GREENHOUSE: &str = include_str!("../../../missions/greenhouse.mission");

fn uri(path: &str) -> lsp::Url {
    lsp::Url::from_file_path(path).unwrap_or_else(|()| panic!("not absolute: {path}"))
}

/// Reads files from disk, as the `amc` binary's loader does (without its size limit).
struct Disk;

impl Loader for Disk {
    fn read(&self, path: &str) -> Result<Vec<u8>, LoadError> {
        std::fs::read(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => LoadError::NotFound,
            _ => LoadError::Other(e.to_string()),
        })
    }
}

fn started() -> Server {
    let mut s = Server::new(Box::new(Disk));
    let out = s.handle(request(1, "initialize", json!({ "capabilities": {} })));
    assert!(matches!(&out[..], [Message::Response(r)] if r.error.is_none()), "{out:?}");
    s
}

/// Opens `text` as `path` and returns the diagnostics published for it.
fn open(s: &mut Server, path: &str, text: &str) -> Vec<lsp::Diagnostic> {
    let out = s.handle(notification(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri(path), "languageId": "amc-mission", "version": 1, "text": text } }),
    ));
    published(&out, path)
}

fn published(out: &[Message], path: &str) -> Vec<lsp::Diagnostic> {
    out.iter()
        .find_map(|m| match m {
            Message::Notification(n) if n.method == "textDocument/publishDiagnostics" => {
                let p: lsp::PublishDiagnosticsParams = serde_json::from_value(n.params.clone()).ok()?;
                (p.uri == uri(path)).then_some(p.diagnostics)
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("no diagnostics published for {path}: {out:?}"))
}

fn call(s: &mut Server, method: &str, params: Value) -> Result<Value, (i32, String)> {
    let out = s.handle(request(7, method, params));
    match &out[..] {
        [Message::Response(r)] => match &r.error {
            None => Ok(r.result.clone().unwrap_or(Value::Null)),
            Some(e) => Err((e.code, e.message.clone())),
        },
        other => panic!("one response expected: {other:?}"),
    }
}

fn ok(s: &mut Server, method: &str, params: Value) -> Value {
    call(s, method, params).unwrap_or_else(|e| panic!("{method}: {e:?}"))
}

/// The position of the `k`-th occurrence of `needle` in `text` (plus `shift` characters), in UTF-16.
fn pos(text: &str, needle: &str, k: usize, shift: usize) -> lsp::Position {
    let at =
        text.match_indices(needle).nth(k).map(|(i, _)| i).unwrap_or_else(|| panic!("no {needle}")) + shift;
    let idx = crate::text::LineIndex::new(text);
    idx.position(text, at)
}

fn at(path: &str, p: lsp::Position) -> Value {
    json!({ "textDocument": { "uri": uri(path) }, "position": p })
}

#[test]
fn diagnostics_are_the_checkers_with_utf16_ranges_labels_and_explanations() {
    let mut s = started();
    // `é` and `→` before the span: byte columns differ from UTF-16 ones.
    let text = "// é→\nconst cafe = 3 // café\nworld w { bounds: { min: [0, 0, 0] m, max: [1, 1, 1] m }, obstacle o: box { center: [1, 0, 0] m, sise: [1, 1, 1] m } }\n";
    let diags = open(&mut s, "/t/a.mission", text);
    let checked = amc_compiler::check("/t/a.mission", text.as_bytes(), &amc_compiler::MemoryLoader::new());
    assert_eq!(diags.len(), checked.diagnostics.len(), "{diags:#?}");
    assert!(!diags.is_empty());
    for (l, d) in diags.iter().zip(&checked.diagnostics) {
        assert_eq!(l.code, Some(lsp::NumberOrString::String(d.code.code.to_string())));
        assert!(l.message.starts_with(&d.message), "{}", l.message);
        if let Some(h) = &d.help {
            assert!(l.message.contains(&format!("help: {h}")), "{}", l.message);
        }
        let primary = d.primary.as_ref().map(|p| p.message.clone()).unwrap_or_default();
        let related = l.related_information.clone().unwrap_or_default();
        assert!(related.iter().any(|r| r.message == primary), "{related:?}");
        let href = l.code_description.as_ref().map(|c| c.href.to_string()).unwrap_or_default();
        assert_eq!(href, format!("amc-explain:/{}", d.code.code));
        let text = ok(&mut s, crate::VIRTUAL_DOCUMENT, json!({ "uri": href }));
        assert!(text["text"].as_str().unwrap_or("").contains(d.code.explanation.trim()), "{text}");
    }
    // `sise` on line 2, after `café` on the line above and `é→` two lines up: the range counts UTF-16.
    let sise = diags.iter().find(|d| d.message.contains("sise")).expect("unknown field reported");
    assert_eq!(sise.range.start, pos(text, "sise", 0, 0));
    let line = text.lines().nth(2).unwrap_or("");
    assert_eq!(sise.range.start.character as usize, line.find("sise").unwrap_or(0));
    // A non-ASCII character before the span on its own line.
    let line = "world w { bounds: { min: [0, 0, 0] m, max: [1, 1, 1] m }, obstacle r: mesh { file: \"ü→𝛼.stl\", scale: 1 dog } }";
    let diags = open(&mut s, "/t/b.mission", &format!("// ü\n{line}\n"));
    let dog = diags.iter().find(|d| d.message.contains("dog")).expect("unknown unit");
    let column = line[..line.find("dog").unwrap_or(0)].encode_utf16().count() as u32;
    assert_eq!(dog.range.start, lsp::Position::new(1, column));
    assert_ne!(
        column as usize,
        line.find("dog").unwrap_or(0),
        "the line has characters of more than one byte"
    );
}

#[test]
fn secondary_labels_are_related_information() {
    let mut s = started();
    let text = "const a = 1 m\nconst a = 2 m\n";
    let diags = open(&mut s, "/t/dup.mission", text);
    let checked = amc_compiler::check("/t/dup.mission", text.as_bytes(), &amc_compiler::MemoryLoader::new());
    let with_secondary =
        checked.diagnostics.iter().find(|d| !d.secondary.is_empty()).expect("a duplicate has two labels");
    let lsp_d = diags.iter().find(|d| d.message.starts_with(&with_secondary.message)).expect("published");
    let related = lsp_d.related_information.clone().unwrap_or_default();
    for l in &with_secondary.secondary {
        assert!(
            related.iter().any(|r| r.message == l.message && r.location.range.start.line == 0),
            "{related:?}"
        );
    }
}

#[test]
fn hover_shows_quantities_in_si_names_and_codes() {
    let mut s = started();
    let path = "/m/peg_in_hole.mission";
    assert!(open(&mut s, path, PEG).is_empty());
    let h = ok(&mut s, "textDocument/hover", at(path, pos(PEG, "3.5 cm", 0, 1)));
    let v = h["contents"]["value"].as_str().unwrap_or("");
    assert!(v.contains("3.5 cm = 0.035 m"), "{v}");
    let h = ok(&mut s, "textDocument/hover", at(path, pos(PEG, "30 deg/s", 0, 4)));
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains("30 deg/s = 0.523598775598 rad/s"), "{h}");
    let h = ok(&mut s, "textDocument/hover", at(path, pos(PEG, "[0, 0, 1.23] m", 0, 2)));
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains("= [0, 0, 1.23] m"), "{h}");
    // A name: its declaration and file, in this file and in the stdlib.
    let h = ok(&mut s, "textDocument/hover", at(path, pos(PEG, "tube_center,", 0, 2)));
    let v = h["contents"]["value"].as_str().unwrap_or("");
    assert!(v.contains("const tube_center = [2.0, 0, 1.1] m") && v.contains(path), "{v}");
    let h = ok(&mut s, "textDocument/hover", at(path, pos(PEG, "robot: neo_arm3", 0, 8)));
    let v = h["contents"]["value"].as_str().unwrap_or("");
    assert!(v.contains("robot neo_arm3") && v.contains("stdlib/neo_arm3.mission"), "{v}");
    // A diagnostic's code.
    let bad = PEG.replace("max_tilt: 25 deg", "max_tilt: 25");
    let diags = open(&mut s, path, &bad);
    let d = diags.iter().find(|d| d.message.contains("plain number")).expect("missing unit");
    let h = ok(&mut s, "textDocument/hover", at(path, d.range.start));
    let info = amc_compiler::codes::lookup("AMC0303").expect("code");
    assert!(h["contents"]["value"].as_str().unwrap_or("").contains(info.explanation.trim()), "{h}");
}

fn location(v: &Value) -> (String, u32) {
    let l: lsp::Location = serde_json::from_value(v.clone()).unwrap_or_else(|e| panic!("{e}: {v}"));
    (l.uri.to_string(), l.range.start.line)
}

#[test]
fn definitions_and_references_across_files_and_into_the_stdlib() {
    let mut s = started();
    let path = "/m/peg_in_hole.mission";
    open(&mut s, path, PEG);
    let line_of = |needle: &str| PEG[..PEG.find(needle).unwrap_or(0)].matches('\n').count() as u32;
    // A constant.
    let d = ok(&mut s, "textDocument/definition", at(path, pos(PEG, "tube_center,", 0, 1)));
    assert_eq!(location(&d), (uri(path).to_string(), line_of("const tube_center")));
    // The world and a waypoint of `during`.
    let d = ok(&mut s, "textDocument/definition", at(path, pos(PEG, "world: lab", 0, 8)));
    assert_eq!(location(&d).1, line_of("world lab"));
    let d = ok(&mut s, "textDocument/definition", at(path, pos(PEG, "during entry", 0, 8)));
    assert_eq!(location(&d).1, line_of("entry:    end_effector"));
    // An obstacle named in a constraint.
    let d = ok(&mut s, "textDocument/definition", at(path, pos(PEG, "tube.bore", 0, 1)));
    assert_eq!(location(&d).1, line_of("obstacle tube:"));
    // Into the stdlib, then from the stdlib's virtual document onwards.
    let d = ok(&mut s, "textDocument/definition", at(path, pos(PEG, "robot: neo_arm3", 0, 9)));
    let (u, line) = location(&d);
    assert_eq!(u, "amc-stdlib:/neo_arm3.mission");
    let lib = amc_compiler::stdlib::source("neo_arm3").unwrap_or("");
    assert!(lib.lines().nth(line as usize).unwrap_or("").contains("robot neo_arm3"));
    let stdlib = json!({ "uri": u });
    let uav_at = pos(lib, "uav: asctec_neo", 0, 6);
    let d = ok(&mut s, "textDocument/definition", json!({ "textDocument": stdlib, "position": uav_at }));
    assert_eq!(location(&d).0, "amc-stdlib:/asctec_neo.mission");
    // References of a constant used three times, with and without the declaration.
    let refs = ok(
        &mut s,
        "textDocument/references",
        json!({ "textDocument": { "uri": uri(path) }, "position": pos(PEG, "tube_mouth_x", 0, 1), "context": { "includeDeclaration": true } }),
    );
    let refs: Vec<lsp::Location> = serde_json::from_value(refs).unwrap_or_default();
    assert_eq!(refs.len(), 4, "{refs:?}");
    let refs = ok(
        &mut s,
        "textDocument/references",
        json!({ "textDocument": { "uri": uri(path) }, "position": pos(PEG, "entry:", 0, 1), "context": { "includeDeclaration": false } }),
    );
    let refs: Vec<lsp::Location> = serde_json::from_value(refs).unwrap_or_default();
    assert_eq!(refs.len(), 1, "`entry` is used once, in `during`: {refs:?}");
    assert_eq!(refs[0].range.start, pos(PEG, "entry..", 0, 0));
}

#[test]
fn imports_come_from_the_editor_when_open_and_from_disk_otherwise() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let root = dir.path().to_string_lossy().to_string();
    let lib = format!("{root}/lib.mission");
    let main = format!("{root}/main.mission");
    std::fs::write(&lib, "const reach = 2 m\n").unwrap_or_else(|e| panic!("{e}"));
    let text = "use \"lib.mission\"\nconst far = reach * 2\n";
    let mut s = started();
    let diags = open(&mut s, &main, text);
    assert!(diags.iter().all(|d| !d.message.contains("reach")), "{diags:?}");
    let d = ok(&mut s, "textDocument/definition", at(&main, pos(text, "reach", 0, 1)));
    assert_eq!(location(&d), (uri(&lib).to_string(), 0));
    // The editor's unsaved version of the import wins over the disk's: `reach` is gone there.
    let out = s.handle(notification(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri(&lib), "languageId": "amc-mission", "version": 1, "text": "\n\nconst other = 1 m\n" } }),
    ));
    let diags = published(&out, &main);
    assert!(diags.iter().any(|d| d.message.contains("reach")), "{diags:?}");
    // Unsaved changes of the document itself.
    let out = s.handle(notification(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": uri(&main), "version": 2 }, "contentChanges": [{ "text": "use \"lib.mission\"\nconst far = other * 2\n" }] }),
    ));
    assert!(published(&out, &main).is_empty());
}

fn labels(v: &Value) -> Vec<String> {
    let items: Vec<lsp::CompletionItem> = serde_json::from_value(v.clone()).unwrap_or_default();
    items.into_iter().map(|i| i.label).collect()
}

#[test]
fn completion_offers_fields_units_names_and_waypoints() {
    let mut s = started();
    let path = "/m/c.mission";
    // Field names of a waypoint's `config`, from the checker's specs.
    let text = "use stdlib::neo_arm3\nmission m {\n  robot: neo_arm3\n  waypoints {\n    a: config { position: [0, 0, 1] m, ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "m, ", 0, 3))));
    assert_eq!(l, ["position", "yaw", "arm"]);
    // Top-level keywords, mission sections.
    let text = "\n";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, lsp::Position::new(0, 0))));
    assert!(l.contains(&"mission".to_string()) && l.contains(&"use".to_string()), "{l:?}");
    // Units fitting the field's dimension.
    let text = "uav u {\n  mass: 3 ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "3 ", 0, 2))));
    assert!(
        l.contains(&"kg".to_string()) && l.contains(&"g".to_string()) && !l.contains(&"m".to_string()),
        "{l:?}"
    );
    // Per entry of a vector whose entries differ: x, y, z in m/s, yaw in deg/s.
    let text = "mission m {\n  limits { velocity: [1 m/s, 1 m/s, 1 m/s, 30 ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "30 ", 0, 3))));
    assert_eq!(l.first().map(String::as_str), Some("deg/s"), "{l:?}");
    assert!(l.contains(&"rad/s".to_string()) && !l.contains(&"m/s".to_string()), "{l:?}");
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "1 ", 0, 2))));
    assert!(l.contains(&"m/s".to_string()) && l.contains(&"cm/s".to_string()), "{l:?}");
    // Names in scope after `robot:` and after an expression's start.
    let text = "use stdlib::neo_arm3\nconst h = 1 m\nmission m {\n  robot: ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "robot: ", 0, 7))));
    assert_eq!(l, ["neo_arm3"]);
    // Waypoints after `during`, while the mission is being typed (broken).
    let text = "mission m {\n  waypoints {\n    start: config { position: [0, 0, 1] m }\n    goal: config { position: [1, 0, 1] m }\n  }\n  constraint c: body height <= 2 m during ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "during ", 0, 7))));
    assert_eq!(l, ["start", "goal"]);
    // Constants in a value.
    let text = "const h = 1 m\nconst k = 2 m\nworld w { bounds: { min: [0, 0, 0] m, max: [1, 1, ";
    open(&mut s, path, text);
    let l = labels(&ok(&mut s, "textDocument/completion", at(path, pos(text, "1, ", 1, 3))));
    assert_eq!(l, ["h", "k"]);
}

#[test]
fn outline_lists_items_waypoints_obstacles() {
    let mut s = started();
    let path = "/m/greenhouse.mission";
    open(&mut s, path, GREENHOUSE);
    let v = ok(&mut s, "textDocument/documentSymbol", json!({ "textDocument": { "uri": uri(path) } }));
    let symbols: Vec<lsp::DocumentSymbol> = serde_json::from_value(v).unwrap_or_default();
    let names: Vec<&str> = symbols.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(&names[..4], ["row_y", "plant_z", "plant_radius", "plant_height"]);
    let world = symbols
        .iter()
        .find(|s| s.name == "greenhouse" && s.detail.as_deref() == Some("world"))
        .expect("world");
    let kids: Vec<&str> = world.children.iter().flatten().map(|c| c.name.as_str()).collect();
    assert!(kids.contains(&"canopy") && kids.contains(&"s10"), "{kids:?}");
    let mission = symbols.iter().find(|s| s.detail.as_deref() == Some("mission")).expect("mission");
    assert!(mission.children.iter().flatten().any(|c| c.detail.as_deref() == Some("waypoint")));
}

#[test]
fn formatting_is_amc_fmts() {
    let mut s = started();
    let path = "/m/f.mission";
    let text = "const  a=1 m\nworld w {bounds: { min: [0,0,0] m, max: [1,1,1] m }}\n";
    open(&mut s, path, text);
    let v = ok(
        &mut s,
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri(path) }, "options": { "tabSize": 2, "insertSpaces": true } }),
    );
    let edits: Vec<lsp::TextEdit> = serde_json::from_value(v).unwrap_or_default();
    assert_eq!(edits.len(), 1);
    assert_eq!(Ok(edits[0].new_text.clone()), amc_grammar::format(text));
    // Formatted and broken files get no edits.
    open(&mut s, path, PEG);
    let v = ok(
        &mut s,
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri(path) }, "options": { "tabSize": 2, "insertSpaces": true } }),
    );
    assert_eq!(v, json!([]));
    open(&mut s, path, "world {{{");
    let v = ok(
        &mut s,
        "textDocument/formatting",
        json!({ "textDocument": { "uri": uri(path) }, "options": { "tabSize": 2, "insertSpaces": true } }),
    );
    assert_eq!(v, json!([]));
}

/// Applies the quick fix offered for the first diagnostic whose message contains `what`.
fn fix(s: &mut Server, path: &str, text: &str, what: &str) -> String {
    let diags = open(s, path, text);
    let d = diags
        .iter()
        .find(|d| d.message.contains(what))
        .unwrap_or_else(|| panic!("no `{what}` in {diags:#?}"));
    let v = ok(
        s,
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": uri(path) }, "range": d.range, "context": { "diagnostics": [d] } }),
    );
    let actions: Vec<lsp::CodeAction> = serde_json::from_value(v).unwrap_or_default();
    let action = actions.first().unwrap_or_else(|| panic!("no fix for `{what}`"));
    let edits = action
        .edit
        .as_ref()
        .and_then(|e| e.changes.as_ref())
        .and_then(|c| c.get(&uri(path)))
        .cloned()
        .unwrap_or_default();
    assert_eq!(edits.len(), 1);
    let idx = crate::text::LineIndex::new(text);
    let (a, b) = (idx.offset(text, edits[0].range.start), idx.offset(text, edits[0].range.end));
    let mut out = text.to_string();
    out.replace_range(a..b, &edits[0].new_text);
    out
}

#[test]
fn code_actions_apply_the_fix_its() {
    let mut s = started();
    let p = "/m/fix.mission";
    let base = |body: &str| {
        format!(
            "use stdlib::neo_arm3\nworld lab {{ bounds: {{ min: [-1, -1, 0] m, max: [3, 1, 2] m }} }}\nmission hop {{\n  robot: neo_arm3\n  world: lab\n  waypoints {{\n    a: config {{ position: [0, 0, 1] m, arm: [-90, -30, -60] deg }}\n    b: config {{ position: [1, 0, 1] m, arm: [-90, -30, -60] deg }}\n  }}\n{body}}}\n"
        )
    };
    let clean = base("");
    assert!(open(&mut s, p, &clean).is_empty());
    // Missing unit.
    let fixed = fix(&mut s, p, &base("  limits { max_tilt: 25 }\n"), "plain number");
    assert_eq!(fixed, base("  limits { max_tilt: 25 deg }\n"));
    // Did you mean (a field, a name, a unit, a waypoint).
    assert_eq!(
        fix(&mut s, p, &base("  limits { max_tlit: 25 deg }\n"), "max_tlit"),
        base("  limits { max_tilt: 25 deg }\n")
    );
    assert_eq!(fix(&mut s, p, &clean.replace("world: lab", "world: lob"), "lob"), clean);
    assert_eq!(
        fix(&mut s, p, &base("  limits { max_tilt: 25 degs }\n"), "degs"),
        base("  limits { max_tilt: 25 deg }\n")
    );
    let during = |w: &str| base(&format!("  constraint c: body height <= 2 m during a..{w}\n"));
    assert_eq!(fix(&mut s, p, &during("bb"), "bb"), during("b"));
    // The missing comma and the missing `|`.
    assert_eq!(
        fix(&mut s, p, &base("  limits { max_tilt: 25 deg\n  }\n  plan { seed: 7 range: 0.3 m }\n"), "`,`"),
        base("  limits { max_tilt: 25 deg\n  }\n  plan { seed: 7, range: 0.3 m }\n")
    );
    let arm = |row: &str| {
        format!(
            "arm a {{\n  mount: {{ position: [0, 0, 0] m, rpy: [0, 0, 0] deg }}\n  dh standard {{\n    | theta | d | alpha | a | joint |\n{row}\n  }}\n}}\n"
        )
    };
    let fixed = fix(&mut s, p, &arm("    | 0 deg | 0 m | 0 deg | 0.1 m | revolute q1"), "`|`");
    assert!(fixed.contains("| 0 deg | 0 m | 0 deg | 0.1 m | revolute q1 |"), "{fixed}");
    // The unsigned axis.
    let axis = |a: &str| {
        format!(
            "world w {{ bounds: {{ min: [0, 0, 0] m, max: [4, 4, 4] m }}, obstacle c: cylinder {{ center: [1, 1, 1] m, radius: 1 cm, length: 1 m, axis: {a} }} }}\n"
        )
    };
    assert_eq!(fix(&mut s, p, &axis("x"), "sign"), axis("+x"));
}

#[test]
fn garbage_and_malformed_requests_get_errors_or_diagnostics() {
    let mut s = started();
    // A document of random bytes (not UTF-8 once lossily decoded, control characters, deep nesting).
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut garbage = String::new();
    for _ in 0..4000 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        garbage.push(char::from_u32((seed % 0x3000) as u32).unwrap_or('{'));
    }
    garbage.push_str(&"{[(".repeat(500));
    let diags = open(&mut s, "/g/x.mission", &garbage);
    assert!(!diags.is_empty());
    for method in ["textDocument/hover", "textDocument/definition", "textDocument/completion"] {
        for p in
            [lsp::Position::new(0, 5), lsp::Position::new(3, 9999), lsp::Position::new(u32::MAX, u32::MAX)]
        {
            assert!(call(&mut s, method, at("/g/x.mission", p)).is_ok(), "{method} {p:?}");
        }
    }
    assert!(call(&mut s, "textDocument/codeAction", json!({ "textDocument": { "uri": uri("/g/x.mission") }, "range": { "start": { "line": 9, "character": 0 }, "end": { "line": 0, "character": 0 } }, "context": { "diagnostics": [] } })).is_ok());
    // Wrong params, unknown methods, documents never opened.
    assert_eq!(call(&mut s, "textDocument/hover", json!({ "nope": 1 })).map_err(|e| e.0), Err(-32602));
    assert_eq!(call(&mut s, "textDocument/hover", json!([1, 2])).map_err(|e| e.0), Err(-32602));
    assert_eq!(call(&mut s, "amc/nothing", json!({})).map_err(|e| e.0), Err(-32601));
    assert_eq!(
        call(&mut s, "textDocument/hover", at("/never/opened.mission", lsp::Position::new(0, 0)))
            .map_err(|e| e.0),
        Err(-32602)
    );
    assert!(s.handle(notification("textDocument/didChange", json!({ "bad": true }))).is_empty());
    assert!(s.handle(notification("unknown/notification", json!(null))).is_empty());
    // Over the wire: not JSON, not JSON-RPC, no header, then a real request: each gets an answer.
    let mut wire = Vec::new();
    for body in ["{not json", "[1, 2, 3]", "\u{0}\u{1}binary"] {
        wire.extend(format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes());
    }
    wire.extend(b"garbage header line\r\n");
    for m in [
        request(1, "initialize", json!({ "capabilities": {} })),
        request(2, "shutdown", Value::Null),
        notification("exit", Value::Null),
    ] {
        m.write(&mut wire).unwrap_or_else(|e| panic!("{e}"));
    }
    let mut out = Vec::new();
    let code = crate::serve(&mut wire.as_slice(), &mut out, Box::new(Disk)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(code, 0);
    let out = String::from_utf8_lossy(&out);
    assert_eq!(out.matches("\"code\":-32700").count(), 2, "{out}");
    assert_eq!(out.matches("\"code\":-32600").count(), 1, "{out}");
    assert!(out.contains("\"capabilities\""), "{out}");
    // Before `initialize`, requests are refused.
    let mut fresh = Server::new(Box::new(Disk));
    assert_eq!(
        call(&mut fresh, "textDocument/hover", at("/g/x.mission", lsp::Position::new(0, 0))).map_err(|e| e.0),
        Err(-32002)
    );
}

/// Every `publishDiagnostics` of `out`: (path, messages).
fn all_published(out: &[Message]) -> Vec<(String, Vec<String>)> {
    out.iter()
        .filter_map(|m| match m {
            Message::Notification(n) if n.method == "textDocument/publishDiagnostics" => {
                let p: lsp::PublishDiagnosticsParams = serde_json::from_value(n.params.clone()).ok()?;
                let path = p.uri.to_file_path().ok()?.to_string_lossy().to_string();
                Some((path, p.diagnostics.into_iter().map(|d| d.message).collect()))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn diagnostics_of_an_imported_file_are_published_at_that_file_until_they_are_gone() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let root = dir.path().to_string_lossy().to_string();
    let (lib, main, other) =
        (format!("{root}/lib.mission"), format!("{root}/main.mission"), format!("{root}/other.mission"));
    std::fs::write(&lib, "const reach = 2 m\nconst broken = nowhere * 2\n").unwrap_or_else(|e| panic!("{e}"));
    let text = "use \"lib.mission\"\nconst far = reach * 2\n";
    let mut s = started();
    let out = s.handle(notification(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri(&main), "languageId": "amc-mission", "version": 1, "text": text } }),
    ));
    // The document itself is clean; the error is shown where it is, in the (unopened) import.
    assert!(published(&out, &main).is_empty(), "{out:?}");
    let in_lib = published(&out, &lib);
    assert_eq!(in_lib.len(), 1, "{in_lib:?}");
    assert!(in_lib[0].message.contains("nowhere"), "{in_lib:?}");
    assert_eq!(in_lib[0].range.start.line, 1);
    // A second document importing the same file: the error once, not once per importer.
    let out = s.handle(notification(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri(&other), "languageId": "amc-mission", "version": 1, "text": text } }),
    ));
    assert_eq!(published(&out, &lib).len(), 1, "{out:?}");
    // The import fixed in the editor (unsaved): its list is emptied.
    let out = s.handle(notification(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": uri(&lib), "languageId": "amc-mission", "version": 1, "text": "const reach = 2 m\n" } }),
    ));
    assert!(published(&out, &lib).is_empty(), "{out:?}");
    // Closed again, the disk's broken version is what the importers read: the error is back.
    let out =
        s.handle(notification("textDocument/didClose", json!({ "textDocument": { "uri": uri(&lib) } })));
    assert_eq!(published(&out, &lib).len(), 1, "{out:?}");
    // No document imports it any more: cleared, and nothing else is sent for it.
    for path in [&main, &other] {
        let out = s.handle(notification(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri(path), "version": 2 }, "contentChanges": [{ "text": "const far = 4 m\n" }] }),
        ));
        if path == &other {
            assert!(published(&out, &lib).is_empty(), "{out:?}");
        }
    }
    let out =
        s.handle(notification("textDocument/didClose", json!({ "textDocument": { "uri": uri(&main) } })));
    let sent = all_published(&out);
    assert!(sent.iter().all(|(p, _)| p != &lib), "{sent:?}");
    assert!(sent.contains(&(main.clone(), Vec::new())), "the closed document is cleared: {sent:?}");
}
