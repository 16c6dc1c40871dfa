"""Writes the golden vectors of the link protocol (docs/protocol.md) into this folder:
one .bin file per case (the exact bytes on the wire, delimiter included) and vectors.json
saying what a decoder must make of each. tests/test_protocol.py checks that the files equal
what this script makes, so a change of the protocol cannot go unnoticed; the firmware's tests
read the same files.

    python tests/golden/make_golden.py        # rewrite the files (then review the diff)
"""

from __future__ import annotations

import json
import struct
import sys
from dataclasses import fields
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from hexgait.hardware import protocol as p  # noqa: E402


def _fields(msg: p.Message) -> dict[str, object]:
    if isinstance(msg, p.Pose):
        return {"pulses_us": list(msg.pulses_us)}
    return {f.name: getattr(msg, f.name) for f in fields(msg)}


def _raw_frame(type_byte: int, seq: int, payload: bytes, crc: int | None = None) -> bytes:
    head = struct.pack("<BH", type_byte, seq) + payload
    crc = p.crc16_xmodem(head) if crc is None else crc
    return p.cobs_encode(head + struct.pack("<H", crc)) + b"\x00"


# Valid frames: one or more of every message, with fields at their bounds and values whose
# bytes are 0x00 (COBS must stuff them: 1024 us = 0x0400, seq 0x0100).
VALID: list[tuple[str, p.Message, int]] = [
    ("hello", p.Hello(p.PROTOCOL_VERSION, 20), 0),
    ("hello_slowest_reports", p.Hello(p.PROTOCOL_VERSION, p.REPORT_PERIOD_MAX_MS), 0x0100),
    ("hello_ack", p.HelloAck(1, 0, 1, 12, 6, 0, 0x7376), 0),
    ("arm", p.Arm(300), 1),
    ("arm_default_watchdog", p.Arm(0), 0x00FF),
    ("disarm_safe_stance", p.Disarm(p.DisarmMode.SAFE_STANCE), 2),
    ("disarm_relax", p.Disarm(p.DisarmMode.RELAX), 3),
    ("pose_neutral", p.Pose([1500] * 12), 4),
    ("pose_mixed", p.Pose([1050, 1950, 1024, 1536, 1500, 1233, 1900, 1100, 1767, 512, 2048,
                           1500]), 0xFFFF),
    ("pose_out_of_limits", p.Pose([0, 65535, 50, 3000, 1500, 1500, 1500, 1500, 1500, 1500,
                                   1500, 1500]), 5),
    ("heartbeat", p.Heartbeat(), 6),
    ("report", p.Report(0b101010, 187, 4, p.BoardState.ARMED, 0, 0, 3150), 1),
    ("report_extremes", p.Report(0b111111, 1023, 0xFFFF, p.BoardState.SAFE_STANCE,
                                 p.ReportFlag.WATCHDOG | p.ReportFlag.CLAMPED, 0xFFFF,
                                 0xFFFFFFFF), 0x8000),
    ("report_zeros", p.Report(0, 0, 0, p.BoardState.RELAXED, 0, 0, 0), 0),
]


def _bad_cases() -> list[tuple[str, bytes, str]]:
    good_pose = p.encode_frame(p.Pose([1500] * 12), 7)
    flipped = bytearray(good_pose)
    flipped[5] ^= 0x10  # a payload bit
    body = p.encode_body(p.Heartbeat(), 8)
    crc_off = bytearray(p.cobs_encode(body[:-1] + bytes([body[-1] ^ 0x01])) + b"\x00")
    return [
        ("bad_crc_payload_bit", bytes(flipped), "bad_crc"),
        ("bad_crc_crc_bit", bytes(crc_off), "bad_crc"),
        ("bad_length_heartbeat_with_payload", _raw_frame(p.MsgType.HEARTBEAT, 9, b"\x01"),
         "bad_length"),
        ("bad_length_truncated_pose", _raw_frame(p.MsgType.POSE, 10, b"\xdc\x05" * 11),
         "bad_length"),
        ("bad_length_too_short", p.cobs_encode(b"\x05\x00\x00\x00") + b"\x00", "bad_length"),
        ("unknown_type", _raw_frame(0x7F, 11, b""), "unknown_type"),
        ("unknown_type_board_to_board", p.encode_frame(p.Report(), 12), "unknown_type"),
        ("bad_field_report_adc", _raw_frame(p.MsgType.REPORT, 13,
                                            struct.pack("<BHHBBHI", 0, 1024, 0, 0, 0, 0, 0)),
         "bad_field"),
        ("bad_field_hello_period", _raw_frame(p.MsgType.HELLO, 14, struct.pack("<BH", 1, 5)),
         "bad_field"),
        ("bad_field_arm_watchdog", _raw_frame(p.MsgType.ARM, 15, struct.pack("<H", 50)),
         "bad_field"),
        ("bad_field_disarm_mode", _raw_frame(p.MsgType.DISARM, 16, b"\x02"), "bad_field"),
        ("bad_cobs_block_past_end", b"\x09\x05\x01\x02\x00", "bad_cobs"),
        ("oversize", bytes(range(1, 71)) + b"\x00", "oversize"),
    ]


def _stream() -> tuple[bytes, list[dict[str, object]], int]:
    """Garbage, a frame, a frame whose delimiter was lost (it swallows the next one), idle
    delimiters, and frames: what resynchronisation must recover."""
    f = [p.encode_frame(p.Heartbeat(), s) for s in range(20, 26)]
    stream = (b"\x13\x37\xff\x42" + b"\x00"  # garbage ended by a delimiter: one bad frame
              + f[0]
              + f[1][:-1] + f[2]  # f1 lost its delimiter: f1+f2 decode as one bad frame
              + b"\x00\x00"  # idle fill: ignored, not counted
              + f[3] + f[4] + f[5])
    expect = [{"type": "HEARTBEAT", "seq": s} for s in (20, 23, 24, 25)]
    return stream, expect, 2


def build() -> dict[str, bytes | str]:
    """file name -> contents."""
    files: dict[str, bytes | str] = {}
    cases = []
    for name, msg, seq in VALID:
        data = p.encode_frame(msg, seq)
        files[f"{name}.bin"] = data
        direction = "board_to_pc" if msg.TYPE in p.BOARD_TYPES else "pc_to_board"
        cases.append({"file": f"{name}.bin", "direction": direction, "valid": True,
                      "type": msg.TYPE.name, "type_code": int(msg.TYPE), "seq": seq,
                      "fields": _fields(msg), "hex": data.hex()})
    for name, data, reason in _bad_cases():
        files[f"{name}.bin"] = data
        cases.append({"file": f"{name}.bin", "direction": "pc_to_board"
                      if name != "bad_field_report_adc" else "board_to_pc", "valid": False,
                      "reason": reason, "hex": data.hex()})
    stream, expect, bad = _stream()
    files["stream.bin"] = stream
    table = _calibration_table()
    files["calibration_table.bin"] = table
    vectors = {
        "protocol_version": p.PROTOCOL_VERSION,
        "crc": {"algorithm": "CRC-16/XMODEM", "check_input": "123456789",
                "check_value": p.crc16_xmodem(b"123456789")},
        "notes": "Each .bin holds the exact bytes on the wire, delimiter included. A decoder "
                 "accepting only the other side's types (pc_to_board: types < 0x80) must "
                 "yield the fields of a valid case and count an invalid one under `reason`.",
        "cases": cases,
        "stream": {"file": "stream.bin", "accept": "pc_to_board", "frames": expect,
                   "bad_frames": bad},
        "calibration_table": {"file": "calibration_table.bin",
                              "crc": p.crc16_xmodem(table),
                              "layout": "per channel (hexgait.names.JOINTS order): pin u8, "
                                        "min_us u16, max_us u16, safe_us u16, little-endian"},
    }
    files["vectors.json"] = json.dumps(vectors, indent=1) + "\n"
    # the generated C header lives once, in firmware/hexgait_bridge/ (checked there)
    return files


def _calibration():
    from hexgait.hardware.calibration import load_calibration

    return load_calibration(HERE.parents[1] / "configs" / "calibration")


def _calibration_table() -> bytes:
    return _calibration().board_table()


def main() -> None:
    for name, content in build().items():
        path = HERE / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
    print(f"wrote {len(build())} files to {HERE}")


if __name__ == "__main__":
    main()
