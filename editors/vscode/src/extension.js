// The VS Code client of `amc lsp`: starts the server over stdio for .mission files, and shows the
// server's read-only documents (the embedded stdlib, `amc-stdlib:`, and the codes' explanations,
// `amc-explain:`) by asking it for their text with the `amc/virtualDocument` request.
const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

async function activate(context) {
  const command = vscode.workspace.getConfiguration("amc").get("path") || "amc";
  const server = { command, args: ["lsp"], transport: TransportKind.stdio };
  client = new LanguageClient(
    "amc",
    "amc mission language",
    { run: server, debug: server },
    { documentSelector: [{ language: "amc-mission" }, { scheme: "amc-stdlib" }] },
  );
  const provider = {
    provideTextDocumentContent: async (uri) => {
      const r = await client.sendRequest("amc/virtualDocument", { uri: uri.toString() });
      return r.text;
    },
  };
  context.subscriptions.push(
    vscode.workspace.registerTextDocumentContentProvider("amc-stdlib", provider),
    vscode.workspace.registerTextDocumentContentProvider("amc-explain", provider),
  );
  // Opened stdlib modules are mission files too (highlighting, hover, definition).
  context.subscriptions.push(
    vscode.workspace.onDidOpenTextDocument((doc) => {
      if (doc.uri.scheme === "amc-stdlib" && doc.languageId !== "amc-mission") {
        vscode.languages.setTextDocumentLanguage(doc, "amc-mission");
      }
    }),
  );
  await client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
