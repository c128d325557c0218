"""A closed fleet: Ed25519 keys, the owner-signed roster, signed bytecode.

A fleet lives in a directory (`--home`, else $RMR_FLEET_HOME, else
~/.rmr/fleets) as NAME/:

    owner.key        the owner's private key (PEM, mode 0600)
    roster.json      {"fleet", "owner", "robots": {id: public key hex}, "sig"}
    keys/ID.key      each robot's private key (PEM, mode 0600)

`rmr fleet init NAME` makes the owner key and an empty roster, `rmr fleet
add NAME ID` a robot key; every change re-signs the roster with the owner
key. Bytecode is signed by the owner (`rmrc compile --sign owner.key`) in a
detached file OUT.rmrb.sig: {"sha256", "signer", "sig"} over the exact
bytes, so the .rmrb itself stays the format of docs/bytecode.md.

Invariant: nothing here trusts what it reads: a roster whose signature
does not verify under its owner key, a malformed key or signature file,
are AuthError with a registered code, never an exception of the library.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import (Ed25519PrivateKey,
                                                               Ed25519PublicKey)

from rmr.net.keys import check_name


class AuthError(Exception):
    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


def fleet_home(home: str | None = None) -> Path:
    if home:
        return Path(home)
    env = os.environ.get("RMR_FLEET_HOME")
    return Path(env) if env else Path.home() / ".rmr" / "fleets"


# ------------------------------------------------------------------ keys

def new_key() -> Ed25519PrivateKey:
    return Ed25519PrivateKey.generate()


def public_hex(key: Ed25519PrivateKey | Ed25519PublicKey) -> str:
    pub = key.public_key() if isinstance(key, Ed25519PrivateKey) else key
    return pub.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw).hex()


def write_key(path: Path, key: Ed25519PrivateKey) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def read_key(path: str | Path) -> Ed25519PrivateKey:
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise AuthError("E134", f"cannot read key {path}: {e.strerror}") from None
    try:
        key = serialization.load_pem_private_key(data, password=None)
    except (ValueError, TypeError):
        raise AuthError("E134", f"{path} is not a PEM private key") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise AuthError("E134", f"{path} is not an Ed25519 key")
    return key


def public_key(hexkey: str) -> Ed25519PublicKey:
    try:
        return Ed25519PublicKey.from_public_bytes(bytes.fromhex(hexkey))
    except (ValueError, TypeError):
        raise AuthError("E133", f"{hexkey[:16]}… is not an Ed25519 public key") from None


def sign(key: Ed25519PrivateKey, data: bytes) -> str:
    return key.sign(data).hex()


def verifies(pub: Ed25519PublicKey, data: bytes, sig_hex: str) -> bool:
    try:
        pub.verify(bytes.fromhex(sig_hex), data)
        return True
    except (InvalidSignature, ValueError, TypeError):
        return False


# ------------------------------------------------------------------ the roster

@dataclass(frozen=True)
class Roster:
    fleet: str
    owner: str                              # public key hex
    robots: dict[str, str]                  # robot id -> public key hex

    def body(self) -> bytes:
        return json.dumps({"fleet": self.fleet, "owner": self.owner, "robots": self.robots},
                          sort_keys=True, separators=(",", ":")).encode("utf-8")

    def robot_key(self, rid: str) -> Ed25519PublicKey | None:
        k = self.robots.get(rid)
        return public_key(k) if k is not None else None


def init_fleet(name: str, home: str | None = None) -> Path:
    check_name("fleet", name)
    d = fleet_home(home) / name
    if (d / "roster.json").exists():
        raise AuthError("E133", f"fleet {name} already exists in {d}")
    owner = new_key()
    write_key(d / "owner.key", owner)
    _write_roster(d, Roster(name, public_hex(owner), {}), owner)
    return d


def add_robot(name: str, rid: str, home: str | None = None) -> Path:
    check_name("robot", rid)
    d = fleet_home(home) / name
    roster = load_roster(d)
    owner = read_key(d / "owner.key")
    if public_hex(owner) != roster.owner:
        raise AuthError("E133", f"{d / 'owner.key'} is not the key of the roster's owner")
    key = new_key()
    write_key(d / "keys" / f"{rid}.key", key)
    _write_roster(d, Roster(roster.fleet, roster.owner,
                            {**roster.robots, rid: public_hex(key)}), owner)
    return d / "keys" / f"{rid}.key"


def _write_roster(d: Path, roster: Roster, owner: Ed25519PrivateKey) -> None:
    doc = {"fleet": roster.fleet, "owner": roster.owner, "robots": roster.robots,
           "sig": sign(owner, roster.body())}
    (d / "roster.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")


def load_roster(where: str | Path) -> Roster:
    """A fleet directory (or its roster.json); the owner's signature must verify."""
    p = Path(where)
    path = p / "roster.json" if p.is_dir() else p
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise AuthError("E133", f"cannot read the fleet roster {path}: {e.strerror}") from None
    except (ValueError, UnicodeDecodeError):
        raise AuthError("E133", f"{path} is not a fleet roster (JSON)") from None
    if not (isinstance(doc, dict) and isinstance(doc.get("fleet"), str)
            and isinstance(doc.get("owner"), str) and isinstance(doc.get("sig"), str)
            and isinstance(doc.get("robots"), dict)
            and all(isinstance(k, str) and isinstance(v, str) for k, v in doc["robots"].items())):
        raise AuthError("E133", f"{path}: a roster has fleet, owner, robots and sig")
    roster = Roster(doc["fleet"], doc["owner"], dict(doc["robots"]))
    if not verifies(public_key(roster.owner), roster.body(), doc["sig"]):
        raise AuthError("E133", f"{path}: the roster's signature does not verify under its "
                        "owner key (altered?)")
    return roster


# ------------------------------------------------------------------ signed bytecode

def signature_path(code_path: str | Path) -> Path:
    return Path(str(code_path) + ".sig")


def sign_bytecode(code: bytes, key: Ed25519PrivateKey) -> bytes:
    digest = hashlib.sha256(code).hexdigest()
    doc = {"sha256": digest, "signer": public_hex(key), "sig": sign(key, bytes.fromhex(digest))}
    return (json.dumps(doc, indent=2) + "\n").encode()


def check_bytecode(code: bytes, code_path: str | Path, roster: Roster) -> None:
    """Refuse bytecode that is unsigned (E130), altered (E131), or signed by
    anyone but the fleet's owner (E132)."""
    sig_path = signature_path(code_path)
    try:
        doc = json.loads(sig_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise AuthError("E130", f"{code_path} is not signed (no {sig_path.name}); sign it "
                        "with `rmrc compile --sign owner.key`") from None
    except (OSError, ValueError, UnicodeDecodeError):
        raise AuthError("E131", f"{sig_path} is not a bytecode signature") from None
    if not (isinstance(doc, dict) and all(isinstance(doc.get(k), str)
                                          for k in ("sha256", "signer", "sig"))):
        raise AuthError("E131", f"{sig_path} is not a bytecode signature")
    if doc["signer"] != roster.owner:
        raise AuthError("E132", f"{code_path} is signed by a key that is not the owner of "
                        f"fleet {roster.fleet}")
    digest = hashlib.sha256(code).hexdigest()
    if digest != doc["sha256"] or not verifies(public_key(roster.owner), bytes.fromhex(digest),
                                               doc["sig"]):
        raise AuthError("E131", f"{code_path} does not match its signature (altered after "
                        "signing?)")
