"""Write, or check, the firmware's generated header firmware/hexgait_bridge/hexgait_config.h:
the pin map, pulse limits, safe stance and protocol constants, from hexgait/names.py and the
calibration, exactly as `hexgait firmware-header` makes them (hexgait.hardware.firmware_header).

    python scripts/gen_firmware_header.py            # rewrite the header
    python scripts/gen_firmware_header.py --check    # exit 1 (and show the diff) if stale
    python scripts/gen_firmware_header.py --calibration DIR --hardware FILE --out PATH

After a calibration change: run it, rebuild (make -C firmware), flash. The handshake refuses
a firmware built from another calibration (HELLO_ACK.calibration_crc), and the tests and
.ci/run check that the committed header is the generated one.
"""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

HEADER = ROOT / "firmware" / "hexgait_bridge" / "hexgait_config.h"


def generate(calibration: Path | None = None, hardware: Path | None = None) -> str:
    from hexgait.hardware.calibration import load_calibration, load_hardware_settings
    from hexgait.hardware.firmware_header import firmware_header

    settings = load_hardware_settings(hardware)
    folder = calibration or (Path(settings.calibration_dir) if settings.calibration_dir
                             else None)
    return firmware_header(load_calibration(folder), settings)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="compare instead of writing; exit 1 when they differ")
    parser.add_argument("--calibration", type=Path, default=None,
                        help="calibration folder (default: configs/calibration)")
    parser.add_argument("--hardware", type=Path, default=None,
                        help="link settings YAML (default: the built-in defaults)")
    parser.add_argument("--out", type=Path, default=HEADER, help=f"default: {HEADER}")
    args = parser.parse_args(argv)
    from hexgait.reading import ConfigError

    try:
        text = generate(args.calibration, args.hardware)
    except ConfigError as exc:
        for line in exc.problems:
            print(f"error: {line}", file=sys.stderr)
        return 2
    if args.check:
        current = args.out.read_text() if args.out.exists() else ""
        if current == text:
            print(f"{args.out}: up to date")
            return 0
        sys.stdout.writelines(difflib.unified_diff(
            current.splitlines(keepends=True), text.splitlines(keepends=True),
            str(args.out), "generated"))
        print(f"{args.out}: stale; regenerate it with python scripts/gen_firmware_header.py",
              file=sys.stderr)
        return 1
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
