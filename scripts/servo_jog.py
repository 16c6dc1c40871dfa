"""Hold one servo at a chosen pulse width, the others at the safe stance: the tool of the
calibration procedure in docs/hardware.md (neutral, microseconds per degree, direction,
limits of each joint, with the robot on a stand).

    python scripts/servo_jog.py --port /dev/ttyUSB0 --joint L1_swing --us 1600
    python scripts/servo_jog.py --port /dev/ttyUSB0 --joint R2_lift --us 1400 --hold 10

It opens the link as run-robot does (HELLO, checks the firmware's version and calibration
CRC), ARMs, streams POSE frames at 50 Hz, prints the board's reports (touch bits, raw
distance ADC, state) twice a second, and on the end of --hold, Ctrl-C or an error sends
DISARM (the safe stance; --relax: free the servos). The board clamps every pulse to the
limits it was built with and moves at most 76 us per 20 ms, so a first test of a wider
range needs wider limits in configs/calibration/servos.yaml and a regenerated, reflashed
header (scripts/gen_firmware_header.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    from hexgait.hardware import protocol as p
    from hexgait.hardware.calibration import load_calibration
    from hexgait.hardware.link import Link, LinkError, open_port
    from hexgait.names import JOINTS
    from hexgait.reading import ConfigError

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", required=True, help="serial device or pyserial URL")
    parser.add_argument("--baud", type=int, default=57600)
    parser.add_argument("--joint", required=True, choices=JOINTS)
    parser.add_argument("--us", type=int, required=True, help="pulse width, microseconds")
    parser.add_argument("--hold", type=float, default=5.0, help="seconds (default 5)")
    parser.add_argument("--relax", action="store_true", help="free the servos at the end")
    parser.add_argument("--calibration", type=Path, default=None)
    args = parser.parse_args(argv)
    try:
        cal = load_calibration(args.calibration)
    except ConfigError as exc:
        for line in exc.problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    ch = JOINTS.index(args.joint)
    lo, hi = (int(v[ch]) for v in cal.pulse_limits_us)
    if not lo <= args.us <= hi:
        print(f"note: {args.us} us is outside {args.joint}'s limits [{lo}, {hi}]: the board "
              "clamps it (the reports' CLAMPED flag)")
    pulses = [int(v) for v in cal.safe_pulses_us]
    pulses[ch] = max(0, min(0xFFFF, args.us))
    try:
        link = Link(open_port(args.port, args.baud))
    except LinkError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1

    def poll() -> list[p.Frame]:
        return [f for _, f in link.poll()]

    armed = False
    try:
        link.send_flush()
        ack = None
        for _ in range(3):
            seq = link.send(p.Hello(p.PROTOCOL_VERSION, 20))
            deadline = time.monotonic() + 0.5
            while ack is None and time.monotonic() < deadline:
                ack = next((f.msg for f in poll() if isinstance(f.msg, p.HelloAck)
                            and f.msg.echo_seq == seq), None)
                time.sleep(0.005)
            if ack is not None:
                break
        if ack is None:
            print("error: no answer to the handshake", file=sys.stderr)
            return 1
        if ack.protocol_version != p.PROTOCOL_VERSION or ack.calibration_crc != cal.crc:
            print(f"error: the firmware speaks protocol {ack.protocol_version} with calibration "
                  f"crc 0x{ack.calibration_crc:04X}; this calibration is 0x{cal.crc:04X}: "
                  "regenerate the header and flash it", file=sys.stderr)
            return 1
        link.send(p.Arm(0))
        armed = True
        print(f"{args.joint} (channel {ch}, pin {int(cal.pins[ch])}) -> {pulses[ch]} us for "
              f"{args.hold:g} s; Ctrl-C stops")
        end = time.monotonic() + args.hold
        shown = 0.0
        while time.monotonic() < end:
            link.send(p.Pose(pulses))
            for f in poll():
                if isinstance(f.msg, p.Report) and time.monotonic() - shown >= 0.5:
                    r = f.msg
                    shown = time.monotonic()
                    bits = "".join("1" if b else "0" for b in r.touch_states())
                    print(f"  {p.BoardState(r.state).name:11s} touch {bits} adc "
                          f"{r.distance_adc:4d} flags {r.flags} rx_errors {r.rx_errors}")
            time.sleep(0.02)
    except KeyboardInterrupt:
        pass
    except LinkError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        if armed:
            mode = p.DisarmMode.RELAX if args.relax else p.DisarmMode.SAFE_STANCE
            for _ in range(3):
                try:
                    link.send(p.Disarm(mode))
                except LinkError:
                    break
                time.sleep(0.05)
            print("disarmed: " + ("servos free" if args.relax else "safe stance"))
        link.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
