//! Checking every file of `missions/` and `stdlib/` (parse, resolve, lower, solve end-effector
//! waypoints, lint): the target is under 5 ms for all of them together.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use amc_compiler::{MemoryLoader, check};
use criterion::{Criterion, criterion_group, criterion_main};

/// Every `.mission` file under `dir`, as (workspace-relative name, bytes).
fn files(root: &Path, dir: &str) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.join(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().filter_map(|e| e.ok()) {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "mission") {
                let name = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
                out.push((name, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let all: Vec<(String, Vec<u8>)> =
        files(&root, "missions").into_iter().chain(files(&root, "stdlib")).collect();
    let mut loader = MemoryLoader::new();
    for (name, bytes) in &all {
        loader.insert(name, bytes.clone());
    }
    for (name, bytes) in &all {
        let out = check(name, bytes, &loader);
        assert!(!out.has_errors(), "{name} has errors");
    }
    c.bench_function(&format!("check all of missions/ + stdlib/ ({} files)", all.len()), |b| {
        b.iter(|| {
            for (name, bytes) in &all {
                std::hint::black_box(check(name, bytes, &loader));
            }
        })
    });
    for (name, bytes) in all.iter().filter(|(n, _)| n.starts_with("missions/")) {
        c.bench_function(&format!("check {name}"), |b| {
            b.iter(|| std::hint::black_box(check(name, bytes, &loader)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
