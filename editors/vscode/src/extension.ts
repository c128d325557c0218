// The RMR extension: starts `rmr lsp` on stdio and hands .rmr documents to it.
import * as vscode from "vscode";
import {
  LanguageClient,
  LanguageClientOptions,
  ServerOptions,
  TransportKind,
} from "vscode-languageclient/node";

let client: LanguageClient | undefined;

export async function activate(context: vscode.ExtensionContext): Promise<void> {
  const config = vscode.workspace.getConfiguration("rmr");
  const command = config.get<string>("server.path", "rmr");
  const args = ["lsp", ...config.get<string[]>("server.extraArgs", [])];
  const serverOptions: ServerOptions = {
    run: { command, args, transport: TransportKind.stdio },
    debug: { command, args: [...args, "--verbose"], transport: TransportKind.stdio },
  };
  const clientOptions: LanguageClientOptions = {
    documentSelector: [
      { scheme: "file", language: "rmr" },
      { scheme: "untitled", language: "rmr" },
    ],
    synchronize: { fileEvents: vscode.workspace.createFileSystemWatcher("**/*.rmr") },
  };
  client = new LanguageClient("rmr", "RMR language server", serverOptions, clientOptions);
  context.subscriptions.push(
    vscode.commands.registerCommand("rmr.restartServer", async () => {
      await client?.restart();
    }),
  );
  try {
    await client.start();
  } catch (err) {
    void vscode.window.showErrorMessage(
      `RMR: could not start \`${command} lsp\` (set rmr.server.path): ${err}`,
    );
  }
}

export async function deactivate(): Promise<void> {
  await client?.stop();
}
