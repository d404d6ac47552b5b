"""Folders the project owns: a marker, a lock, and files written whole by plain names.

Every folder drake-flight writes (a run's, a sweep's, an export's) is *claimed* first:

- it must be new, empty, or one the project made before (it holds the marker
  ``.drake_flight``); anything else is refused (``ConfigError``, exit 2) and left as it is;
- the marker's first line says what kind of folder it is (``run``, ``sweep``, ``export``,
  ``runs``); each later line is the plain name of a file or folder the project wrote
  there (appended as it is written, so a folder cut short still says what it holds);
- a lock (``.drake_flight.lock``, ``flock``) is held for as long as the folder is being
  written: a second writer is refused naming the process that holds it; the kernel
  releases the lock of a process that died, so a stale lock is simply taken over.

Clearing a previous run's folder removes only entries that are listed in its marker *and*
are the project's: files with a name the project writes (``OWN_NAMES``, ``*.png``,
``*.csv``, its temporary names), folders that carry a marker themselves (cleared the same
way, then removed if nothing else is in them); by plain names (no separators, no
``..``), never following a symbolic link. Every
file is written to a temporary name in the same folder and renamed into place
(``write_file``): a file is either complete or absent.
"""

import contextlib
import fcntl
import json
import os
import re
import stat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from drake_flight.core.errors import ConfigError, OutputError

MARKER = ".drake_flight"
LOCK = ".drake_flight.lock"
#: The plain names the project writes in its folders (besides its figures, ``*.png``).
OWN_NAMES = frozenset(
    {
        "log.npz",
        "summary.json",
        "scenario.yaml",
        "replay.html",
        "row.json",
        "results.csv",
        "index.html",
        "compare.md",
        "compare.csv",
        "runs",
        "csv",
    }
)
_TEMPORARY = re.compile(r"^\.[^/]+\.\d+\.tmp$")
KINDS = ("run", "sweep", "export", "runs", "compare")


def is_plain_name(name: str) -> bool:
    """Whether ``name`` names an entry of a folder and nothing else: no separator, not
    ``.``/``..``, no NUL, not empty."""
    return bool(name) and name not in (".", "..") and "/" not in name and "\0" not in name


def _is_own_name(name: str) -> bool:
    return is_plain_name(name) and (
        name in OWN_NAMES or name.endswith((".png", ".csv")) or bool(_TEMPORARY.match(name))
    )


def read_marker(folder: Path) -> tuple[dict, list[str]] | None:
    """(header, names written) of ``folder``'s marker, or None without one (or with one
    that is not a regular file the project wrote)."""
    path = Path(folder) / MARKER
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    with os.fdopen(fd, "r", encoding="utf-8", errors="replace") as f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            return None
        lines = f.read(1_000_000).splitlines()
    try:
        header = json.loads(lines[0]) if lines else None
    except ValueError:
        header = None
    if not isinstance(header, dict) or header.get("owner") != "drake_flight":
        return None
    return header, [line for line in lines[1:] if is_plain_name(line)]


def listed_names(folder: Path) -> list[str]:
    """The names ``folder``'s marker lists, in the order written (with repeats); [] without
    a marker."""
    marker = read_marker(folder)
    return marker[1] if marker else []


def _write_marker(folder: Path, kind: str) -> None:
    from drake_flight import __version__

    header = json.dumps({"owner": "drake_flight", "kind": kind, "version": __version__})
    write_file(Path(folder) / MARKER, header + "\n", listed=False)


def record(folder: Path, name: str) -> None:
    """Append ``name`` (a plain name) to ``folder``'s marker, if it has one (one short
    append: whole even when several processes write the same folder)."""
    if not is_plain_name(name) or name in (MARKER, LOCK):
        return
    try:
        fd = os.open(Path(folder) / MARKER, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW)
    except OSError:
        return
    try:
        os.write(fd, (name + "\n").encode())
    except OSError as e:
        raise OutputError(Path(folder) / MARKER, e) from e
    finally:
        os.close(fd)


def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None


def check_claimable(folder: Path | str, kind: str, field: str = "--out") -> bool:
    """``ConfigError`` naming ``field`` unless ``folder`` may be claimed as ``kind``
    (new, empty, or the project's own of that kind); True if it is the project's own.
    Writes nothing."""
    folder = Path(folder)
    st = _lstat(folder)
    if st is None:
        parent = folder.parent
        while _lstat(parent) is None and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise ConfigError(
                field, "a folder that can be created (a file is in the way)", str(folder)
            )
        return False
    if stat.S_ISLNK(st.st_mode):
        raise ConfigError(field, "a folder, not a symbolic link to one", str(folder))
    if not stat.S_ISDIR(st.st_mode):
        raise ConfigError(field, "a folder (new, empty, or one drake-flight wrote)", str(folder))
    marker = read_marker(folder)
    if marker is None:
        if any(os.scandir(folder)):
            raise ConfigError(
                field,
                f"a new or empty folder, or one drake-flight wrote (it has {MARKER}); this one "
                "holds other files and is left as it is",
                str(folder),
            )
        return False
    if marker[0].get("kind") != kind:
        raise ConfigError(
            field,
            f"a {kind} folder (this one is drake-flight's {marker[0].get('kind')} folder)",
            str(folder),
        )
    return True


class OwnedFolder:
    """A folder claimed for writing (module docstring): ``claim()`` checks, creates, marks
    and locks it; ``clear()`` removes what the project wrote there before; ``release()``
    drops the lock. A context manager (``with OwnedFolder(path, "run") as folder``)."""

    def __init__(self, path: Path | str, kind: str, field: str = "--out") -> None:
        if kind not in KINDS:
            raise ValueError(f"kind {kind!r} is not one of {KINDS}")
        self.path, self.kind, self.field = Path(path), kind, field
        self._lock_fd: int | None = None

    def claim(self) -> "OwnedFolder":
        owned = check_claimable(self.path, self.kind, self.field)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            if not owned:
                _write_marker(self.path, self.kind)
            self._lock()
        except OutputError as e:
            raise ConfigError(
                self.field, f"a folder that can be written ({e.reason})", str(self.path)
            ) from e
        except OSError as e:
            raise ConfigError(
                self.field,
                f"a folder that can be created and written ({e.strerror})",
                str(self.path),
            ) from e
        return self

    def _lock(self) -> None:
        fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise ConfigError(
                self.field,
                f"a folder no other drake-flight process is writing (process {holder} holds "
                f"its lock {LOCK})",
                str(self.path),
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._lock_fd = fd

    def clear(self) -> None:
        """Remove what the project wrote here before (module docstring); the marker
        then lists nothing."""
        clear_own_entries(self.path)
        _write_marker(self.path, self.kind)

    def release(self) -> None:
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._lock_fd)  # closing releases the flock
            self._lock_fd = None

    def __enter__(self) -> "OwnedFolder":
        return self.claim()

    def __exit__(self, *exc: Any) -> None:
        self.release()


def clear_own_entries(folder: Path) -> None:
    """Remove the entries of ``folder`` its marker lists that have one of the project's
    names: regular files (or links, unlinked, never followed), and listed folders that
    carry a marker (cleared alike, then removed if empty)."""
    marker = read_marker(folder)
    if marker is None:
        return
    listed = set(marker[1])
    for entry in os.scandir(folder):
        name = entry.name
        if _TEMPORARY.match(name):  # a write cut short
            listed.add(name)
        if name not in listed or not is_plain_name(name):
            continue
        path = Path(folder) / name
        if entry.is_dir(follow_symlinks=False):  # the project's if it carries a marker
            inner = read_marker(path)
            if inner is not None:
                clear_own_entries(path)
                if {e.name for e in os.scandir(path)} <= {MARKER, LOCK}:
                    for own in (MARKER, LOCK):
                        with contextlib.suppress(FileNotFoundError):
                            (path / own).unlink()
                    with contextlib.suppress(OSError):
                        path.rmdir()
                else:  # someone else's files are in it: it stays, marked, listing nothing
                    _write_marker(path, inner[0].get("kind", "run"))
        elif _is_own_name(name):
            with contextlib.suppress(FileNotFoundError):
                path.unlink()


def owned_subfolder(parent: Path, name: str, kind: str) -> Path:
    """``parent/name`` (a plain name) created and marked as ``kind`` if it is new, and
    recorded in ``parent``'s marker; ``ConfigError`` if it is not the project's."""
    if not is_plain_name(name):
        raise ValueError(f"{name!r} is not a plain folder name")
    path = Path(parent) / name
    owned = check_claimable(path, kind, str(path))
    record(parent, name)
    try:
        path.mkdir(exist_ok=True)
        if not owned:
            _write_marker(path, kind)
    except OSError as e:
        raise OutputError(path, e) from e
    return path


@contextlib.contextmanager
def _temporary(path: Path) -> Iterator[tuple[IO[bytes], Path]]:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    try:
        with os.fdopen(fd, "wb") as f:
            yield f, tmp
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_file(
    path: Path | str,
    content: str | bytes | Callable[[IO[bytes]], None],
    *,
    listed: bool = True,
) -> Path:
    """Write ``path`` whole: ``content`` (text, bytes, or a function writing into a binary
    file) goes to a temporary name beside it, is flushed to disk and renamed into place
    (a link at ``path`` is replaced, never followed). The name is recorded in the folder's
    marker (``listed``). A failure (a full disk, a read-only folder) leaves no partial
    file and raises ``OutputError`` naming the file."""
    path = Path(path)
    if not is_plain_name(path.name):
        raise ValueError(f"{path} does not end in a plain file name")
    try:
        with _temporary(path) as (f, tmp):
            if callable(content):
                content(f)
            else:
                f.write(content.encode() if isinstance(content, str) else content)
            f.flush()
            os.fsync(f.fileno())
        if listed:
            record(path.parent, path.name)
        os.replace(tmp, path)
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(path, e) from e
    return path
