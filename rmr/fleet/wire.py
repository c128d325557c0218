"""The radio encoding of a fact message, so that a simulated radio charges
each message its real size.

A fact travels as: u16 predicate id, then each argument by its declared
type: `int` as i32 (i64 if it does not fit, flagged by the type byte),
`float` as f32, a symbol (robot, area, any constant) as the u16 index of
the constant in the program's table, or u8 length + UTF-8 when the
program has no such constant. The reliable layer adds a 5-byte header
(u8 kind, u32 sequence number); an acknowledgement is that header alone.
"""

from __future__ import annotations

import struct
import weakref

HEADER = 5          # u8 kind (data/ack) + u32 sequence number
ACK_SIZE = HEADER

# program -> printed symbol -> constant index; weak, so a program's table
# goes with it (an id() key could be reused by a later program)
_tables: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _symbols(program) -> dict[str, int]:
    table = _tables.get(program)
    if table is None:
        ir = program.ir
        table = {}
        for k, c in enumerate(ir.constants):
            if c.type not in ("int", "float", "bool"):
                table.setdefault(str(ir.constant_value(k)), k)
        _tables[program] = table
    return table


def encode_fact(program, pred: int, args: tuple) -> bytes:
    out = [struct.pack("<H", pred)]
    types = program.types[pred]
    symbols = _symbols(program)
    for t, v in zip(types, args):
        if t == "int" and isinstance(v, int):
            out.append(struct.pack("<i", v) if -2**31 <= v < 2**31 else b"\xff" + struct.pack("<q", v))
        elif t == "float" or isinstance(v, float):
            out.append(struct.pack("<f", float(v)))
        else:
            k = symbols.get(str(v))
            if k is not None:
                out.append(struct.pack("<H", k))
            else:
                raw = str(v).encode("utf-8")[:255]
                out.append(struct.pack("<B", len(raw)) + raw)
    return b"".join(out)


def message_size(program, pred: int, args: tuple) -> int:
    """Bytes on the air of a data datagram carrying this fact."""
    return HEADER + len(encode_fact(program, pred, args))
