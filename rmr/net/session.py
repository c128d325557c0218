"""Zenoh session configuration for robots, routers and launchers.

Defaults are closed: multicast scouting is off, so a robot talks only to
the endpoints it is given (`--connect` a router or peer, `--listen` for
peers that connect to it); `multicast=True` turns scouting on for a LAN.
"""

from __future__ import annotations

import json

import zenoh

MODES = ("peer", "client", "router")


class SessionError(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.code = "E250"
        self.message = message


def check_endpoint(endpoint: str) -> str:
    proto, sep, rest = endpoint.partition("/")
    if not sep or proto not in ("tcp", "udp", "tls", "quic", "unixsock-stream", "ws") or not rest:
        raise SessionError(f"{endpoint!r} is not a Zenoh endpoint (e.g. tcp/127.0.0.1:7447)")
    return endpoint


def config(mode: str = "peer", *, connect=(), listen=(), multicast: bool = False,
           tls: dict | None = None) -> zenoh.Config:
    if mode not in MODES:
        raise SessionError(f"unknown Zenoh mode {mode!r} (one of {', '.join(MODES)})")
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([check_endpoint(e) for e in connect]))
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([check_endpoint(e) for e in listen]))
    elif mode == "peer":
        c.insert_json5("listen/endpoints",
                       json.dumps(["tls/127.0.0.1:0" if tls else "tcp/127.0.0.1:0"]))
    if tls:
        # mutual TLS (rmr/net/tls.py): file paths of the fleet CA and the node's pair
        for k, v in {**tls, "enable_mtls": True}.items():
            c.insert_json5(f"transport/link/tls/{k}", json.dumps(v))
    return c


def open_session(cfg: zenoh.Config) -> zenoh.Session:
    try:
        return zenoh.open(cfg)
    except zenoh.ZError as e:
        raise SessionError(f"cannot open a Zenoh session: {e}") from None
