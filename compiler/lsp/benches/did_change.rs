//! `textDocument/didChange` → `textDocument/publishDiagnostics` for each bundled mission, through the
//! server's message handler (the check of the whole document, the index of its names, the diagnostics
//! converted to LSP): the budget is 10 ms per change.
//!
//! Each iteration sends a change (a comment line added, then removed) and takes the diagnostics the
//! server returns.
//!
//! Measured (2 shared cores, `cargo bench -p amc-lsp`): greenhouse 2.7 ms, labyrinth 2.2 ms,
//! peg_in_hole 2.0 ms per change (criterion's medians).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use amc_lsp::{Server, notification, request};
use criterion::{Criterion, criterion_group, criterion_main};
use lsp_server::Message;
use serde_json::json;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut missions: Vec<_> = std::fs::read_dir(root.join("missions"))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "mission"))
        .collect();
    missions.sort();
    for path in missions {
        let path = path.canonicalize().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let uri = lsp_types::Url::from_file_path(&path).unwrap();
        // The bundled missions import only the embedded stdlib: nothing is read from disk.
        let mut server = Server::new(Box::new(amc_compiler::MemoryLoader::new()));
        server.handle(request(1, "initialize", json!({ "capabilities": {} })));
        let out = server.handle(notification(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": "amc-mission", "version": 1, "text": text } }),
        ));
        assert!(matches!(&out[..], [Message::Notification(n)] if n.params["diagnostics"] == json!([])));
        // A line added and removed: a change of the text that leaves the mission valid (the server
        // checks the whole document either way).
        let variants = [format!("{text}// edited\n"), text.clone()];
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let mut version = 1;
        c.bench_function(&format!("didChange -> publishDiagnostics {stem}"), |b| {
            b.iter(|| {
                version += 1;
                let text = &variants[version % 2];
                let out = server.handle(notification(
                    "textDocument/didChange",
                    json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [{ "text": text }] }),
                ));
                assert_eq!(out.len(), 1);
                std::hint::black_box(out)
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
