"""Run folders: one per run, timestamped, never overwritten, with a manifest that records the
config, seed, versions, git commit, model hash and status.

The status is RUNNING while the run works, then COMPLETED, FAILED (an error) or INCOMPLETE
(interrupted: what was finished is on disk and readable).

When a run ends, whatever the status, the manifest is sealed: `files` maps the relative path of
every regular file in the folder (except manifest.json) to its `sha256` and `bytes`, and
`manifest_sha256` is the SHA-256 of the manifest itself as canonical JSON (sorted keys, no
spaces) without that key. `verify_folder` checks both; `hexgait check` uses it.

Every file of a run is written without following links: temporary files are created
exclusively (`tempfile.mkstemp`: O_CREAT | O_EXCL | O_NOFOLLOW) in the folder they are for and
moved over the final name with `os.replace`, which replaces a planted link instead of writing
through it."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from contextvars import ContextVar
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import IO, Any

from hexgait.config import ExperimentConfig

RUNNING, COMPLETED, FAILED, INCOMPLETE = "RUNNING", "COMPLETED", "FAILED", "INCOMPLETE"
MANIFEST = "manifest.json"
FILES, SEAL = "files", "manifest_sha256"
_PACKAGES = ("hexgait", "numpy", "numba", "llvmlite", "mujoco", "pydantic", "typer", "pyyaml",
             "pyserial", "matplotlib")
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_TEMP_SUFFIX = ".tmp"


def _file_mode() -> int:
    """0o666 less the process umask: what open() would give a new file (mkstemp gives 0o600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _file_mode()


class RunFolderError(ValueError):
    """A run folder or manifest that cannot be used; the message is one line naming the file."""


class RunInterrupted(Exception):
    """Raised from inside a run to stop it as an interruption (status INCOMPLETE, sealed, and
    resumable), as Ctrl-C does: a cluster that went away mid-run, say."""


class RunLocked(RunFolderError):
    """Another live process is writing the run folder."""


def _lock(path: Path) -> int:
    """An exclusive OS lock on the run folder itself (flock on the directory), held while a
    process writes it and released by the kernel when that process dies, so a crashed run
    can be resumed and a live one cannot be written twice. Returns the descriptor."""
    import fcntl

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _NOFOLLOW)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise RunLocked(f"{path}: another hexgait process is writing this run folder (it is "
                        "locked); wait for it to end or stop it, then resume") from None
    except OSError:
        os.close(fd)
        raise
    return fd


def _inside_run(path: Path) -> Path | None:
    """The run folder that `path` is (or lies inside), if any."""
    for folder in [path, *path.parents]:
        if (folder / MANIFEST).is_file():
            return folder
    return None


def refuse_inside_run(path: str | Path, what: str) -> None:
    """RunFolderError when `path` would write into an existing run folder: a run folder is
    its own command's, and a file added after it is sealed would fail `hexgait check`."""
    found = _inside_run(Path(os.path.abspath(path)))
    if found is not None:
        raise RunFolderError(f"{what} {path}: inside the run folder {found}; a run folder is "
                             "written only by its own command (choose a path outside it)")


def new_run_dir(parent: str | Path, command: str) -> Path:
    """Create and return a fresh folder `parent/<command>-<UTC timestamp>[-n]`; a parent that
    is (or lies inside) a run folder is refused (RunFolderError)."""
    parent = Path(parent)
    refuse_inside_run(parent, "--out")
    parent.mkdir(parents=True, exist_ok=True)
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    for n in range(1000):
        path = parent / (f"{command}-{stamp}" + (f"-{n}" if n else ""))
        try:
            path.mkdir()  # fails if it exists: a run never reuses a folder
        except FileExistsError:
            continue
        return path
    raise RuntimeError(f"could not create a new run folder under {parent}")


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def git_commit(start: Path | None = None) -> str | None:
    """The commit of the checkout hexgait runs from (with '+dirty' when it has changes)."""
    where = start or Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True,
                                text=True, timeout=5)
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=where, capture_output=True, text=True, timeout=5)
        return commit.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


# ---------------------------------------------------------------------------------------------
# Reading and writing without following links


def _open_regular(path: Path) -> int:
    """A read descriptor of `path`, refusing a symbolic link or anything but a regular file."""
    fd = os.open(path, os.O_RDONLY | _NOFOLLOW)
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OSError(f"{path}: not a regular file")
    return fd


def open_regular(path: str | Path) -> IO[bytes]:
    """A regular file opened for reading in binary; a symbolic link (or anything else) is an
    OSError. For a file read a buffer at a time."""
    return os.fdopen(_open_regular(Path(path)), "rb")


def file_sha256(path: str | Path) -> str:
    return file_record(path)["sha256"]


def file_record(path: str | Path) -> dict[str, Any]:
    """{"sha256": ..., "bytes": ...} of a regular file (a symbolic link is refused)."""
    digest = hashlib.sha256()
    size = 0
    with os.fdopen(_open_regular(Path(path)), "rb") as handle:
        while chunk := handle.read(1 << 20):
            digest.update(chunk)
            size += len(chunk)
    return {"sha256": digest.hexdigest(), "bytes": size}


def read_regular(path: str | Path) -> bytes:
    """The bytes of a regular file; a symbolic link (or anything else) is an OSError."""
    with os.fdopen(_open_regular(Path(path)), "rb") as handle:
        return handle.read()


def is_temporary(name: str) -> bool:
    """A temporary file of `atomic_write` (or of earlier versions: `x.tmp`, `x.tmp.npz`)."""
    return name.endswith(_TEMP_SUFFIX) or name.endswith(_TEMP_SUFFIX + ".npz")


@contextmanager
def atomic_write(path: str | Path, mode: str = "w", *, newline: str | None = None
                 ) -> Iterator[IO[Any]]:
    """Write `path` whole or not at all: a temporary file created exclusively beside it, then
    `os.replace` (which replaces a symbolic link at `path`, never writes through it)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=_TEMP_SUFFIX, dir=path.parent)
    try:
        os.fchmod(fd, _FILE_MODE)
        binary = "b" in mode
        with os.fdopen(fd, mode, **({} if binary else {"newline": newline,
                                                       "encoding": "utf-8"})) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            os.unlink(tmp)
        raise


def create_exclusive(path: str | Path, *, newline: str | None = "") -> IO[str]:
    """A new text file opened for writing; fails if anything (a file, a link) is at `path`.
    For files written row by row so that an interrupted run keeps every finished row."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW, 0o644)
    return os.fdopen(fd, "w", newline=newline, encoding="utf-8")


def run_subdir(run_dir: str | Path, name: str) -> Path:
    """`run_dir/name` as a real folder: a symbolic link planted there is removed first."""
    path = Path(run_dir) / name
    if path.is_symlink():
        path.unlink()
    path.mkdir(exist_ok=True)
    if path.is_symlink() or not path.is_dir():
        raise RunFolderError(f"{path}: not a folder")
    return path


def _write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    with atomic_write(path) as handle:  # a reader never sees a half-written manifest
        handle.write(json.dumps(data, indent=2, default=str) + "\n")


# ---------------------------------------------------------------------------------------------
# The seal


def folder_files(run_dir: str | Path) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """({relative path: file_record} of every regular file except the manifest, [relative
    paths of anything else: symbolic links, sockets, ...]). Links are never followed."""
    root = Path(run_dir)
    files: dict[str, dict[str, Any]] = {}
    others: list[str] = []
    for folder, dirs, names in os.walk(root, followlinks=False):
        here = Path(folder)
        for d in list(dirs):
            if (here / d).is_symlink():
                others.append((here / d).relative_to(root).as_posix())
                dirs.remove(d)
        for name in names:
            path = here / name
            rel = path.relative_to(root).as_posix()
            if rel == MANIFEST:
                continue
            if stat.S_ISREG(os.lstat(path).st_mode):
                files[rel] = file_record(path)
            else:
                others.append(rel)
    return dict(sorted(files.items())), sorted(others)


def manifest_digest(manifest: dict[str, Any]) -> str:
    """SHA-256 of the manifest as canonical JSON (sorted keys, no spaces), without its seal."""
    plain = json.loads(json.dumps({k: v for k, v in manifest.items() if k != SEAL},
                                  default=str))
    text = json.dumps(plain, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _is_hex64(value: Any) -> bool:
    return (isinstance(value, str) and len(value) == 64
            and all(c in "0123456789abcdef" for c in value))


def files_record(manifest: dict[str, Any], source: str) -> dict[str, dict[str, Any]]:
    """The manifest's `files` mapping, checked for shape; RunFolderError when malformed."""
    files = manifest.get(FILES)
    if not isinstance(files, dict):
        raise RunFolderError(f"{source}: '{FILES}' is missing or not a mapping (a run "
                             "records the SHA-256 of its files when it ends)")
    for rel, rec in files.items():
        parts = rel.split("/")
        if (not rel or rel.startswith("/") or "\\" in rel or any(p in ("", ".", "..")
                                                               for p in parts)):
            raise RunFolderError(f"{source}: '{FILES}' names {rel!r}, not a path inside the "
                                 "run folder")
        if (not isinstance(rec, dict) or not _is_hex64(rec.get("sha256"))
                or not isinstance(rec.get("bytes"), int) or isinstance(rec.get("bytes"), bool)
                or rec["bytes"] < 0):
            raise RunFolderError(f"{source}: '{FILES}' entry {rel!r} is not "
                                 "{\"sha256\": <64 hex digits>, \"bytes\": <size>}")
    return files


def verify_folder(run_dir: str | Path, manifest: dict[str, Any], *, limit: int = 20
                  ) -> tuple[list[str], set[str]]:
    """(one line per problem, relative paths of files that are not as recorded). Checks the
    manifest's own seal and every file against `files`; a file in the folder that `files` does
    not list, and any link, is a problem too. RunFolderError when the record is malformed."""
    source = str(Path(run_dir) / MANIFEST)
    recorded = files_record(manifest, source)
    seal = manifest.get(SEAL)
    if not _is_hex64(seal):
        raise RunFolderError(f"{source}: '{SEAL}' is missing or not a SHA-256 (the manifest "
                             "is sealed when the run ends)")
    lines: list[str] = []
    if manifest_digest(manifest) != seal:
        lines.append(f"FAIL: {source}: edited after the run ended (its content does not match "
                     f"its {SEAL})")
    found, others = folder_files(run_dir)
    bad: set[str] = set()
    for rel, rec in recorded.items():
        now = found.get(rel)
        if now is None:
            lines.append(f"FAIL: {rel}: listed in the manifest but missing (or not a regular "
                         "file)")
        elif now != rec:
            what = (f"{now['bytes']} bytes, the manifest says {rec['bytes']}"
                    if now["bytes"] != rec["bytes"] else "its SHA-256 differs from the manifest's")
            lines.append(f"FAIL: {rel}: changed since the run ended ({what})")
        else:
            continue
        bad.add(rel)
    for rel in sorted(set(found) - set(recorded)):
        lines.append(f"FAIL: {rel}: in the run folder but not among the manifest's files")
        bad.add(rel)
    for rel in others:
        lines.append(f"FAIL: {rel}: a symbolic link or special file in the run folder")
        bad.add(rel)
    if len(lines) > limit:
        lines = [*lines[:limit - 1], f"FAIL: ... and {len(lines) - limit + 1} more problems "
                                     "with the run's files"]
    return lines, bad


# ---------------------------------------------------------------------------------------------
# Runs


@dataclass
class Run:
    """An open run folder and its manifest."""

    path: Path
    manifest: dict[str, Any] = field(default_factory=dict)

    def update(self, **fields: Any) -> None:
        self.manifest.update(fields)
        _write_json_atomic(self.path / MANIFEST, self.manifest)

    def end(self, status: str, **fields: Any) -> None:
        """Record the final status and seal the manifest: every file's SHA-256, then the
        manifest's own."""
        self.manifest.update(status=status, finished=_now(), **fields)
        try:
            files, others = folder_files(self.path)
        except OSError as exc:
            files, others = None, []
            self.manifest["files_error"] = f"{type(exc).__name__}: {exc}"
        self.manifest[FILES] = files
        if others:
            self.manifest["not_regular_files"] = others
        self.manifest.pop(SEAL, None)
        self.manifest[SEAL] = manifest_digest(self.manifest)
        _write_json_atomic(self.path / MANIFEST, self.manifest)


@dataclass(frozen=True)
class RunNaming:
    """How the runs opened in a `labelled` block were made: their label (a name for people:
    compare-runs' legends, the tables' `label` column, figure titles) and the command line's
    config overrides (`--set`, `--seed`: {dotted key: value})."""

    label: str | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)


_NAMING: ContextVar[RunNaming | None] = ContextVar("hexgait_run_naming", default=None)

#: The longest label a run may have.
MAX_LABEL = 100


def label_problem(label: str) -> str | None:
    """Why `label` cannot name a run (one line), or None: 1..MAX_LABEL characters on one
    line, printable."""
    if not label.strip():
        return "must not be empty"
    if len(label) > MAX_LABEL:
        return f"{len(label)} characters; at most {MAX_LABEL} are allowed"
    if not label.isprintable():
        return "must be one line of printable characters"
    return None


@contextmanager
def labelled(label: str | None, overrides: Mapping[str, Any] | None = None
             ) -> Iterator[RunNaming]:
    """Every run opened inside (`open_run`) records `label` and `overrides` in its manifest
    (`label`, `overrides`): what the CLI's --label, --set and --seed give, and what a script
    sets around a library call. A bad label is a ValueError naming it."""
    if label is not None and (problem := label_problem(label)):
        raise ValueError(f"--label {label!r}: {problem}")
    token = _NAMING.set(RunNaming(label, dict(overrides or {})))
    try:
        yield current_naming()
    finally:
        _NAMING.reset(token)


def current_naming() -> RunNaming:
    """The label and overrides of the enclosing `labelled` block (none: no label)."""
    return _NAMING.get() or RunNaming()


@contextmanager
def open_run(parent: str | Path, command: str, config: ExperimentConfig, *,
             model_path: Path | None = None, extra: dict[str, Any] | None = None,
             label: str | None = None) -> Iterator[Run]:
    """Create a run folder, write its manifest as RUNNING, and on leaving mark it COMPLETED,
    FAILED (an exception) or INCOMPLETE (KeyboardInterrupt / SystemExit), sealed (`Run.end`).
    A status the body set itself (FAILED, INCOMPLETE) is kept. The manifest's `label` is
    `label`, else the enclosing `labelled` block's, else the command's name; `overrides` the
    block's."""
    naming = current_naming()
    path = new_run_dir(parent, command)
    lock = _lock(path)
    run = Run(path)
    run.update(**{**dict(
        command=command,
        label=label or naming.label or command,
        overrides=dict(naming.overrides),
        status=RUNNING,
        started=_now(),
        argv=sys.argv,
        seed=config.seed,
        config=config.model_dump(mode="json"),
        versions=package_versions(),
        git_commit=git_commit(),
        model_file=str(model_path) if model_path else None,
        model_sha256=file_sha256(model_path) if model_path else None,
    ), **(extra or {})})  # a command's own label (robustness: the layout's) wins
    try:
        with _tracked(run):
            yield run
    finally:
        os.close(lock)


def clean_for_resume(run_dir: str | Path) -> list[str]:
    """Remove what an interrupted run (or anyone) left that is not the run's data: symbolic
    links anywhere in the folder and temporary files. Returns the relative paths removed."""
    root = Path(run_dir)
    removed = []
    for folder, dirs, names in os.walk(root, followlinks=False):
        here = Path(folder)
        for name in [*dirs, *names]:
            path = here / name
            if path.is_symlink() or (name in names and is_temporary(name)
                                     and stat.S_ISREG(os.lstat(path).st_mode)):
                path.unlink()
                removed.append(path.relative_to(root).as_posix())
        dirs[:] = [d for d in dirs if (here / d).is_dir() and not (here / d).is_symlink()]
    return sorted(removed)


@contextmanager
def resume_run(path: str | Path) -> Iterator[Run]:
    """Reopen an earlier run folder to finish it; the manifest records each resumption and
    what was removed from the folder before (links, temporary files: `clean_for_resume`)."""
    path = Path(path)
    read_manifest(path)
    lock = _lock(path)
    try:
        with _resumed(path) as run:
            yield run
    finally:
        os.close(lock)


@contextmanager
def _resumed(path: Path) -> Iterator[Run]:
    run = Run(path, read_manifest(path))  # read again under the lock
    if run.manifest.get("status") == COMPLETED:
        raise RunFolderError(f"{path}: already complete (it finished while this resume "
                             "waited); nothing to resume")
    resumed = run.manifest.get("resumed", [])
    if not isinstance(resumed, list):
        raise RunFolderError(f"{path / MANIFEST}: 'resumed' is not a list")
    removed = clean_for_resume(path)
    extra: dict[str, Any] = {}
    if removed:
        prior = run.manifest.get("removed_at_resume")
        extra["removed_at_resume"] = [*(prior if isinstance(prior, list) else []), *removed]
    run.manifest.pop(SEAL, None)
    run.update(status=RUNNING, resumed=[*resumed, _now()], versions_at_resume=package_versions(),
               git_commit_at_resume=git_commit(), files=None, **extra)
    with _tracked(run):
        yield run


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat()


@contextmanager
def _tracked(run: Run) -> Iterator[Run]:
    try:
        yield run
    except (KeyboardInterrupt, SystemExit, RunInterrupted):
        # a run that already knows it failed (a robot whose disarm was not confirmed) stays
        # FAILED when it is interrupted too
        failed = run.manifest.get("status") == FAILED
        run.end(FAILED if failed else INCOMPLETE,
                note="interrupted; the files written so far are complete up to this point")
        raise
    except BaseException as exc:
        run.end(FAILED, error=f"{type(exc).__name__}: {exc}")
        raise
    try:
        status = run.manifest.get("status")
        run.end(status if status in (FAILED, INCOMPLETE) else COMPLETED)
    except KeyboardInterrupt:
        run.update(status=INCOMPLETE, finished=_now(), note="interrupted while sealing")
        raise


# ---------------------------------------------------------------------------------------------
# Reading a manifest


def read_manifest(run_dir: str | Path) -> dict[str, Any]:
    """The manifest of a run folder, or RunFolderError (one line naming the file and what is
    wrong): no folder, no manifest, a link, not UTF-8, not JSON, not an object, no `command`
    or `status` string."""
    run_dir = Path(run_dir)
    path = run_dir / MANIFEST
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir}: not a folder")
    if path.is_symlink():
        raise RunFolderError(f"{path}: a symbolic link, not a run's manifest")
    try:
        with os.fdopen(_open_regular(path), "rb") as handle:
            raw = handle.read()
    except FileNotFoundError:
        raise RunFolderError(f"{run_dir}: not a hexgait run (no {MANIFEST})") from None
    except OSError as exc:
        raise RunFolderError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RunFolderError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RunFolderError(f"{path}: not JSON (line {exc.lineno} column {exc.colno}: "
                             f"{exc.msg})") from None
    except (ValueError, RecursionError) as exc:
        raise RunFolderError(f"{path}: not usable JSON ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise RunFolderError(f"{path}: not a JSON object (found {type(data).__name__})")
    for key in ("command", "status"):
        if not isinstance(data.get(key), str):
            raise RunFolderError(f"{path}: '{key}' is missing or not a string; not a hexgait "
                                 "run manifest")
    return data


def is_run(path: str | Path) -> bool:
    try:
        read_manifest(path)
    except RunFolderError:
        return False
    return True
