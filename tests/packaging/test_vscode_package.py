"""`make vsix`: the VS Code extension bundled by esbuild and packaged by
@vscode/vsce. The package holds the manifest (no `repository`: there is no project URL), the
LICENSE, the grammar and one bundled script that needs nothing but the
`vscode` module VS Code provides, and that script activates."""

from __future__ import annotations

import json
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VSCODE = ROOT / "editors" / "vscode"

pytestmark = pytest.mark.skipif(
    shutil.which("npm") is None or not (VSCODE / "node_modules").is_dir(),
    reason="needs npm and `npm ci` in editors/vscode (.ci/run does both)")

STUB = r"""
const Module = require("module");
// A stand-in for the `vscode` module: every name is a class (extendable,
// callable) whose members are such classes again; enough to load the bundle.
function stand_in() {
  const cache = {};
  return new Proxy(class {}, {
    get(target, name) {
      if (typeof name === "symbol" || name === "then" || name in target) return target[name];
      return cache[name] || (cache[name] = stand_in());
    },
    apply: () => stand_in(),
  });
}
const vscode = stand_in();
const load = Module._load;
Module._load = function (request, ...rest) {
  if (request === "vscode") return vscode;
  const builtin = Module.builtinModules.includes(request.replace(/^node:/, ""));
  if (!builtin && request !== process.argv[2]) throw new Error("the bundle requires " + request);
  return load.call(this, request, ...rest);
};
const ext = require(process.argv[2]);
console.log(JSON.stringify({ activate: typeof ext.activate, deactivate: typeof ext.deactivate }));
"""


@pytest.fixture(scope="module")
def vsix():
    r = subprocess.run(["make", "-s", "vsix"], cwd=ROOT, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    manifest = json.loads((VSCODE / "package.json").read_text())
    path = VSCODE / f"{manifest['name']}-{manifest['version']}.vsix"
    assert path.is_file()
    return path, manifest


def test_the_package_holds_the_bundle_manifest_license_and_grammar(vsix):
    path, manifest = vsix
    names = set(zipfile.ZipFile(path).namelist())
    main = "extension/" + manifest["main"].removeprefix("./")
    for part in (main, "extension/package.json", "extension/LICENSE.txt",
                 "extension/syntaxes/rmr.tmLanguage.json",
                 "extension/language-configuration.json"):
        assert part in names, (part, sorted(names))
    assert not any("node_modules" in n or n.endswith(".ts") for n in names), sorted(names)
    packed = json.loads(zipfile.ZipFile(path).read("extension/package.json"))
    # no placeholder URL: the project has none to point at (pyproject.toml lists none)
    assert "repository" not in packed and packed["license"] == "MIT"
    assert "MIT License" in zipfile.ZipFile(path).read("extension/LICENSE.txt").decode()


def test_the_bundle_needs_only_vscode_and_activates(vsix, tmp_path):
    path, manifest = vsix
    bundle = tmp_path / "extension.js"
    bundle.write_bytes(zipfile.ZipFile(path).read("extension/" + manifest["main"].removeprefix("./")))
    stub = tmp_path / "stub.js"
    stub.write_text(STUB)
    r = subprocess.run(["node", str(stub), str(bundle)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.splitlines()[-1]) == {"activate": "function",
                                                     "deactivate": "function"}
