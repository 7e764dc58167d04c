// The VS Code side of animotion: starts `animotion lsp` (stdio) for .act files.
// Colours come from syntaxes/act.tmLanguage.json; everything else from the server.
"use strict";
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("animotion").get("server.command", ["animotion", "lsp"]);
  const server = { command, args };
  client = new LanguageClient(
    "animotion",
    "animotion",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "act" }, { scheme: "untitled", language: "act" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
