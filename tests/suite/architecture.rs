//! The architecture's invariants that the code's structure holds (ARCHITECTURE.md, "Invariants"),
//! checked on the structure itself: the crate graph.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace's root directory.
fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The names of the packages `package` depends on, directly or not, through normal dependencies
/// (`cargo tree -e normal`: what a user of the library compiles).
fn normal_dependencies(package: &str) -> Vec<String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(workspace())
        .args(["tree", "--offline", "--locked", "-e", "normal", "--prefix", "none", "-p", package])
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree -p {package}: {}", String::from_utf8_lossy(&out.stderr));
    let mut names: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|line| line.split_whitespace().next())
        .map(str::to_string)
        .collect();
    names.sort();
    names.dedup();
    names
}

/// The crates through which a program reaches the terminal, the file system's extras or the network.
const IO_CRATES: [&str; 5] = ["clap", "rustix", "futures", "ros2-client", "amc-cli"];

#[test]
fn only_the_cli_crate_depends_on_io_crates() {
    for library in ["amc-grammar", "amc-compiler", "amc-runtime", "amc-lsp"] {
        let deps = normal_dependencies(library);
        assert!(deps.iter().any(|d| d == library), "{library} is not in its own tree: {deps:?}");
        let io: Vec<&String> = deps.iter().filter(|d| IO_CRATES.contains(&d.as_str())).collect();
        assert!(io.is_empty(), "{library} depends on {io:?}; only amc-cli may do file or network IO");
    }
    // The same query sees them where they are.
    let cli = normal_dependencies("amc-cli");
    for name in ["clap", "rustix", "futures", "ros2-client", "amc-compiler"] {
        assert!(cli.iter().any(|d| d == name), "amc-cli without {name}: {cli:?}");
    }
}

/// The runtime's modules (paths under `runtime/src`) by rank: a module may use only modules of a lower
/// rank, its own submodules, and crates below the runtime. The layers are `base`, `body`, `collision`,
/// `stages` and `output` (side by side), `pipeline`; inside a layer the ranks order its modules
/// (kinematics before dynamics, planning before placement, the graph before its executor). A module
/// that is not listed fails the check: a new module gets its place here.
const RUNTIME_RANKS: &[(&str, u32)] = &[
    ("base::math", 0),
    ("base::model", 1),
    ("body::kinematics", 2),
    ("body::actuation", 3),
    ("body::dynamics", 3),
    ("body::ik", 3),
    ("body::urdf", 3),
    ("collision", 4),
    ("stages::planning", 5),
    ("stages::sim", 5),
    ("output::emit", 5),
    ("output::plot", 5),
    ("stages::placement", 6),
    ("stages::compensation", 6),
    ("pipeline::graph", 7),
    ("pipeline::executor", 8),
    ("pipeline", 9),
    ("sweep", 10),
];

/// Files that only declare a layer's modules (and document them).
const LAYER_ROOTS: [&str; 5] = ["lib.rs", "base/mod.rs", "body/mod.rs", "stages/mod.rs", "output/mod.rs"];

/// The ranked module a path (segments after `crate::`) lies in, and its rank: the longest listed
/// prefix. A layer's root itself (`crate::stages`) counts as its highest module.
fn rank_of(path: &[String]) -> Option<(String, u32)> {
    let joined = path.join("::");
    let longest = RUNTIME_RANKS
        .iter()
        .filter(|(unit, _)| joined == *unit || joined.starts_with(&format!("{unit}::")))
        .max_by_key(|(unit, _)| unit.len());
    if let Some((unit, rank)) = longest {
        return Some((unit.to_string(), *rank));
    }
    let layer = path.first()?;
    RUNTIME_RANKS
        .iter()
        .filter(|(unit, _)| unit.split("::").next() == Some(layer.as_str()))
        .map(|(_, rank)| (layer.clone(), *rank))
        .max_by_key(|(_, rank)| *rank)
}

/// The module path of a file under `runtime/src` (`body/kinematics/arm_chain.rs` →
/// `body::kinematics::arm_chain`, `pipeline/mod.rs` → `pipeline`).
fn module_of(file: &str) -> Vec<String> {
    let stem = file.strip_suffix(".rs").unwrap_or(file);
    let mut path: Vec<String> = stem.split('/').map(str::to_string).collect();
    if path.last().is_some_and(|last| last == "mod") {
        path.pop();
    }
    path
}

/// The identifier segments of a path at the start of `text`, up to two, and every path of a
/// `{...}` group there (nested groups too).
fn paths_at(text: &str, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    let mut rest = text;
    loop {
        let ident: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
        if !ident.is_empty() {
            rest = &rest[ident.len()..];
            path.push(ident);
            match rest.strip_prefix("::") {
                Some(after) => rest = after,
                None => break,
            }
        } else if let Some(group) = rest.strip_prefix('{') {
            // Split the group at its top-level commas.
            let (mut depth, mut start) = (0usize, 0usize);
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        paths_at(group[start..i].trim_start(), &path, out);
                        return;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        paths_at(group[start..i].trim_start(), &path, out);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            return;
        } else {
            break;
        }
    }
    if path.len() > prefix.len() || prefix.is_empty() {
        out.push(path);
    }
}

/// Every path of the runtime that the text of the file at module path `module` names, from the crate
/// root: `crate::…` (and `amc_runtime::…` in doc examples) and `super::…` resolved against `module`,
/// in code and in comments (intra-doc links) alike.
fn references(module: &[String], text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for line in text.lines() {
        for root in ["crate::", "amc_runtime::"] {
            for (at, _) in line.match_indices(root) {
                let before = line[..at].chars().next_back();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
                    continue;
                }
                paths_at(&line[at + root.len()..], &[], &mut out);
            }
        }
        for (at, _) in line.match_indices("super::") {
            let before = line[..at].chars().next_back();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            // `super` of module `a::b` (file `a/b.rs` or `a/b/mod.rs`) is `a`.
            let mut base: Vec<String> = module.to_vec();
            base.pop();
            let mut rest = &line[at + "super::".len()..];
            while let Some(after) = rest.strip_prefix("super::") {
                base.pop();
                rest = after;
            }
            paths_at(rest, &base, &mut out);
        }
    }
    out
}

/// The references of one file that go to a module of the same or a higher rank than its own.
fn upward(file: &str, text: &str) -> Result<Vec<String>, String> {
    let module = module_of(file);
    let Some((unit, rank)) = rank_of(&module) else {
        return Err(format!("runtime/src/{file} is in no layer: give its module a rank in RUNTIME_RANKS"));
    };
    let mut found = Vec::new();
    for path in references(&module, text) {
        let Some((target, target_rank)) = rank_of(&path) else { continue };
        if target != unit && target_rank >= rank {
            found.push(format!(
                "runtime/src/{file} ({unit}, rank {rank}) uses {} (rank {target_rank})",
                path.join("::")
            ));
        }
    }
    Ok(found)
}

/// Every `.rs` file under `dir`, as paths relative to `root` with `/`.
fn rust_files(root: &Path, dir: &Path, out: &mut Vec<String>) {
    let mut entries: Vec<_> =
        std::fs::read_dir(dir).expect("read runtime/src").map(|e| e.expect("entry").path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(root, &path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            let rel = path.strip_prefix(root).expect("under root");
            out.push(rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/"));
        }
    }
}

#[test]
fn the_runtime_layers_use_only_the_layers_below_them() {
    let root = workspace().join("runtime/src");
    let mut files = Vec::new();
    rust_files(&root, &root, &mut files);
    assert!(files.len() > 50, "the runtime's sources: {files:?}");
    let mut problems = Vec::new();
    for file in files.iter().filter(|f| !LAYER_ROOTS.contains(&f.as_str())) {
        let text = std::fs::read_to_string(root.join(file)).expect("read a runtime source");
        match upward(file, &text) {
            Ok(found) => problems.extend(found),
            Err(e) => problems.push(e),
        }
    }
    assert!(problems.is_empty(), "upward dependencies:\n{}", problems.join("\n"));
}

#[test]
fn the_layer_check_sees_upward_uses_in_every_form() {
    let up = |file: &str, text: &str| upward(file, text).expect("a ranked module");
    // The cycle this check was written against: kinematics took its angle type from dynamics.
    assert_eq!(up("body/kinematics/arm_chain.rs", "use crate::body::dynamics::{JointAngle, NEAR};").len(), 2);
    assert!(up("body/kinematics/arm_chain.rs", "use crate::base::math::{JointAngle, NEAR};").is_empty());
    assert!(up("body/kinematics/arm_chain.rs", "use super::chain::Chain;").is_empty(), "its own layer unit");
    // Groups, nested groups, intra-doc links, `super::super` and the whole layer.
    assert_eq!(
        up("base/model/settings.rs", "use crate::{base::math::Vec3, stages::{sim, planning}};").len(),
        2
    );
    assert_eq!(up("base/model/settings.rs", "/// ([`crate::stages::planning::dexterity`])").len(), 1);
    assert_eq!(up("body/dynamics/spatial.rs", "use super::super::ik::Solver;").len(), 1);
    assert_eq!(up("collision/robot.rs", "/// see [`crate::pipeline`]").len(), 1);
    assert!(up("pipeline/timing.rs", "use crate::pipeline::graph::StageKind;").is_empty());
    assert_eq!(up("pipeline/graph.rs", "/// [`crate::pipeline::executor`] runs it").len(), 1);
    // Siblings of one rank do not know each other.
    assert_eq!(up("output/emit/content.rs", "use crate::stages::sim::SimulatedTrajectory;").len(), 1);
    assert!(upward("newlayer/thing.rs", "").is_err(), "an unranked module is reported");
}
