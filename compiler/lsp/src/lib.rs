//! `amc lsp`: the mission language's server, speaking the Language Server Protocol over stdio.
//!
//! Built on `lsp-server`'s message types and `lsp-types` (the crates rust-analyzer is built on) and on
//! the compiler library: every open document is checked whole on open and on every change (a check of
//! a bundled mission takes well under the 10 ms budget, see `benches/did_change.rs`), and each request
//! is answered from the last [`analysis::Analysis`] of its document. Its only IO is stdio and reading
//! the files a mission imports, through a loader that prefers the editor's open documents and reads
//! the rest through the loader its caller gives ([`analysis::EditorLoader`]; the `amc` binary's
//! file-system loader), so the server itself does no file IO. The embedded stdlib and the codes' explanations are served as
//! read-only virtual documents (`amc-stdlib:/neo_arm3.mission`, `amc-explain:/AMC0303`) through the
//! custom request `amc/virtualDocument` and LSP 3.18's `workspace/textDocumentContent`.
//!
//! [`Server::handle`] turns one incoming message into the messages to send, so the handlers are
//! tested without a transport; [`run_stdio`] is the transport: a framing reader that answers a
//! malformed payload with a JSON-RPC error and goes on (a crash of the server would lose the user's
//! diagnostics for the rest of the session).

pub mod analysis;
pub mod features;
pub mod text;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::{BufRead, Write};

use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types as lsp;
use lsp_types::Url;
use serde::de::DeserializeOwned;
use serde_json::{Value, json};

use amc_compiler::load::Loader;
use analysis::Analysis;

/// The custom request that returns a virtual document's text: params `{ "uri": ... }`, result
/// `{ "text": ... }`.
pub const VIRTUAL_DOCUMENT: &str = "amc/virtualDocument";

/// One open document.
struct Doc {
    text: String,
    analysis: Analysis,
}

/// The server's state: the open documents and where the protocol is.
pub struct Server {
    /// Reads what is not open in the editor (the `amc` binary's file-system loader).
    disk: Box<dyn Loader>,
    docs: HashMap<Url, Doc>,
    /// The `file:` documents the last [`Self::recheck_all`] published diagnostics for (open or
    /// imported), so that one whose diagnostics are gone is sent an empty list.
    published: BTreeSet<Url>,
    initialized: bool,
    shutdown: bool,
    /// Set by `exit`: 0 after a `shutdown`, 1 without.
    pub exit_code: Option<i32>,
}

/// What a request handler returns: a result, or a JSON-RPC error.
type Answer = Result<Value, (ErrorCode, String)>;

fn params<P: DeserializeOwned>(v: Value) -> Result<P, (ErrorCode, String)> {
    serde_json::from_value(v).map_err(|e| (ErrorCode::InvalidParams, format!("invalid params: {e}")))
}

impl Server {
    /// A server that reads the files not open in the editor through `disk`.
    pub fn new(disk: Box<dyn Loader>) -> Server {
        Server {
            disk,
            docs: HashMap::new(),
            published: BTreeSet::new(),
            initialized: false,
            shutdown: false,
            exit_code: None,
        }
    }

    /// The capabilities announced in `initialize`'s result.
    pub fn capabilities() -> Value {
        let caps = lsp::ServerCapabilities {
            position_encoding: Some(lsp::PositionEncodingKind::UTF16),
            text_document_sync: Some(lsp::TextDocumentSyncCapability::Kind(lsp::TextDocumentSyncKind::FULL)),
            hover_provider: Some(lsp::HoverProviderCapability::Simple(true)),
            definition_provider: Some(lsp::OneOf::Left(true)),
            references_provider: Some(lsp::OneOf::Left(true)),
            completion_provider: Some(lsp::CompletionOptions {
                trigger_characters: Some(vec![" ".to_string(), ":".to_string(), ".".to_string()]),
                ..Default::default()
            }),
            document_symbol_provider: Some(lsp::OneOf::Left(true)),
            document_formatting_provider: Some(lsp::OneOf::Left(true)),
            code_action_provider: Some(lsp::CodeActionProviderCapability::Options(lsp::CodeActionOptions {
                code_action_kinds: Some(vec![lsp::CodeActionKind::QUICKFIX]),
                ..Default::default()
            })),
            ..Default::default()
        };
        let mut v = serde_json::to_value(caps).unwrap_or_else(|_| json!({}));
        // LSP 3.18: the client asks the server for the text of these schemes' documents.
        v["workspace"] = json!({ "textDocumentContent": { "schemes": [analysis::STDLIB_SCHEME, analysis::EXPLAIN_SCHEME] } });
        v
    }

    /// The texts of the open `file:` documents, by normalised path, for the loader.
    fn open_files(&self) -> HashMap<String, String> {
        self.docs
            .iter()
            .filter(|(u, _)| u.scheme() == "file")
            .map(|(u, d)| (analysis::check_name(u), d.text.clone()))
            .collect()
    }

    fn analyse(&self, uri: &Url, text: &str) -> Analysis {
        let open = self.open_files();
        let loader = analysis::EditorLoader { open: &open, disk: self.disk.as_ref() };
        Analysis::new(&analysis::check_name(uri), text, &loader)
    }

    /// Re-checks every open document (an edit of one may change what another imports) and returns
    /// the diagnostics of every file they read: each open document's own, and those of the files they
    /// import, open or not (an error in an imported file is shown at its place, as `amc check` shows
    /// it), each diagnostic once when several documents import the same file. A file that had
    /// diagnostics and has none now (fixed, closed, or no longer imported) gets an empty list.
    fn recheck_all(&mut self) -> Vec<Message> {
        let mut uris: Vec<Url> = self.docs.keys().cloned().collect();
        uris.sort();
        let mut by_file: BTreeMap<Url, Vec<lsp::Diagnostic>> = BTreeMap::new();
        for uri in uris {
            let Some(text) = self.docs.get(&uri).map(|d| d.text.clone()) else { continue };
            let analysis = self.analyse(&uri, &text);
            for (f, file) in analysis.files.iter().enumerate() {
                // The document under the editor's own URI; its imports under theirs, `file:` ones
                // only (the embedded stdlib has nothing to show).
                let file_uri = match f {
                    0 => uri.clone(),
                    _ => match file.uri.clone().filter(|u| u.scheme() == "file") {
                        Some(u) => u,
                        None => continue,
                    },
                };
                let list = by_file.entry(file_uri).or_default();
                for d in features::diagnostics(&analysis, f) {
                    if !list.contains(&d) {
                        list.push(d);
                    }
                }
            }
            if let Some(d) = self.docs.get_mut(&uri) {
                d.analysis = analysis;
            }
        }
        let previous = std::mem::take(&mut self.published);
        let gone = previous.iter().filter(|u| !by_file.contains_key(*u)).cloned();
        let mut out: Vec<Message> = gone.map(|u| publish(u, Vec::new())).collect();
        for (uri, diagnostics) in by_file {
            // An imported file that is not open is sent its list when it has one, or had one.
            if self.docs.contains_key(&uri) || !diagnostics.is_empty() || previous.contains(&uri) {
                if !diagnostics.is_empty() {
                    self.published.insert(uri.clone());
                }
                out.push(publish(uri, diagnostics));
            }
        }
        out
    }

    /// Handles one incoming message and returns what to send back.
    pub fn handle(&mut self, msg: Message) -> Vec<Message> {
        match msg {
            Message::Request(r) => {
                let id = r.id.clone();
                let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.request(r)))
                    .unwrap_or_else(|_| {
                        Err((ErrorCode::InternalError, "internal error (a bug in amc lsp)".to_string()))
                    });
                let response = match answer {
                    Ok(v) => Response { id, result: Some(v), error: None },
                    Err((code, message)) => Response::new_err(id, code as i32, message),
                };
                vec![Message::Response(response)]
            }
            Message::Notification(n) => {
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.notification(n)))
                    .unwrap_or_default()
            }
            Message::Response(_) => Vec::new(),
        }
    }

    fn request(&mut self, r: Request) -> Answer {
        if r.method == "initialize" {
            self.initialized = true;
            return Ok(json!({
                "capabilities": Server::capabilities(),
                "serverInfo": { "name": "amc", "version": env!("CARGO_PKG_VERSION") },
            }));
        }
        if !self.initialized {
            return Err((ErrorCode::ServerNotInitialized, "the server is not initialized".to_string()));
        }
        if self.shutdown {
            return Err((ErrorCode::InvalidRequest, "the server is shut down".to_string()));
        }
        match r.method.as_str() {
            "shutdown" => {
                self.shutdown = true;
                Ok(Value::Null)
            }
            "textDocument/hover" => {
                let p: lsp::HoverParams = params(r.params)?;
                self.at(&p.text_document_position_params, features::hover)
            }
            "textDocument/definition" => {
                let p: lsp::GotoDefinitionParams = params(r.params)?;
                self.at(&p.text_document_position_params, features::definition)
            }
            "textDocument/references" => {
                let p: lsp::ReferenceParams = params(r.params)?;
                let decl = p.context.include_declaration;
                self.at(&p.text_document_position, |a, f, o| features::references(a, f, o, decl))
            }
            "textDocument/completion" => {
                let p: lsp::CompletionParams = params(r.params)?;
                self.at(&p.text_document_position, features::completion)
            }
            "textDocument/documentSymbol" => {
                let p: lsp::DocumentSymbolParams = params(r.params)?;
                let (a, f) = self.analysis(&p.text_document.uri)?;
                to_value(features::document_symbols(a, f))
            }
            "textDocument/formatting" => {
                let p: lsp::DocumentFormattingParams = params(r.params)?;
                let (a, f) = self.analysis(&p.text_document.uri)?;
                let file = &a.files[f];
                to_value(features::formatting(&file.text, &file.lines))
            }
            "textDocument/codeAction" => {
                let p: lsp::CodeActionParams = params(r.params)?;
                let (a, f) = self.analysis(&p.text_document.uri)?;
                to_value(features::code_actions(a, f, p.range))
            }
            VIRTUAL_DOCUMENT | "workspace/textDocumentContent" => {
                #[derive(serde::Deserialize)]
                struct P {
                    uri: Url,
                }
                let p: P = params(r.params)?;
                match analysis::virtual_text(&p.uri) {
                    Some(text) => Ok(json!({ "text": text })),
                    None => Err((ErrorCode::InvalidParams, format!("no virtual document `{}`", p.uri))),
                }
            }
            m => Err((ErrorCode::MethodNotFound, format!("unknown method `{m}`"))),
        }
    }

    /// The analysis that holds `uri`: its own when open, else that of an open document that read it
    /// (an import, a stdlib module), else a fresh check of a stdlib module.
    fn analysis(&mut self, uri: &Url) -> Result<(&Analysis, usize), (ErrorCode, String)> {
        if !self.docs.contains_key(uri)
            && let Some(text) =
                analysis::virtual_text(uri).filter(|_| uri.scheme() == analysis::STDLIB_SCHEME)
        {
            let a = self.analyse(uri, &text);
            self.docs.insert(uri.clone(), Doc { text, analysis: a });
        }
        if let Some(d) = self.docs.get(uri) {
            return Ok((&d.analysis, 0));
        }
        self.docs
            .values()
            .find_map(|d| d.analysis.file_of(uri).map(|f| (&d.analysis, f)))
            .ok_or_else(|| (ErrorCode::InvalidParams, format!("`{uri}` is not open")))
    }

    fn at<T: serde::Serialize>(
        &mut self,
        p: &lsp::TextDocumentPositionParams,
        f: impl Fn(&Analysis, usize, usize) -> T,
    ) -> Answer {
        let (a, file) = self.analysis(&p.text_document.uri)?;
        let info = &a.files[file];
        let offset = info.lines.offset(&info.text, p.position);
        to_value(f(a, file, offset))
    }

    fn notification(&mut self, n: Notification) -> Vec<Message> {
        match n.method.as_str() {
            "exit" => {
                self.exit_code = Some(if self.shutdown { 0 } else { 1 });
                Vec::new()
            }
            "textDocument/didOpen" => {
                let Ok(p) = serde_json::from_value::<lsp::DidOpenTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let uri = p.text_document.uri;
                let analysis = self.analyse(&uri, &p.text_document.text);
                self.docs.insert(uri, Doc { text: p.text_document.text, analysis });
                self.recheck_all()
            }
            "textDocument/didChange" => {
                let Ok(p) = serde_json::from_value::<lsp::DidChangeTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                let Some(change) = p.content_changes.into_iter().last() else { return Vec::new() };
                let uri = p.text_document.uri;
                let Some(doc) = self.docs.get_mut(&uri) else { return Vec::new() };
                match change.range {
                    None => doc.text = change.text,
                    Some(range) => {
                        let lines = text::LineIndex::new(&doc.text);
                        let (a, b) =
                            (lines.offset(&doc.text, range.start), lines.offset(&doc.text, range.end));
                        doc.text.replace_range(a.min(b)..b.max(a), &change.text);
                    }
                }
                self.recheck_all()
            }
            "textDocument/didClose" => {
                let Ok(p) = serde_json::from_value::<lsp::DidCloseTextDocumentParams>(n.params) else {
                    return Vec::new();
                };
                self.docs.remove(&p.text_document.uri);
                // Its diagnostics stay while an open document imports it; otherwise they are cleared.
                self.published.insert(p.text_document.uri);
                self.recheck_all()
            }
            _ => Vec::new(),
        }
    }
}

fn to_value<T: serde::Serialize>(v: T) -> Answer {
    serde_json::to_value(v).map_err(|e| (ErrorCode::InternalError, e.to_string()))
}

fn publish(uri: Url, diagnostics: Vec<lsp::Diagnostic>) -> Message {
    Message::Notification(Notification::new(
        "textDocument/publishDiagnostics".to_string(),
        lsp::PublishDiagnosticsParams { uri, diagnostics, version: None },
    ))
}

/// One framed payload read from the client: a message, or why it is not one.
enum Incoming {
    Message(Message),
    /// Not JSON, or not a JSON-RPC message: answered with this error and then ignored.
    Malformed(ErrorCode, String),
}

/// Reads one `Content-Length`-framed payload; `None` at the end of the input. Header lines that are
/// not `Name: value` are skipped rather than fatal.
fn read_payload(input: &mut impl BufRead) -> std::io::Result<Option<Incoming>> {
    let mut length: Option<usize> = None;
    loop {
        let mut line = Vec::new();
        if input.read_until(b'\n', &mut line)? == 0 {
            return Ok(None);
        }
        let line = String::from_utf8_lossy(&line);
        let line = line.trim_end_matches(['\r', '\n']);
        if line.is_empty() {
            if length.is_some() {
                break;
            }
            continue;
        }
        if let Some((name, value)) = line.split_once(':')
            && name.trim().eq_ignore_ascii_case("content-length")
        {
            length = value.trim().parse().ok();
        }
    }
    let length = length.unwrap_or(0).min(amc_compiler::load::MAX_FILE_BYTES * 2);
    let mut body = vec![0u8; length];
    input.read_exact(&mut body)?;
    let value: Value = match serde_json::from_slice(&body) {
        Ok(v) => v,
        Err(e) => return Ok(Some(Incoming::Malformed(ErrorCode::ParseError, format!("not JSON: {e}")))),
    };
    Ok(Some(match serde_json::from_value::<Message>(value) {
        Ok(m) => Incoming::Message(m),
        Err(e) => Incoming::Malformed(ErrorCode::InvalidRequest, format!("not a JSON-RPC message: {e}")),
    }))
}

fn write_json(out: &mut impl Write, v: &Value) -> std::io::Result<()> {
    let text = v.to_string();
    write!(out, "Content-Length: {}\r\n\r\n{text}", text.len())?;
    out.flush()
}

/// Serves one client over `input`/`output` until `exit` or the end of the input; returns the exit
/// status (0 after `shutdown` then `exit`).
pub fn serve(
    input: &mut impl BufRead,
    output: &mut impl Write,
    disk: Box<dyn Loader>,
) -> std::io::Result<i32> {
    let mut server = Server::new(disk);
    while let Some(incoming) = read_payload(input)? {
        let replies = match incoming {
            Incoming::Message(m) => server.handle(m),
            Incoming::Malformed(code, message) => {
                let v = json!({ "jsonrpc": "2.0", "id": Value::Null, "error": { "code": code as i32, "message": message } });
                write_json(output, &v)?;
                continue;
            }
        };
        for m in replies {
            let mut buf = Vec::new();
            m.write(&mut buf)?;
            output.write_all(&buf)?;
            output.flush()?;
        }
        if let Some(code) = server.exit_code {
            return Ok(code);
        }
    }
    Ok(if server.shutdown { 0 } else { 1 })
}

/// `amc lsp`: serves the client on stdin/stdout, reading the files not open in the editor through
/// `disk`. Returns the process's exit status.
pub fn run_stdio(disk: Box<dyn Loader>) -> i32 {
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut input = stdin.lock();
    let mut output = stdout.lock();
    match serve(&mut input, &mut output, disk) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("amc lsp: {e}");
            1
        }
    }
}

#[doc(hidden)]
pub fn request(id: i32, method: &str, params: Value) -> Message {
    Message::Request(Request { id: RequestId::from(id), method: method.to_string(), params })
}

#[doc(hidden)]
pub fn notification(method: &str, params: Value) -> Message {
    Message::Notification(Notification { method: method.to_string(), params })
}

#[cfg(test)]
mod tests;
