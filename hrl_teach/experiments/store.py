"""A result store that survives kills and neighbours: claims, atomic writes, appended CSVs, a machine record.

Every run folder is written by one process at a time and never holds half a file:

- :func:`claim` takes an exclusive lock on ``<folder>/claim.lock`` (``fcntl.flock``, held for as
  long as the run trains). A second process on the same folder is refused at once with
  :class:`FolderClaimed`, a one-line message naming the holder (pid, host, since when). The lock
  belongs to the open file, so the kernel drops it when its process dies, however it dies: a
  claim left by a killed run is stale by construction and the next run takes it over.
- :func:`atomic_write` writes to a temporary name unique to this host, process and call
  (:func:`temporary_name`) and renames it over the target with ``os.replace``: readers see the old
  file or the new one, never a mixture, and two writers never share a temporary file.
- :func:`append_csv` adds rows as training goes, so a killed run still has its learning curves;
  the finished run rewrites the whole file atomically.
- :func:`check_writable` fails in a second, before training, when a folder cannot be written.
- :func:`record_environment` keeps ``environment.json``: the CPU model and the library versions of
  every machine that trained in the folder (results are bit-for-bit reproducible only on the
  same CPU type and libraries).

Nothing here reads anything but JSON and CSV, so a results folder never runs code.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import platform
import secrets
import socket
import time
from collections.abc import Callable, Iterator
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

from hrl_teach.errors import UserError
from hrl_teach.subnormals import keeps_subnormals

__all__ = [
    "CLAIM_FILE",
    "ENVIRONMENT_FILE",
    "FolderClaimed",
    "append_csv",
    "atomic_write",
    "atomic_write_text",
    "check_writable",
    "claim",
    "create_exclusive",
    "machine_record",
    "read_json",
    "record_environment",
    "remove_temporaries",
    "temporary_name",
    "write_csv",
]

CLAIM_FILE = "claim.lock"
ENVIRONMENT_FILE = "environment.json"
_LIBRARIES = ("numpy", "numba", "torch", "pandas", "scipy", "hrl_teach")


class FolderClaimed(UserError):
    """Another live process is training in this folder."""


def _holder_text(lock_file: Path) -> str:
    try:
        holder = json.loads(lock_file.read_text(encoding="utf-8"))
        return f"pid {holder['pid']} on {holder['host']} (since {holder['since']})"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


@contextlib.contextmanager
def claim(folder: str | Path) -> Iterator[Path]:
    """Hold ``folder`` exclusively for the duration of the ``with`` block; refuse if another process holds it.

    Raises:
        FolderClaimed: a live process (this one included, through another ``claim``) holds the folder.
    """
    folder = Path(folder)
    lock_file = folder / CLAIM_FILE
    fd = os.open(lock_file, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
            raise FolderClaimed(
                f"{folder} is being trained by {_holder_text(lock_file)}: wait for that run to finish "
                "(or stop it), then run again"
            ) from None
        holder = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "since": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(holder).encode(), 0)
        yield folder
    finally:
        os.close(fd)  # releases the lock; the file stays (removing it would race with the next claimant)


def temporary_name(path: str | Path) -> Path:
    """A hidden sibling of ``path`` that no other host, process or call uses: ``.<name>.<host>.<pid>.<hex>.partial``."""
    path = Path(path)
    host = socket.gethostname().replace(os.sep, "_")
    return path.with_name(f".{path.name}.{host}.{os.getpid()}.{secrets.token_hex(4)}.partial")


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporaries that killed writers left in ``folder`` (call it holding the folder's :func:`claim`)."""
    removed = []
    for partial in Path(folder).glob(".*.partial"):
        with contextlib.suppress(FileNotFoundError):
            partial.unlink()
            removed.append(partial)
    return removed


def atomic_write(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Call ``write(temporary)`` then rename the temporary over ``path`` (``os.replace``): all of it or nothing."""
    path = Path(path)
    partial = temporary_name(path)
    try:
        write(partial)
        with open(partial, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(partial, path)
    finally:
        if partial.exists():
            partial.unlink()
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """``path`` holds ``text`` (UTF-8), written atomically."""
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_csv(path: str | Path, frame: pd.DataFrame) -> Path:
    """``frame`` as CSV (no index), written atomically."""
    return atomic_write(path, lambda p: frame.to_csv(p, index=False))


def append_csv(path: str | Path, frame: pd.DataFrame) -> None:
    """Append ``frame``'s rows to the CSV at ``path`` (with a header when the file is new or empty)."""
    if frame.empty:
        return
    path = Path(path)
    new = not path.exists() or path.stat().st_size == 0
    frame.to_csv(path, mode="w" if new else "a", header=new, index=False)


def create_exclusive(path: str | Path, text: str) -> bool:
    """Create ``path`` holding ``text`` unless it exists (``O_CREAT | O_EXCL``); True if this call created it."""
    path = Path(path)
    partial = temporary_name(path)
    partial.write_text(text, encoding="utf-8")
    try:
        os.link(partial, path)  # atomic, fails if path exists, and never exposes a half-written file
        return True
    except FileExistsError:
        return False
    finally:
        partial.unlink()


def read_json(path: str | Path) -> Any:
    """The JSON at ``path``; a file that is not JSON is a :class:`UserError` naming it."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise UserError(f"{path} is not valid JSON ({exc}): delete it to start that run over") from None


def check_writable(folder: str | Path) -> Path:
    """Create ``folder`` if needed and prove a file can be written in it; else a one-line :class:`UserError`."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = temporary_name(folder / "write-check")
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise UserError(
            f"cannot write in {folder} ({reason}): choose a writable results folder (--out) or fix its permissions"
        ) from None
    return folder


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith(("model name", "hardware", "cpu model")):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def machine_record() -> dict[str, Any]:
    """The CPU model, core count, operating system, Python and library versions of this process's machine."""
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        **{name: _version(name) for name in _LIBRARIES},
        "float32_subnormals": "kept" if keeps_subnormals() else "flushed",  # hrl_teach.subnormals
    }


def record_environment(folder: str | Path, *, step: int = 0) -> dict[str, Any]:
    """Add this machine to ``<folder>/environment.json`` unless the last machine recorded there is the same one.

    The file holds ``{"runs": [record, ...]}``, each record :func:`machine_record` plus ``from_step``
    (the lockstep step at which that machine started or resumed the run).
    """
    path = Path(folder) / ENVIRONMENT_FILE
    runs: list[dict[str, Any]] = []
    if path.exists():
        with contextlib.suppress(OSError, UserError):
            saved = read_json(path)
            if isinstance(saved, dict) and isinstance(saved.get("runs"), list):
                runs = [r for r in saved["runs"] if isinstance(r, dict)]
    record = machine_record()
    last = {k: v for k, v in runs[-1].items() if k != "from_step"} if runs else None
    if last != record:
        runs.append({**record, "from_step": int(step)})
        atomic_write_text(path, json.dumps({"runs": runs}, indent=1))
    return {"runs": runs}
