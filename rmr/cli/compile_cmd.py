"""`rmrc compile` and `rmrc disasm`."""

from __future__ import annotations

import os
import sys

import click

from rmr.cli.base import FilePath
from rmr.diagnostics.render import Renderer, summary, visible


def _error(path: str, code: str, message: str) -> None:
    """Errors that have no source position (files, bytecode, targets)."""
    click.echo(f"{visible(path)}: error[{code}]: {visible(message)}", err=True)


def _write(path: str, data: bytes) -> bool:
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
        return True
    except OSError as e:
        _error(path, "E115", f"cannot write the output: {e.strerror or e}")
        try:
            os.unlink(tmp)
        except OSError:
            pass
        return False


def _signature(key_path: str, code: bytes) -> bytes:
    from rmr.net.auth import AuthError, read_key, sign_bytecode
    try:
        return sign_bytecode(code, read_key(key_path))
    except AuthError as e:
        _error(key_path, e.code, e.message)
        sys.exit(1)


@click.command("compile")
@click.argument("source", type=FilePath(dir_okay=False))
@click.option("-o", "--output", type=FilePath(dir_okay=False),
              help="Output file (default: SOURCE with the suffix .rmrb).")
@click.option("--target", "target", default="pibot", show_default=True,
              help="Robot profile the program must fit: a name from robots/ or a .toml path.")
@click.option("--no-debug", is_flag=True, help="Leave out names and source spans.")
@click.option("--emit", type=click.Choice(["bytecode", "ir"]), default="bytecode", show_default=True,
              help="`ir`: print the node IR (as the disassembler shows it) instead of writing a file.")
@click.option("--quiet", "-q", is_flag=True, help="Print only errors.")
@click.option("--include-path", "-I", "include_paths", multiple=True,
              type=FilePath(file_okay=False), metavar="DIR",
              help="Also let `include` read files under DIR (repeatable). Without it, "
                   "includes stay in the source's directory tree and the stdlib.")
@click.option("--sign", "sign_key", type=FilePath(dir_okay=False), default=None,
              help="Sign the bytecode with this Ed25519 key (a fleet's owner.key): writes "
                   "OUT.rmrb.sig beside it, which `rmr robot --trust` checks.")
def compile_(source, output, target, no_debug, emit, quiet, include_paths, sign_key):
    """Compile an RMR program to node-level bytecode (.rmrb).

    Exit status: 0 ok, 1 errors in the program or it does not fit the
    target, 2 usage errors."""
    from rmr import profiles
    from rmr.codegen.disasm import disassemble
    from rmr.codegen.driver import compile_file

    try:
        profile = profiles.load(target)
    except profiles.ProfileError as e:
        _error(target, "E112", str(e))
        sys.exit(1)
    result = compile_file(source, debug=not no_debug, include_paths=include_paths)
    renderer = Renderer(color=sys.stderr.isatty())
    for d in result.diagnostics:
        if d.is_error or not quiet:
            click.echo(renderer.render(d), err=True)
    if not result.ok:
        click.echo(f"{visible(source)}: {summary(list(result.diagnostics))}; nothing written",
                   err=True)
        sys.exit(1)
    from rmr.codegen.verify import verify
    refused = verify(result.bytecode)
    if refused is not None:             # a compiler bug: never write a file the VM would refuse
        raise RuntimeError(f"the compiler produced bytecode its verifier refuses: {refused}")
    if emit == "ir":
        click.echo(disassemble(result.program), nl=False)
        sys.exit(0)
    fit = profiles.fit(result.program, len(result.bytecode), profile)
    if not fit.program_ok:
        _error(source, "E110", f"the bytecode is {fit.bytecode_bytes} bytes, {profile.name} gives "
                               f"programs {profile.program_bytes} bytes of {profile.program_store}")
    if not fit.ram_ok:
        _error(source, "E111", f"the VM needs {fit.vm_bytes} bytes of RAM for this program, "
                               f"{profile.name} gives the VM {profile.vm_ram_bytes} bytes")
    if not (fit.program_ok and fit.ram_ok):
        sys.exit(1)
    out = output or os.path.splitext(source)[0] + ".rmrb"
    signature = _signature(sign_key, result.bytecode) if sign_key else None
    if not _write(out, result.bytecode):
        sys.exit(1)
    if signature is not None:
        from rmr.net.auth import signature_path
        if not _write(str(signature_path(out)), signature):
            sys.exit(1)
    if not quiet:
        p = result.program
        click.echo(f"{visible(out)}: {len(result.bytecode)} bytes, {len(p.rules)} rule{'s' if len(p.rules) != 1 else ''} "
                   f"({sum(r.generated for r in p.rules)} generated), {len(p.predicates)} predicates")
        click.echo(fit.report())


@click.command()
@click.argument("file", type=FilePath(dir_okay=False))
def disasm(file):
    """Verify a .rmrb file and print every section readably.

    Exit status: 0 ok, 1 the file is unreadable or fails verification."""
    from rmr.codegen.disasm import disassemble_bytes
    from rmr.codegen.verify import BytecodeError

    try:
        with open(file, "rb") as f:
            data = f.read(64 * 1024 * 1024 + 1)
    except OSError as e:
        _error(file, "E115", f"cannot read the file: {e.strerror or e}")
        sys.exit(1)
    try:
        text = disassemble_bytes(data)
    except BytecodeError as e:
        _error(file, e.code, f"refused by the verifier: {e}")
        sys.exit(1)
    click.echo(text, nl=False)
