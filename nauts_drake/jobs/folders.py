"""Output folders: each knows which job wrote it, and one job at a time writes it.

**Kind.** The settings file a job writes first marks its folder (`KIND_MARKERS`): a campaign's
`campaign.json`, a benchmark run's `bench.json`, a collection's `collection.json`. A job, or a
report, refuses a folder that carries another kind's marker, naming the marker, so that a
`bench report` never rewrites a campaign's tables and a `campaign --out` never adds trials to
a benchmark run.

**Lock.** Before its first write a job creates `<out>/.nauts-drake.lock` exclusively (the
owner's pid, host, start time and command, as JSON) and removes it on every exit it lives
through (return, exception, Ctrl-C, SIGTERM). A second job on the same folder is refused at
once, naming the owner. A `kill -9` leaves the lock behind: a later job on the same host finds
its pid dead and takes it over with one line on stderr; a lock from another host cannot be
judged from here and is refused with the file to delete.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from nauts_drake.io import UserInputError

KIND_MARKERS = {"campaign": "campaign.json", "bench": "bench.json",
                "collection": "collection.json"}
"""Folder kind -> the settings file that marks it."""
LOCK_NAME = ".nauts-drake.lock"


class FolderError(UserInputError):
    """An output folder of another kind, or one another job is writing."""


def FolderKinds(folder: str | Path) -> list[str]:
    """The kinds whose marker `folder` holds (normally none or one)."""
    return [kind for kind, marker in KIND_MARKERS.items() if (Path(folder) / marker).is_file()]


def CheckFolderKind(folder: str | Path, kind: str, argument: str = "--out") -> None:
    """Refuses `folder` if it is marked as a folder of another kind than `kind`."""
    for other in FolderKinds(folder):
        if other != kind:
            raise FolderError(f"{argument} {folder}: a {other} folder (it holds "
                              f"{KIND_MARKERS[other]}), not a {kind} folder; give another "
                              f"folder")


@contextlib.contextmanager
def OutputFolder(folder: str | Path, kind: str | None, command: str = "",
                 argument: str = "--out") -> Iterator[Path]:
    """Checks the folder's kind (None: any), creates it, and holds its lock while the body
    runs (see the module docstring). A folder this call created and the body left empty (bad
    input found before the first write) is removed again: nothing is left behind."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise FolderError(f"{argument} {folder}: is a file, not a folder")
    if kind is not None:
        CheckFolderKind(folder, kind, argument)
    created = not folder.exists()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        blocking = next((p for p in folder.parents if p.exists() and not p.is_dir()), None)
        why = f"{blocking} is a file" if blocking is not None else e.strerror
        raise FolderError(f"{argument} {folder}: cannot create the folder ({why})") from e
    lock = folder / LOCK_NAME
    try:
        _TakeLock(lock, command, argument)
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    try:
        yield folder
    finally:
        _ReleaseLock(lock)
        if created:
            with contextlib.suppress(OSError):  # not empty: the job wrote there
                folder.rmdir()


def _TakeLock(lock: Path, command: str, argument: str) -> None:
    owner = {"pid": os.getpid(), "host": socket.gethostname(),
             "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command}
    for _ in range(2):  # the second try after taking over a dead owner's lock
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            held = _ReadLock(lock)
            if not _Stale(held):
                raise FolderError(
                    f"{argument} {lock.parent}: in use by another job (pid {held.get('pid')} on "
                    f"{held.get('host')}, since {held.get('started')}: "
                    f"{held.get('command') or 'command unknown'}); wait for it, or give "
                    f"another folder" + ("" if held.get("host") == owner["host"] else
                                         f" (if it is gone, delete {lock})")) from None
            print(f"nauts-drake: {lock.parent}: taking over the lock of pid {held.get('pid')}, "
                  f"which is no longer running", file=sys.stderr)
            with contextlib.suppress(FileNotFoundError):
                lock.unlink()
            continue
        except OSError as e:
            raise FolderError(f"{argument} {lock.parent}: cannot write there ({e.strerror})"
                              ) from e
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(owner) + "\n")
        return
    raise FolderError(f"{argument} {lock.parent}: another job took the lock at the same time")


def _ReadLock(lock: Path) -> dict:
    try:
        held = json.loads(lock.read_text())
    except (OSError, ValueError):
        return {}  # being written this instant, or torn: treated as held
    return held if isinstance(held, dict) else {}


def _Stale(held: dict) -> bool:
    """Whether the lock's owner is known to be gone: on this host, and its pid not running."""
    pid = held.get("pid")
    if held.get("host") != socket.gethostname() or not isinstance(pid, int):
        return False
    if pid == os.getpid():
        return False  # this process holds it already (a nested job): not stale, refused
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def _ReleaseLock(lock: Path) -> None:
    if _ReadLock(lock).get("pid") == os.getpid():
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()
