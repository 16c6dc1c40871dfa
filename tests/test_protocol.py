"""The link protocol's codec (docs/protocol.md): CRC and COBS against published vectors,
round trips of every message, bounds, frame sizes, the golden vectors the firmware reuses,
and fuzzing of the decoder: no exception escapes, bad frames are counted and dropped, it
resynchronises after garbage."""

import importlib.util
import json
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexgait.hardware import protocol as p

GOLDEN = Path(__file__).resolve().parent / "golden"
FUZZ = settings(derandomize=True, max_examples=300, deadline=None)


def _bitwise_crc_xmodem(data: bytes) -> int:
    """CRC-16/XMODEM bit by bit, independent of binascii."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_check_value():
    assert p.crc16_xmodem(b"123456789") == 0x31C3
    assert _bitwise_crc_xmodem(b"123456789") == 0x31C3


@given(st.binary(max_size=64))
@FUZZ
def test_crc_matches_bitwise_definition(data):
    assert p.crc16_xmodem(data) == _bitwise_crc_xmodem(data)


# COBS vectors of the canonical form (Cheshire and Baker; the Wikipedia examples)
COBS_VECTORS = [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x00\x11\x00", b"\x01\x02\x11\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255))),
    (bytes(range(0, 255)), b"\x01\xff" + bytes(range(1, 255))),
    (bytes(range(1, 256)), b"\xff" + bytes(range(1, 255)) + b"\x02\xff"),
    (bytes(range(2, 256)) + b"\x00", b"\xff" + bytes(range(2, 256)) + b"\x01\x01"),
    (bytes(range(3, 256)) + b"\x00\x01", b"\xfe" + bytes(range(3, 256)) + b"\x02\x01"),
]


@pytest.mark.parametrize(("raw", "encoded"), COBS_VECTORS)
def test_cobs_vectors(raw, encoded):
    assert p.cobs_encode(raw) == encoded
    assert p.cobs_decode(encoded) == raw


@given(st.binary(max_size=600))
@FUZZ
def test_cobs_round_trip_and_no_zero(data):
    encoded = p.cobs_encode(data)
    assert 0 not in encoded
    assert len(encoded) <= len(data) + 1 + len(data) // 254
    assert p.cobs_decode(encoded) == data


def test_a_frame_by_hand():
    # HEARTBEAT, seq 6: body 05 06 00, crc of those three bytes, little-endian; COBS replaces
    # the zero at index 2 by a code byte pointing to it
    crc = _bitwise_crc_xmodem(b"\x05\x06\x00")
    lo, hi = crc & 0xFF, crc >> 8
    assert 0 not in (lo, hi)
    expected = bytes([0x03, 0x05, 0x06, 0x03, lo, hi, 0x00])
    assert p.encode_frame(p.Heartbeat(), 6) == expected
    assert (GOLDEN / "heartbeat.bin").read_bytes() == expected


def test_wire_sizes_and_rates():
    # the numbers docs/protocol.md states
    sizes = {t.name: p.wire_size(t) for t in p.MsgType}
    assert sizes == {"HELLO": 10, "ARM": 9, "DISARM": 8, "POSE": 31, "HEARTBEAT": 7,
                     "HELLO_ACK": 16, "REPORT": 20}
    # every frame fits one XBee transparent-mode packet (100 bytes) and the receive buffer
    assert max(sizes.values()) <= 100
    assert max(sizes.values()) - 1 <= p.MAX_ENCODED_SIZE
    for t in p.MsgType:
        assert len(p.encode_frame(p.MESSAGES[t](), 1)) == p.wire_size(t)


# -- round trips --------------------------------------------------------------------------------

u16 = st.integers(0, 0xFFFF)
messages = st.one_of(
    st.builds(p.Hello, st.integers(1, 255), st.integers(10, 1000)),
    st.builds(p.Arm, st.one_of(st.just(0), st.integers(100, 2000))),
    st.builds(p.Disarm, st.sampled_from([0, 1])),
    st.builds(p.Pose, st.lists(u16, min_size=12, max_size=12)),
    st.just(p.Heartbeat()),
    st.builds(p.HelloAck, st.integers(1, 255), st.integers(0, 255), st.integers(0, 255),
              st.integers(0, 255), st.integers(0, 255), u16, u16),
    st.builds(p.Report, st.integers(0, 63), st.integers(0, 1023), u16, st.sampled_from([0, 1, 2]),
              st.integers(0, 3), u16, st.integers(0, 2**32 - 1)),
)


@given(messages, u16)
@FUZZ
def test_every_message_round_trips(msg, seq):
    data = p.encode_frame(msg, seq)
    assert data[-1] == 0 and 0 not in data[:-1]
    decoder = p.FrameDecoder()
    (frame,) = decoder.feed(data)
    assert frame == p.Frame(seq, msg)
    assert decoder.stats.bad == 0


@pytest.mark.parametrize("msg", [
    p.Hello(0, 20), p.Hello(1, 9), p.Hello(1, 1001), p.Arm(99), p.Arm(2001), p.Disarm(2),
    p.Pose([1500] * 11), p.Pose([-1] + [1500] * 11), p.Pose([70000] + [1500] * 11),
    p.Report(touch=64), p.Report(distance_adc=1024), p.Report(state=3), p.Report(flags=4),
    p.HelloAck(protocol_version=0),
])
def test_fields_out_of_bounds_are_refused(msg):
    with pytest.raises(p.FieldError):
        p.encode_frame(msg, 0)


def test_sequence_order_wraps():
    assert p.seq_newer(1, 0) and p.seq_newer(0, 0xFFFF) and p.seq_newer(0x7FFF, 0)
    assert not p.seq_newer(0, 0) and not p.seq_newer(0, 1) and not p.seq_newer(0x8000, 0)


# -- golden vectors -----------------------------------------------------------------------------


def _golden_builder():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_golden_files_are_what_the_codec_makes():
    expected = _golden_builder().build()
    on_disk = {f.name for f in GOLDEN.iterdir() if f.suffix in (".bin", ".json", ".h")}
    assert on_disk == set(expected), "run python tests/golden/make_golden.py"
    for name, content in expected.items():
        path = GOLDEN / name
        actual = path.read_bytes() if isinstance(content, bytes) else path.read_text()
        assert actual == content, f"{name} differs: the protocol changed (bump " \
                                  "PROTOCOL_VERSION) or regenerate the vectors"


VECTORS = json.loads((GOLDEN / "vectors.json").read_text())


@pytest.mark.parametrize("case", VECTORS["cases"], ids=lambda c: c["file"])
def test_golden_case_decodes_as_stated(case):
    accept = p.BOARD_TYPES if case["direction"] == "board_to_pc" else p.PC_TYPES
    decoder = p.FrameDecoder(accept=accept)
    frames = decoder.feed((GOLDEN / case["file"]).read_bytes())
    if case["valid"]:
        (frame,) = frames
        assert frame.type.name == case["type"] and frame.seq == case["seq"]
        fields = case["fields"]
        if "pulses_us" in fields:
            assert list(frame.msg.pulses_us) == fields["pulses_us"]
        else:
            assert {k: getattr(frame.msg, k) for k in fields} == fields
        assert decoder.stats.bad == 0
    else:
        assert frames == []
        assert getattr(decoder.stats, case["reason"]) == 1 and decoder.stats.bad == 1


def test_golden_stream_resynchronises():
    spec = VECTORS["stream"]
    decoder = p.FrameDecoder(accept=p.PC_TYPES)
    frames = decoder.feed((GOLDEN / spec["file"]).read_bytes())
    assert [{"type": f.type.name, "seq": f.seq} for f in frames] == spec["frames"]
    assert decoder.stats.bad == spec["bad_frames"]


def test_golden_calibration_table():
    table = (GOLDEN / "calibration_table.bin").read_bytes()
    assert len(table) == 12 * struct.calcsize("<BHHH")
    assert p.crc16_xmodem(table) == VECTORS["calibration_table"]["crc"]


# -- fuzzing the decoder ------------------------------------------------------------------------

frames_st = st.lists(st.tuples(messages, u16), min_size=1, max_size=6)


def _stream(frames):
    return b"".join(p.encode_frame(m, s) for m, s in frames)


def _is_subsequence(found, sent):
    it = iter(sent)
    return all(any(f == s for s in it) for f in found)


@given(st.binary(max_size=400))
@FUZZ
def test_random_bytes_never_raise(data):
    decoder = p.FrameDecoder()
    frames = decoder.feed(data)
    # whatever it accepts is really in the input, byte for byte
    for frame in frames:
        assert p.encode_frame(frame.msg, frame.seq)[:-1] in data
    assert decoder.stats.frames == len(frames)


@given(st.binary(max_size=200), frames_st)
@FUZZ
def test_resynchronises_after_garbage(garbage, frames):
    decoder = p.FrameDecoder()
    got = decoder.feed(garbage + b"\x00" + _stream(frames))
    assert got[len(got) - len(frames):] == [p.Frame(s, m) for m, s in frames]


@given(st.binary(max_size=200), frames_st, st.integers(1, 40))
@FUZZ
def test_garbage_fed_byte_by_byte_gives_the_same(garbage, frames, chunk):
    data = garbage + b"\x00" + _stream(frames)
    whole = p.FrameDecoder().feed(data)
    pieces = p.FrameDecoder()
    got = [f for i in range(0, len(data), chunk) for f in pieces.feed(data[i:i + chunk])]
    assert got == whole


@given(messages, u16, st.data(), frames_st)
@FUZZ
def test_truncated_frame_costs_itself_and_the_next(msg, seq, data, frames):
    full = p.encode_frame(msg, seq)[:-1]
    cut = data.draw(st.integers(1, len(full)), label="kept bytes")
    decoder = p.FrameDecoder()
    got = decoder.feed(full[:cut] + _stream(frames))  # the truncated frame lost its delimiter
    sent = [p.Frame(s, m) for m, s in frames]
    assert got == sent[1:]  # it swallowed the next frame, then everything decodes again
    assert decoder.stats.bad == 1


SENTINEL = p.Frame(0x4242, p.Heartbeat())


def _damaged(frames, damage):
    """Decode the frames and a sentinel frame after them, with `damage` applied to the
    frames' bytes (never the sentinel's)."""
    stream = bytearray(_stream(frames))
    damage(stream)
    decoder = p.FrameDecoder()
    got = decoder.feed(bytes(stream) + p.encode_frame(SENTINEL.msg, SENTINEL.seq))
    return got, [p.Frame(s, m) for m, s in frames] + [SENTINEL], decoder.stats


@given(frames_st, st.data())
@FUZZ
def test_one_corrupted_byte_is_dropped_and_counted(frames, data):
    def corrupt(stream):
        i = data.draw(st.integers(0, len(stream) - 1), label="index")
        stream[i] ^= data.draw(st.integers(1, 255), label="xor")

    got, sent, stats = _damaged(frames, corrupt)
    assert _is_subsequence(got, sent)
    # the frame it hit, and the next one when it hit a delimiter
    assert len(sent) - 2 <= len(got) <= len(sent) - 1
    assert stats.bad >= 1


@given(frames_st, st.data())
@FUZZ
def test_one_lost_byte_is_dropped_and_counted(frames, data):
    def lose(stream):
        del stream[data.draw(st.integers(0, len(stream) - 1), label="index")]

    got, sent, stats = _damaged(frames, lose)
    assert _is_subsequence(got, sent)
    assert len(sent) - 2 <= len(got) <= len(sent) - 1
    assert stats.bad >= 1


def test_oversize_input_is_dropped_once_and_decoding_resumes():
    decoder = p.FrameDecoder()
    frame = p.encode_frame(p.Heartbeat(), 1)
    got = decoder.feed(b"\x01" * 5000 + b"\x00" + frame)
    assert got == [p.Frame(1, p.Heartbeat())]
    assert decoder.stats.oversize == 1 and decoder.stats.bad == 1


def test_bad_frames_are_shown_to_the_callback():
    seen = []
    decoder = p.FrameDecoder(accept=p.PC_TYPES, on_bad=lambda reason, raw: seen.append(reason))
    decoder.feed(p.encode_frame(p.Report(), 0) + b"\x13\x00")
    assert seen == ["unknown_type", "bad_cobs"]


def test_the_protocol_doc_names_every_message_and_field():
    from dataclasses import fields

    doc = (Path(__file__).resolve().parents[1] / "docs" / "protocol.md").read_text()
    for t, cls in p.MESSAGES.items():
        assert f"### {t.name} (0x{t.value:02X})" in doc, t.name
        for f in fields(cls):
            name = "pulses_us[i]" if f.name == "pulses_us" else f.name
            assert f"| {name} |" in doc, (t.name, f.name)
    for size in (10, 9, 8, 31, 7, 16, 20):
        assert f"| {size} |" in doc
    assert "0x31C3" in doc and f"Protocol version: **{p.PROTOCOL_VERSION}**" in doc
