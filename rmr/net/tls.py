"""Certificates for Zenoh's mutual TLS between the robots of a fleet.

`rmr fleet certs NAME` makes, under NAME/tls/: a fleet CA (ca.pem, ca.key),
and for the router and each robot of the roster a key and a certificate
signed by it (ID.pem, ID.key; EC P-256, valid for serverAuth and
clientAuth, names: the id, localhost, 127.0.0.1 and any --san given).
`rmr robot --tls` and `rmr router --tls` then speak `tls/` endpoints and
accept only peers holding a certificate of the fleet's CA.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

VALID_DAYS = 825


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write(path: Path, data: bytes, private: bool = False) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600 if private else 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def _key_pem(key) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def make_certs(fleet_dir: Path, ids: list[str], sans: list[str] = ()) -> Path:
    d = Path(fleet_dir) / "tls"
    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder().subject_name(_name(f"rmr fleet CA {Path(fleet_dir).name}"))
          .issuer_name(_name(f"rmr fleet CA {Path(fleet_dir).name}"))
          .public_key(ca_key.public_key()).serial_number(x509.random_serial_number())
          .not_valid_before(now - datetime.timedelta(minutes=5))
          .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                       content_commitment=False, key_encipherment=False,
                                       data_encipherment=False, key_agreement=False,
                                       encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    _write(d / "ca.pem", ca.public_bytes(serialization.Encoding.PEM))
    _write(d / "ca.key", _key_pem(ca_key), private=True)
    for node in ["router", *ids]:
        key = ec.generate_private_key(ec.SECP256R1())
        names: list[x509.GeneralName] = [x509.DNSName(node), x509.DNSName("localhost"),
                                         x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]
        for s in sans:
            try:
                names.append(x509.IPAddress(ipaddress.ip_address(s)))
            except ValueError:
                names.append(x509.DNSName(s))
        cert = (x509.CertificateBuilder().subject_name(_name(node)).issuer_name(ca.subject)
                .public_key(key.public_key()).serial_number(x509.random_serial_number())
                .not_valid_before(now - datetime.timedelta(minutes=5))
                .not_valid_after(now + datetime.timedelta(days=VALID_DAYS))
                .add_extension(x509.SubjectAlternativeName(names), critical=False)
                .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH,
                                                      ExtendedKeyUsageOID.CLIENT_AUTH]),
                               critical=False)
                .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
                .sign(ca_key, hashes.SHA256()))
        _write(d / f"{node}.pem", cert.public_bytes(serialization.Encoding.PEM))
        _write(d / f"{node}.key", _key_pem(key), private=True)
    return d


def tls_settings(fleet_dir: str | Path, node: str) -> dict:
    """The transport/link/tls block of a node's Zenoh configuration."""
    d = Path(fleet_dir) / "tls"
    for f in ("ca.pem", f"{node}.pem", f"{node}.key"):
        if not (d / f).is_file():
            raise FileNotFoundError(f"{d / f} is missing: make the fleet's certificates with "
                                    "`rmr fleet certs NAME`")
    cert, key = str(d / f"{node}.pem"), str(d / f"{node}.key")
    return {"root_ca_certificate": str(d / "ca.pem"), "listen_certificate": cert,
            "listen_private_key": key, "connect_certificate": cert, "connect_private_key": key}
