// The VS Code client of `rtask lsp`: starts the server over stdio for `.task` files.
"use strict";

const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("rtask");
  const command = config.get("path") || "rtask";
  const robot = config.get("robot");
  // TransportKind.stdio makes the client add `--stdio`, which `rtask lsp` accepts.
  const serverOptions = { command, args: ["lsp"], transport: TransportKind.stdio };
  const clientOptions = {
    documentSelector: [{ scheme: "file", language: "task" }],
    initializationOptions: robot ? { robot } : {},
  };
  client = new LanguageClient("rtask", "rtask language server", serverOptions, clientOptions);
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
