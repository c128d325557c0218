"""The VS Code extension's static parts agree with the server."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from rmr.lsp.features import LEGEND
from tests.lsp.conftest import ROOT

VSCODE = ROOT / "editors" / "vscode"


def test_package_names_existing_files_and_the_server_command():
    pkg = json.loads((VSCODE / "package.json").read_text())
    (lang,) = pkg["contributes"]["languages"]
    assert lang["id"] == "rmr" and lang["extensions"] == [".rmr"]
    assert (VSCODE / lang["configuration"]).is_file()
    (grammar,) = pkg["contributes"]["grammars"]
    assert json.loads((VSCODE / grammar["path"]).read_text())["scopeName"] == grammar["scopeName"]
    assert pkg["contributes"]["configuration"]["properties"]["rmr.server.path"]["default"] == "rmr"
    assert '"lsp"' in (VSCODE / "src" / "extension.ts").read_text()
    scopes = pkg["contributes"]["semanticTokenScopes"][0]["scopes"]
    for key in scopes:
        ty, _, mod = key.partition(".")
        assert ty in LEGEND.token_types and (not mod or mod in LEGEND.token_modifiers)
    assert (VSCODE / "package-lock.json").is_file()


@pytest.mark.skipif(shutil.which("npm") is None or not (VSCODE / "node_modules").is_dir(),
                    reason="needs `npm install` in editors/vscode")
def test_extension_builds_and_grammar_tokenises():
    r = subprocess.run(["npm", "run", "--silent", "compile"], cwd=VSCODE, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run(["npm", "test", "--silent"], cwd=VSCODE, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
