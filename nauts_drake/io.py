"""Atomic file output: every file the project writes appears whole or not at all.

A writer goes to a temporary file in the destination's folder, is flushed and fsynced, then
renamed over the destination (`os.replace` is atomic on POSIX). If anything fails midway the
temporary file is removed and the destination is left untouched.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _current_umask()


def _TempBeside(path: Path) -> tuple[int, str]:
    """A new hidden temp file in `path`'s folder (created if missing), with the usual mode."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.chmod(tmp_name, 0o666 & ~_UMASK)  # mkstemp makes 0600
    return fd, tmp_name


def RemoveStaleTemps(folder: str | Path) -> int:
    """Deletes the hidden temp files that atomic writes under `folder` left when their process
    was killed (SIGKILL, power loss: no `finally` ran); returns how many. Only for a job's own
    output folder, when it resumes and no other process writes there."""
    removed = 0
    for path in Path(folder).rglob(".*.tmp"):
        if path.is_file() and path.name.count(".") >= 3:  # .<name>.<random>.tmp
            path.unlink(missing_ok=True)
            removed += 1
    return removed


@contextlib.contextmanager
def AtomicWriter(path: str | Path, mode: str = "w") -> Iterator[IO]:
    """Yields a file object; on a clean exit the data lands at `path`, on an error nowhere."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_writer mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp_name = _TempBeside(path)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise


def AtomicWriteText(path: str | Path, text: str) -> None:
    with AtomicWriter(path, "w") as f:
        f.write(text)


def AtomicWriteBytes(path: str | Path, data: bytes) -> None:
    with AtomicWriter(path, "wb") as f:
        f.write(data)


def NpzBytes(arrays: dict) -> bytes:
    """`arrays` as the bytes of a compressed .npz file."""
    import io

    import numpy as np

    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def ModelArchiveProblem(path: str | Path) -> str | None:
    """What makes `path` unreadable as a model file of any kind (not an .npz, truncated, no or
    a corrupt header, an array that fails its CRC), or None. Each file is read once per process
    and content (by size and modification time): a campaign loads its spec once per trial."""
    import os

    try:
        stat = os.stat(path)
    except OSError as e:
        return f"{path}: cannot read the model file ({e.strerror})"
    key = (str(Path(path).resolve()), stat.st_size, stat.st_mtime_ns)
    if key not in _ARCHIVE_PROBLEMS:
        _ARCHIVE_PROBLEMS[key] = _ArchiveProblem(path)
    return _ARCHIVE_PROBLEMS[key]


_ARCHIVE_PROBLEMS: dict[tuple[str, int, int], str | None] = {}


def _LooksLikeZip(path: str | Path) -> bool:
    """Whether the file starts as a zip archive (an .npz) does; numpy takes any other bytes for
    a pickle and says so, which misleads about a text file given as a model."""
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"PK\x03\x04"
    except OSError:
        return True  # let the reader say what is wrong with it


def _ArchiveProblem(path: str | Path) -> str | None:
    import json
    import zipfile

    import numpy as np

    if not _LooksLikeZip(path):
        return f"{path}: not a model file (not an .npz archive: no zip signature)"
    try:
        with np.load(path, allow_pickle=False) as archive:
            if not isinstance(archive, np.lib.npyio.NpzFile):
                return f"{path}: not a model file (not an .npz archive)"
            if "header" not in archive.files:
                return f"{path}: not a model file (no header)"
            json.loads(str(archive["header"]))
            for key in archive.files:
                archive[key]  # reads the whole array: a flipped byte fails the CRC
    except AttributeError:  # a bare .npy array has no context manager
        return f"{path}: not a model file (not an .npz archive)"
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as e:
        return f"{path}: not a model file (truncated or not an .npz archive: {e})"
    return None


def ReadModelNpz(path: str | Path, file_format: str, version: int,
                 required: tuple[str, ...] = (), error: type[ValueError] | None = None
                 ) -> tuple[dict, dict]:
    """Reads a self-describing model file: an .npz (no pickle) holding a JSON `header` that
    names its format and version, and arrays. Checks what every model file needs and raises
    `error` (default `UserInputError`) naming the file and what is wrong: missing, truncated or
    not an .npz, no or a corrupt header, another format, another version, `required` arrays
    missing, unreadable arrays. Returns (header, every array but the header)."""
    import json
    import zipfile

    import numpy as np

    error = error or UserInputError
    name = str(path)
    unreadable = (zipfile.BadZipFile, ValueError, OSError, EOFError)
    if Path(path).is_file() and not _LooksLikeZip(path):
        raise error(f"{name}: not a model file (not an .npz archive: no zip signature)")
    try:
        archive = np.load(path, allow_pickle=False)
    except FileNotFoundError as e:
        raise error(f"{name}: no such model file") from e
    except unreadable as e:
        raise error(f"{name}: not a model file (truncated or not an .npz archive: {e})") from e
    if not isinstance(archive, np.lib.npyio.NpzFile):  # a bare .npy array
        raise error(f"{name}: not a model file (not an .npz archive)")
    with archive:
        if "header" not in archive.files:
            raise error(f"{name}: not a {file_format} file (no header)")
        try:
            header = json.loads(str(archive["header"]))
        except unreadable as e:
            raise error(f"{name}: corrupted model file header ({e})") from e
        if not isinstance(header, dict) or header.get("format") != file_format:
            raise error(f"{name}: not a {file_format} file")
        if header.get("version") != version:
            raise error(f"{name}: model file version {header.get('version')}, this code "
                        f"reads version {version}")
        missing = [key for key in required if key not in archive.files]
        if missing:
            raise error(f"{name}: incomplete model file (arrays missing: {', '.join(missing)})")
        try:
            arrays = {key: archive[key] for key in archive.files if key != "header"}
        except unreadable as e:
            raise error(f"{name}: corrupted model file ({e})") from e
    return header, arrays


_FILE_DIGESTS: dict[tuple[str, int, int], str] = {}


def FileDigest(path: str | Path) -> str:
    """sha256 (first 16 hex digits) of a file's bytes, kept per (path, size, mtime) for this
    process: a bench run names the same five models in every trial's identity."""
    path = Path(path)
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns)
    if key not in _FILE_DIGESTS:
        _FILE_DIGESTS[key] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return _FILE_DIGESTS[key]


class OutputBatch:
    """Files that appear together or not at all (one run's logs, recording and graph).

    `Stage` writes each file's data to a hidden temp file beside its destination (flushed and
    fsynced); leaving the `with` block cleanly renames them all into place, and leaving it by an
    exception (an error, Ctrl-C, SIGTERM) removes every temp file and touches no destination.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[str, Path]] = []

    def Stage(self, path: str | Path, data: bytes) -> None:
        path = Path(path)
        fd, tmp_name = _TempBeside(path)
        self._staged.append((tmp_name, path))
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())

    def __enter__(self) -> OutputBatch:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        try:
            if kind is None:
                for tmp_name, path in self._staged:
                    os.replace(tmp_name, path)
        finally:
            for tmp_name, _ in self._staged:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp_name)
            self._staged.clear()


class UserInputError(ValueError):
    """Bad input from the user (a file, a folder, an argument): the CLI reports its message in
    one line and exits with status 2."""


class OutputPathError(UserInputError):
    """An output path that cannot be written, or would overwrite an input or another output."""


def CheckOutputPath(path: str | Path, suffixes: tuple[str, ...], argument: str) -> Path:
    """Checks, before any work, that `path` can be written as a file; returns it resolved.

    Refuses (with `OutputPathError` naming `argument` and the path): a suffix not in `suffixes`,
    an existing directory, a parent that is a file, and a folder where no file can be created
    (permissions, a read-only file system). Missing parent folders are fine (they are created
    when the file is written) as long as the nearest existing one is writable. Leaves nothing
    behind.
    """
    path = Path(path)
    where = f"{argument} {path}"
    if path.suffix.lower() not in suffixes:
        raise OutputPathError(f"{where}: the file name must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise OutputPathError(f"{where}: is an existing directory; give a file name")
    ancestor = path.parent.absolute()
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputPathError(f"{where}: {ancestor} is a file, not a folder")
    try:  # the only sure test of writability (root, ACLs, read-only mounts)
        fd, probe = tempfile.mkstemp(prefix=".nauts-drake-probe.", dir=ancestor)
    except OSError as e:
        raise OutputPathError(f"{where}: cannot create files in {ancestor}: "
                              f"{e.strerror}") from e
    os.close(fd)
    os.unlink(probe)
    return path.resolve()


def CheckDistinctPaths(outputs: dict[str, Path], inputs: dict[str, Path]) -> None:
    """Refuses outputs that would overwrite an input or each other (keys name the arguments)."""
    seen: dict[Path, str] = {}
    for argument, path in inputs.items():
        seen[Path(path).resolve()] = argument
    for argument, path in outputs.items():
        resolved = Path(path).resolve()
        if resolved in seen:
            raise OutputPathError(f"{argument} {path}: would overwrite {seen[resolved]} "
                                  f"({resolved}); give another file name")
        seen[resolved] = argument
