"""The real robot's commands: `run-robot`, `virtual-robot` (a simulated robot on a pty to
rehearse with), `compare` (E5) and `firmware-header`. Heavy modules are imported inside the
commands."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from hexgait.cli.common import (
    CalibrationOpt,
    ConfigArg,
    HardwareOpt,
    LabelOpt,
    OutOpt,
    SeedOpt,
    SetOpt,
    fail,
    labelled,
    load_run_config,
    new_app,
    problems,
)

app = new_app()


#: HardwareSettings fields that have a command-line option, and the option as typed.
OPTION_OF_FIELD = {"baud": "--baud", "link_timeout_s": "--link-timeout"}


def _load_hardware(hardware: Path | None, calibration: Path | None, **overrides: Any):
    """Settings and calibration; `overrides` are HardwareSettings fields given on the command
    line (None: not given), and their errors name the option (OPTION_OF_FIELD)."""
    from pydantic import ValidationError

    from hexgait.hardware.calibration import (
        HardwareSettings,
        load_calibration,
        load_hardware_settings,
    )
    from hexgait.reading import ConfigError

    try:
        settings = load_hardware_settings(hardware)
        given = {k: v for k, v in overrides.items() if v is not None}
        if given:
            try:
                settings = HardwareSettings.model_validate(settings.model_dump() | given)
            except ValidationError as exc:
                for err in exc.errors():
                    name = str(err["loc"][0]) if err["loc"] else ""
                    option = OPTION_OF_FIELD.get(name, "--" + name.replace("_", "-"))
                    typer.echo(f"error: {option}: {err['msg']} (got {err.get('input')!r})",
                               err=True)
                raise typer.Exit(2) from None
        folder = calibration or (Path(settings.calibration_dir) if settings.calibration_dir
                                 else None)
        return settings, load_calibration(folder)
    except ConfigError as exc:
        raise problems(exc) from None


def link_problem(link: Path) -> str | None:
    """Why `--link` cannot be made at `link` (a one-line message), or None."""
    if link.is_symlink():
        return (f"--link {link}: a symlink already exists there (to {os.readlink(link)}); "
                "refusing to replace it: remove it yourself or choose another path")
    if link.exists():
        return f"--link {link}: exists and is not a symlink; refusing to replace it"
    if not link.parent.is_dir():
        return f"--link {link}: the folder {link.parent} does not exist"
    return None


def make_link(link: Path, target: str) -> str | None:
    """Make the symlink `link` -> `target`, never replacing anything; a one-line message
    when it cannot be made, else None."""
    problem = link_problem(link)
    if problem:
        return problem
    try:
        link.symlink_to(target)  # fails, rather than replaces, if something appeared there
    except FileExistsError:
        return f"--link {link}: something appeared there meanwhile; refusing to replace it"
    except OSError as exc:
        return f"--link {link}: cannot make the symlink ({exc.strerror or exc})"
    return None


def remove_link(link: Path, target: str) -> bool:
    """Remove the symlink this command made, only if it still points to `target`."""
    try:
        if link.is_symlink() and os.readlink(link) == target:
            link.unlink()
            return True
    except OSError:
        pass
    return False


def _sigterm_as_interrupt() -> None:
    """SIGTERM ends a session as Ctrl-C does: through the finally blocks that disarm."""
    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


@app.command("run-robot")
def run_robot(
    config: ConfigArg = None,
    port: Annotated[str | None, typer.Option("--port", help="Serial device (/dev/ttyUSB0, a "
                                             "virtual robot's pty) or pyserial URL "
                                             "(socket://host:port, rfc2217://host:port).",
                                             show_default=False)] = None,
    baud: Annotated[int | None, typer.Option("--baud", help="UART rate of the radios and "
                                             "the firmware (default 57600).",
                                             show_default=False)] = None,
    steps: Annotated[int | None, typer.Option("--steps", min=1, help="Recall steps (default:"
                                              " the config's simulation.recall_steps).",
                                              show_default=False)] = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Handshake, sensors and recall, "
                                          "but never arm: nothing moves.")] = False,
    link_timeout: Annotated[float | None, typer.Option(
        "--link-timeout", help="Seconds without a valid report before the link counts as "
                               "lost (default 0.5).", show_default=False)] = None,
    hardware: HardwareOpt = None,
    calibration: CalibrationOpt = None,
    out: OutOpt = Path("results"),
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """Walk the real robot (or a virtual one) over the link.

    Handshake, arm, the gait loop, and disarm to the safe stance on exit, Ctrl-C, error or
    link loss (docs/protocol.md)."""
    cfg, overrides = load_run_config(config, set_, seed)
    settings, cal = _load_hardware(hardware, calibration, baud=baud,
                                   link_timeout_s=link_timeout)
    port = port or settings.port
    if not port:
        raise fail("no port: give --port PORT (or `port:` in the --hardware file)", 2)
    from hexgait.hardware.link import LinkError
    from hexgait.hardware.session import run_robot as session

    _sigterm_as_interrupt()

    def figures(folder: Path, records: list, turning: frozenset[str]) -> None:
        from hexgait.study.views.plots import write_run_figures

        write_run_figures(folder, records, turning=turning, phase_s=cfg.simulation.phase_s)

    try:
        with labelled(label, config, overrides):
            session(cfg, settings, cal, port, steps=steps, dry_run=dry_run, out_dir=out,
                    echo=typer.echo, warn=lambda line: typer.echo(f"warning: {line}", err=True),
                    figures=figures)
    except KeyboardInterrupt:
        typer.echo("interrupted: the run folder keeps what was logged (status INCOMPLETE, or "
                   "FAILED when the disarm was not confirmed: see the line above)", err=True)
        raise typer.Exit(130) from None
    except LinkError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(str(exc)) from None


@app.command("virtual-robot")
def virtual_robot(
    config: ConfigArg = None,
    link: Annotated[Path | None, typer.Option("--link", help="Also make this symlink to the "
                                              "pty (a stable name for --port).",
                                              show_default=False)] = None,
    tcp: Annotated[str | None, typer.Option("--tcp", help="Serve on HOST:PORT instead of a "
                                            "pty (run-robot --port socket://HOST:PORT).",
                                            show_default=False)] = None,
    speed: Annotated[float, typer.Option("--speed", min=0.05, max=20.0,
                                         help="Simulated seconds per wall-clock second.")
                     ] = 1.0,
    drop: Annotated[float, typer.Option("--drop", min=0.0, max=1.0,
                                        help="Probability that a frame is lost.")] = 0.0,
    corrupt: Annotated[float, typer.Option("--corrupt", min=0.0, max=1.0,
                                           help="Probability that a bit of a frame flips.")
                       ] = 0.0,
    delay: Annotated[float, typer.Option("--delay", min=0.0, max=1.0,
                                         help="Probability that a frame starts a stall.")
                     ] = 0.0,
    delay_s: Annotated[float, typer.Option("--delay-s", min=0.0, max=10.0,
                                           help="Length of a stall.")] = 0.2,
    fault_seed: Annotated[int, typer.Option("--fault-seed", help="Seed of the link faults.")
                          ] = 0,
    silence_after: Annotated[float | None, typer.Option(
        "--silence-after", help="Stop sending reports this many seconds after the first ARM.",
        show_default=False)] = None,
    deaf_after: Annotated[float | None, typer.Option(
        "--deaf-after", help="Stop hearing the PC this many seconds after the first ARM "
                             "(the watchdog fires).", show_default=False)] = None,
    sessions: Annotated[int | None, typer.Option("--sessions", min=1, help="Exit after this "
                                                 "many armed sessions ended (default: run "
                                                 "until Ctrl-C).", show_default=False)] = None,
    board: Annotated[str, typer.Option("--board", help="python: the Python model of the "
                                       "firmware; firmware: the firmware ELF itself on an "
                                       "emulated ATmega2560 (simavr, in lockstep with the "
                                       "physics; docs/hardware.md section 8).")] = "python",
    elf: Annotated[Path | None, typer.Option("--elf", help="With --board firmware: the ELF "
                                             "(default firmware/build/avr/"
                                             "hexgait_bridge.elf).", show_default=False)] = None,
    harness: Annotated[Path | None, typer.Option("--harness", help="With --board firmware: "
                                                 "the emulator (default firmware/build/"
                                                 "hexgait_sim).", show_default=False)] = None,
    calibration: CalibrationOpt = None,
    out: OutOpt = Path("results"),
    protocol_version: Annotated[int, typer.Option("--protocol-version", hidden=True)] = 0,
    set_: SetOpt = None, seed: SeedOpt = None, label: LabelOpt = None,
) -> None:
    """A simulated robot on a pty, for rehearsing run-robot without hardware.

    It speaks the link protocol (docs/protocol.md) and walks the MuJoCo simulation of the
    config; walk it with `hexgait run-robot --port <its path>`. With --board firmware the
    board is the robot's own firmware (the ELF that would be flashed) on an emulated
    ATmega2560; the run folder then also has the board's pulse and UART logs (board/)."""
    if board not in ("python", "firmware"):
        raise fail(f"--board {board}: one of python, firmware", 2)
    if board == "python" and (elf is not None or harness is not None):
        raise fail(f"{'--elf' if elf is not None else '--harness'}: only with --board "
                   "firmware", 2)
    if board == "firmware" and protocol_version:
        raise fail("--protocol-version: only with --board python (the firmware has its own)",
                   2)
    cfg, overrides = load_run_config(config, set_, seed)
    _, cal = _load_hardware(None, calibration)
    from hexgait.hardware import protocol as p
    from hexgait.hardware.virtual.faults import LinkFaults
    from hexgait.hardware.virtual.firmware import FirmwareError, firmware_files
    from hexgait.hardware.virtual.robot import sim_virtual_robot
    from hexgait.hardware.virtual.server import PtyTransport, TcpTransport, serve
    from hexgait.runs import file_sha256, open_run
    from hexgait.sim.model import model_file
    from hexgait.study.experiments.rehearsal import write_virtual_run

    try:
        faults = LinkFaults(drop, corrupt, delay, delay_s, fault_seed, silence_after, deaf_after)
    except ValueError as exc:
        raise fail(str(exc), 2) from None
    firmware: dict[str, Any] | None = None
    if board == "firmware":
        try:
            elf, harness = firmware_files(elf, harness)
        except FirmwareError as exc:
            raise fail(str(exc), 2) from None
        firmware = {"elf": str(elf), "elf_sha256": file_sha256(elf), "harness": str(harness)}
    if tcp is not None:
        host, _, port_text = tcp.rpartition(":")
        try:
            transport: Any = TcpTransport(host or "127.0.0.1", int(port_text))
        except (ValueError, OSError) as exc:
            raise fail(f"--tcp {tcp}: {exc}", 2) from None
    else:
        if link is not None:
            problem = link_problem(link)
            if problem:
                raise fail(problem, 2)
        transport = PtyTransport()
    made_link = False
    if link is not None and tcp is None:
        problem = make_link(link, transport.path)
        if problem:
            transport.close()
            raise fail(problem, 2)
        made_link = True
    elif link is not None:
        transport.close()
        raise fail(f"--link {link}: only for a pty; with --tcp, run-robot takes "
                   f"--port {transport.path}", 2)
    where = f"{transport.path}" + (f" (link {link})" if made_link else "")

    def announce() -> None:
        typer.echo(f"virtual robot: serving on {where}"
                   + (" (board: the firmware ELF, emulated)" if firmware else ""))
        typer.echo("walk it with: hexgait run-robot --port "
                   f"{link if made_link else transport.path}" + (f" {config}" if config else ""))
        sys.stdout.flush()

    extra = {"device": transport.path, "link": str(link) if made_link else None,
             "speed": speed, "faults": faults.__dict__, "calibration": cal.as_dict(),
             "board": board, "firmware": firmware}
    robot = None
    if firmware is None:
        robot = sim_virtual_robot(cfg, cal, faults,
                                  protocol_version=protocol_version or p.PROTOCOL_VERSION)
        announce()
    _sigterm_as_interrupt()
    try:
        with labelled(label, config, overrides), \
                open_run(out, "virtual-robot", cfg, model_path=model_file(), extra=extra) as run:
            if robot is None:
                robot = _firmware_robot(cfg, cal, faults, elf, harness, run.path / "board")
                announce()
            try:
                result = serve(robot, transport, speed=speed, sessions=sessions)
            finally:
                robot.close()  # the emulator flushes its logs into the run folder
            summary = write_virtual_run(run.path, cfg, robot)
            run.update(summary=summary, serve=result.__dict__)
    except FirmwareError as exc:
        raise fail(str(exc)) from None
    finally:
        transport.close()
        if made_link and link is not None:
            remove_link(link, transport.path)
    lines = [f"stopped: {result.ended_by} after {result.wall_seconds:.1f} s "
             f"({result.sim_seconds:.1f} s simulated, {result.lag_resyncs} lag resyncs)"]
    if result.real_time_factor is not None:
        lines.append(f"real-time factor: {result.real_time_factor:.2f} (simulated seconds per "
                     f"wall second of work; {result.busy_seconds:.1f} s busy)")
    timing = summary.get("firmware")
    if timing:
        lines.append(f"firmware: {timing['emulated_s']:.1f} s emulated in "
                     f"{timing['cycles_per_step']} cycles per body step "
                     f"({timing['cycles_per_step'] / 16000:g} ms), the emulator "
                     f"alone {timing['emulator_real_time_factor']}x real time; pulse and UART "
                     f"logs in {run.path / 'board'}")
    if summary.get("first_arm_s") is not None:
        lines.append(f"walked {summary['distance_walked_m']:.2f} m since the first ARM, net "
                     f"{summary['net_displacement_m']:.2f} m; collision: "
                     f"{'yes' if summary.get('collided') else 'no'}, fall: "
                     f"{'yes' if summary.get('fell') else 'no'}")
    else:
        lines.append("never armed: the robot did not move")
    dec = summary["board_decoder"]
    lines.append(f"frames from the PC: {dec['frames']} valid, {dec['bad']} bad; faults: "
                 f"to robot {summary['to_board']}, to PC {summary['to_pc']}")
    for line in lines:
        typer.echo(line)
    typer.echo(f"run folder: {run.path}")


def _firmware_robot(cfg: Any, cal: Any, faults: Any, elf: Path | None, harness: Path | None,
                    log_dir: Path) -> Any:
    """The MuJoCo body with the firmware ELF on the emulated board as its board."""
    from hexgait.hardware.virtual.bodies import SimBody
    from hexgait.hardware.virtual.firmware import FirmwareBoard
    from hexgait.hardware.virtual.robot import VirtualRobot

    body = SimBody.from_config(cfg, cal)
    return VirtualRobot(FirmwareBoard.start(cal, elf, harness, log_dir), body, faults)


@app.command("compare")
def compare(
    run_dir: Annotated[Path, typer.Argument(help="A `simulate` or `virtual-robot` run folder.")],
    measured: Annotated[Path, typer.Option("--measured", help="CSV with columns t, x, y "
                                           "(s, m; the config's world frame).")],
    offset_s: Annotated[float, typer.Option("--offset-s", help="Added to the measured times "
                                            "to align them with the run's.")] = 0.0,
    out: OutOpt = Path("results"),
) -> None:
    """Paper E5 (Fig. 10): a measured trajectory against a simulated run.

    Plots both and reports the deviation measures of hexgait.study.measures.deviation
    (docs/protocol.md, section 11)."""
    from hexgait.study.experiments.compare import CompareError
    from hexgait.study.experiments.compare import compare as run_compare

    try:
        run_compare(run_dir, measured, out, offset_s=offset_s, echo=typer.echo)
    except CompareError as exc:
        raise fail(str(exc), 2) from None


@app.command("firmware-header")
def firmware_header(
    calibration: CalibrationOpt = None,
    hardware: HardwareOpt = None,
    out: Annotated[Path | None, typer.Option("--out", help="Write the header here (default: "
                                             "standard output).", show_default=False)] = None,
) -> None:
    """Print the firmware's C header (hexgait_config.h).

    Channel map from hexgait.names; pins, pulse limits and safe stance from the calibration;
    the protocol constants."""
    settings, cal = _load_hardware(hardware, calibration)
    from hexgait.hardware.firmware_header import firmware_header as make_header

    text = make_header(cal, settings)
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text)
        typer.echo(f"wrote {out} (calibration crc 0x{cal.crc:04X})")
