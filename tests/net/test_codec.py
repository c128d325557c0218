"""The binary datagram codec: what is encoded decodes to itself, and no
bytes whatever make decode() raise anything but WireError (bounded)."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st

from rmr.net import codec
from rmr.net.auth import new_key
from rmr.vm.values import INT_MAX, INT_MIN, Text

names = st.text(st.sampled_from("abcxyz019_-"), min_size=1, max_size=12)
values = st.one_of(st.booleans(), st.integers(INT_MIN, INT_MAX),
                   st.floats(allow_nan=False, allow_infinity=False),
                   names, st.text(max_size=20).map(Text))
datagrams = st.builds(
    codec.Datagram, names, names, st.integers(0, 2**64 - 1), names, st.integers(0, 2**64 - 1),
    st.sampled_from(codec.KINDS), st.integers(0, 2**64 - 1),
    st.tuples(names, st.lists(values, max_size=6).map(tuple)),
    sig=st.none(), signed=st.just(b""), ack=st.none())


def _same(a: codec.Datagram, b: codec.Datagram) -> bool:
    fact_a = a.fact if a.kind == "data" else None
    return (a.fleet, a.src, a.inc, a.dst, a.dinc, a.kind, a.seq, fact_a) == \
        (b.fleet, b.src, b.inc, b.dst, b.dinc, b.kind, b.seq, b.fact) and (
            b.fact is None or all(type(x) is type(y) for x, y in zip(a.fact[1], b.fact[1])))


@settings(max_examples=200, deadline=None)
@given(datagrams)
def test_a_datagram_decodes_to_itself(d):
    assert _same(d, codec.decode(codec.encode(d)))


KEY = new_key()


@settings(max_examples=50, deadline=None)
@given(datagrams)
def test_the_signature_covers_exactly_the_bytes_before_it(d):
    raw = codec.encode(d, KEY)
    got = codec.decode(raw)
    assert _same(d, got) and got.sig == raw[-64:] and got.signed == raw[:-64]
    KEY.public_key().verify(got.sig, got.signed)          # raises if it does not verify


def _only_wire_errors(raw: bytes) -> None:
    try:
        codec.decode(raw)
    except codec.WireError as e:
        assert e.reason == "malformed"


@settings(max_examples=300, deadline=None)
@given(datagrams, st.data())
def test_truncated_flipped_or_extended_bytes_are_only_wire_errors(d, data):
    raw = bytearray(codec.encode(d))
    cut = data.draw(st.integers(0, len(raw)))
    _only_wire_errors(bytes(raw[:cut]))
    i = data.draw(st.integers(0, len(raw) - 1))
    raw[i] ^= data.draw(st.integers(1, 255))
    _only_wire_errors(bytes(raw))
    _only_wire_errors(bytes(raw) + data.draw(st.binary(min_size=1, max_size=8)))


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_random_bytes_are_only_wire_errors(raw):
    _only_wire_errors(raw)
    _only_wire_errors(b"RM\x02" + raw)


def test_a_datagram_over_the_limit_is_refused_unread():
    try:
        codec.decode(b"RM\x02" + bytes(codec.MAX_DATAGRAM))
    except codec.WireError as e:
        assert "limit" in str(e)
    else:
        raise AssertionError("a 64 KiB datagram was taken")


def test_truncation_is_detected_not_misread():
    raw = codec.encode(codec.Datagram("f", "r1", 1, "r2", 0, "data", 3, ("token", ("r2", 7))))
    for cut in range(len(raw)):
        try:
            codec.decode(raw[:cut])
        except codec.WireError:
            continue
        raise AssertionError(f"a datagram cut at {cut} of {len(raw)} bytes was taken")


@settings(max_examples=100, deadline=None)
@given(datagrams, st.integers(0, 2**64 - 1))
def test_a_piggybacked_ack_rides_on_data_only(d, ack):
    got = codec.decode(codec.encode(d._replace(ack=ack)))
    assert got.ack == (ack if d.kind == "data" else None)
    assert _same(d, got)
