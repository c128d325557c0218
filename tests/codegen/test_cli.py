"""`rmrc compile` and `rmrc disasm` as a user runs them."""

from __future__ import annotations

import subprocess
import sys

from tests.codegen.support import ROOT

RMRC = [sys.executable, "-m", "rmr.cli.rmrc"]
TOKEN_RING = str(ROOT / "samples" / "token_ring.rmr")


def rmrc(*args, cwd=None):
    return subprocess.run(RMRC + list(args), capture_output=True, text=True, cwd=cwd or ROOT)


def test_compile_reports_target_usage_and_is_deterministic(tmp_path):
    a, b = tmp_path / "a.rmrb", tmp_path / "b.rmrb"
    r = rmrc("compile", TOKEN_RING, "-o", str(a), "--target", "pibot")
    assert r.returncode == 0, r.stderr
    assert "target pibot: bytecode" in r.stdout and "% of the ram given to programs" in r.stdout
    assert rmrc("compile", TOKEN_RING, "-o", str(b)).returncode == 0
    assert a.read_bytes() == b.read_bytes()
    assert rmrc("compile", TOKEN_RING, "-o", str(b), "--no-debug").returncode == 0
    assert len(b.read_bytes()) < len(a.read_bytes())


def test_disasm_prints_sections_with_names_and_source_lines(tmp_path):
    out = tmp_path / "t.rmrb"
    assert rmrc("compile", TOKEN_RING, "-o", str(out)).returncode == 0
    r = rmrc("disasm", str(out))
    assert r.returncode == 0, r.stderr
    for heading in ("predicates", "constants", "strings", "actions", "goals", "initial facts",
                    "rules", "assertions", "CRC", "crc32"):
        assert heading in r.stdout or heading.lower() in r.stdout
    assert "token(A, K), !next(A, B), K > 0, J = K - 1 -o token(B, J)." in r.stdout
    assert "SEND       token" in r.stdout
    assert rmrc("compile", TOKEN_RING, "-o", str(out), "--no-debug").returncode == 0
    r = rmrc("disasm", str(out))
    assert r.returncode == 0 and "no debug info" in r.stdout and "K > 0" not in r.stdout


def test_emit_ir_prints_the_node_program(tmp_path):
    r = rmrc("compile", TOKEN_RING, "--emit", "ir", "-o", str(tmp_path / "x.rmrb"))
    assert r.returncode == 0 and r.stdout.startswith("files (1)") and "rule 0:" in r.stdout
    assert not (tmp_path / "x.rmrb").exists()


def test_E112_unknown_target_lists_profiles(tmp_path):
    r = rmrc("compile", TOKEN_RING, "--target", "roomba", "-o", str(tmp_path / "x.rmrb"))
    assert r.returncode == 1 and "error[E112]" in r.stderr and "kilobot" in r.stderr


def test_E110_bytecode_larger_than_program_memory(tmp_path):
    src = tmp_path / "big.rmr"
    src.write_text("".join(f"p{i}(R, {i}) -o p{i + 1}(R, {i}).\n" for i in range(400)) + "p0(R, 0).\n")
    r = rmrc("compile", str(src), "--target", "kilobot", "-o", str(tmp_path / "big.rmrb"))
    assert r.returncode == 1 and "error[E110]" in r.stderr and "kilobot" in r.stderr
    assert not (tmp_path / "big.rmrb").exists()
    assert rmrc("compile", str(src), "--target", "pibot", "-o", str(tmp_path / "big.rmrb")).returncode == 0


def test_E111_vm_data_larger_than_ram(tmp_path):
    profile = (ROOT / "robots" / "kilobot.toml").read_text().replace("fact_capacity = 16", "fact_capacity = 1000")
    (tmp_path / "tiny.toml").write_text(profile)
    r = rmrc("compile", TOKEN_RING, "--target", str(tmp_path / "tiny.toml"), "-o", str(tmp_path / "x.rmrb"))
    assert r.returncode == 1 and "error[E111]" in r.stderr


def test_program_errors_exit_1_and_write_nothing(tmp_path):
    src = tmp_path / "bad.rmr"
    src.write_text("p(R) -o q(R, X).\n")
    r = rmrc("compile", str(src), "-o", str(tmp_path / "bad.rmrb"))
    assert r.returncode == 1 and "error[E045]" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "bad.rmrb").exists()


def test_E115_unwritable_output_and_unreadable_input(tmp_path):
    r = rmrc("compile", TOKEN_RING, "-o", str(tmp_path / "no" / "such" / "dir.rmrb"))
    assert r.returncode == 1 and "error[E115]" in r.stderr
    r = rmrc("disasm", str(tmp_path / "missing.rmrb"))
    assert r.returncode == 1 and "error[E115]" in r.stderr


def test_disasm_refuses_bad_files_cleanly(tmp_path):
    bad = tmp_path / "bad.rmrb"
    bad.write_bytes(b"RMRB" + bytes(100))
    r = rmrc("disasm", str(bad))
    assert r.returncode == 1 and "error[E10" in r.stderr and "Traceback" not in r.stderr
    src = tmp_path / "src.rmr"
    src.write_text("p(R).\n")
    r = rmrc("disasm", str(src))
    assert r.returncode == 1 and "error[E100]" in r.stderr


def test_usage_error_exits_2():
    assert rmrc("compile").returncode == 2


def test_same_bytes_whatever_the_hash_seed(tmp_path):
    """Determinism across processes: no set or hash order leaks into the bytes."""
    import os
    outputs = []
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = tmp_path / f"{seed}.rmrb"
        for sample in ("relay.rmr", "comprehension.rmr", "time_assertion.rmr"):
            r = subprocess.run(RMRC + ["compile", "-q", str(ROOT / "samples" / sample), "-o", str(out)],
                               capture_output=True, text=True, cwd=ROOT, env=env)
            assert r.returncode == 0, r.stderr
            outputs.append((sample, out.read_bytes()))
    half = len(outputs) // 2
    assert outputs[:half] == outputs[half:]
