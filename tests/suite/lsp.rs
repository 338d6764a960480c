//! `amc lsp` end to end: a real LSP client (pytest-lsp, from tests/python/requirements.txt in the test
//! venv, `$AMC_PYTHON`) drives the `amc` binary through a whole session on each bundled mission
//! (tests/python/lsp/test_amc_lsp.py); and the VS Code extension's TextMate grammar tokenises the
//! bundled missions as its committed snapshots say (vscode-textmate and vscode-oniguruma from
//! editors/vscode/node_modules, installed by scripts/test with `npm ci`). Both fail, never skip, when
//! their tools are missing.

use std::path::PathBuf;
use std::process::Command;

use amc_tests::workspace_root;

/// The `amc` binary `cargo test --workspace` builds beside this suite binary.
fn amc_binary() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    let amc = exe.parent().and_then(|deps| deps.parent()).map(|dir| dir.join("amc")).unwrap_or_default();
    assert!(amc.is_file(), "{} is missing: build it first (`cargo build -p amc-cli`)", amc.display());
    amc
}

#[test]
fn a_real_lsp_client_drives_amc_lsp_through_sessions_on_the_bundled_missions() {
    let python = crate::bag::python();
    let output = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "-c"])
        .arg(workspace_root().join("tests/python/lsp/pytest.ini"))
        .arg(workspace_root().join("tests/python/lsp"))
        .env("AMC_BIN", amc_binary())
        .env("AMC_ROOT", workspace_root())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "pytest failed:\n{stdout}\n{stderr}");
    let missions = std::fs::read_dir(workspace_root().join("missions"))
        .map(|d| {
            d.filter_map(Result::ok).filter(|e| e.path().extension().is_some_and(|x| x == "mission")).count()
        })
        .unwrap_or(0);
    assert!(missions >= 3);
    assert!(stdout.contains(&format!("{} passed", missions + 1)), "every session ran:\n{stdout}");
    assert!(!stdout.contains("skipped"), "{stdout}");
}

/// The real `amc lsp` process, fed random bytes, payloads that are not JSON or not JSON-RPC, unknown
/// methods and wrong params, answers each and still completes a clean session (exit status 0).
#[test]
fn amc_lsp_survives_garbage_on_its_stdin() {
    use std::io::Write;
    let mut child = Command::new(amc_binary())
        .arg("lsp")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start amc lsp: {e}"));
    let frame = |body: &str| format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes();
    let mut input = Vec::new();
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut noise = Vec::new();
    for _ in 0..2000 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        noise.push((seed & 0xff) as u8);
    }
    // Random bytes with no frame, then framed ones.
    input.extend(noise.iter().filter(|b| **b != b'\n'));
    input.extend(b"\r\n\r\n");
    input.extend(format!("Content-Length: {}\r\n\r\n", noise.len()).into_bytes());
    input.extend(&noise);
    input.extend(frame(
        "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"initialize\",\"params\":{\"capabilities\":{}}}",
    ));
    input.extend(frame("{not json"));
    input.extend(frame("{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"amc/nothing\",\"params\":{}}"));
    input.extend(frame(
        "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"textDocument/hover\",\"params\":{\"textDocument\":3}}",
    ));
    input.extend(frame("{\"jsonrpc\":\"2.0\",\"method\":\"textDocument/didOpen\",\"params\":{\"textDocument\":{\"uri\":\"file:///g.mission\",\"languageId\":\"amc-mission\",\"version\":1,\"text\":\"\\u0000{{{ mission\"}}}"));
    input.extend(frame("{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"textDocument/hover\",\"params\":{\"textDocument\":{\"uri\":\"file:///g.mission\"},\"position\":{\"line\":4000000000,\"character\":4000000000}}}"));
    input.extend(frame("{\"jsonrpc\":\"2.0\",\"id\":5,\"method\":\"shutdown\"}"));
    input.extend(frame("{\"jsonrpc\":\"2.0\",\"method\":\"exit\"}"));
    let mut stdin = child.stdin.take().unwrap_or_else(|| panic!("no stdin"));
    let writer = std::thread::spawn(move || {
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    let _ = writer.join();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for needle in [
        "\"id\":1,\"result\":{\"capabilities\"",
        "\"code\":-32700",
        "\"id\":2,\"error\":{\"code\":-32601",
        "\"id\":3,\"error\":{\"code\":-32602",
        "textDocument/publishDiagnostics",
        "\"id\":4,\"result\":",
        "\"id\":5,\"result\":null",
    ] {
        assert!(stdout.contains(needle), "no `{needle}` in {stdout}");
    }
}

/// The VS Code extension's TextMate grammar (editors/vscode/syntaxes/) tokenises each bundled mission
/// as its snapshot says, through vscode-textmate and vscode-oniguruma (what VS Code runs).
#[test]
fn the_vscode_grammar_tokenises_the_bundled_missions_as_snapshotted() {
    let ext = workspace_root().join("editors/vscode");
    for package in ["vscode-textmate", "vscode-oniguruma"] {
        assert!(
            ext.join("node_modules").join(package).join("package.json").is_file(),
            "{package} is not installed in editors/vscode/node_modules: scripts/test installs it (`npm ci`)"
        );
    }
    let mut missions: Vec<PathBuf> = std::fs::read_dir(workspace_root().join("missions"))
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "mission"))
                .collect()
        })
        .unwrap_or_default();
    missions.sort();
    assert!(missions.len() >= 3);
    let output = Command::new("node")
        .arg(ext.join("test/tokenize.mjs"))
        .args(&missions)
        .output()
        .unwrap_or_else(|e| panic!("cannot run node: {e}"));
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let tokens: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(tokens.len(), missions.len());
    for (stem, text) in tokens {
        let text = text.as_str().unwrap_or_default();
        assert!(text.contains("=keyword.other.unit") && text.contains("=storage.type"), "{stem}: {text}");
        insta::assert_snapshot!(format!("vscode_tokens_{stem}"), text);
    }
}
