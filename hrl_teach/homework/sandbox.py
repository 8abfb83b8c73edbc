"""Run a submission's functions in a sandboxed child process and get back only their outputs.

:class:`Sandbox` starts ``sandbox_child.py`` (see its docstring for the wire format), which
loads the submission and answers calls. :class:`RemoteFunction` is a callable that stands
for one of the submission's functions: calling it sends the inputs over a pipe and returns
the outputs, so the checks of :mod:`hrl_teach.homework.core` run unchanged in the grader's
process and compute every verdict there. The child only ever sends back values.

What the child gets (``isolation="namespaces"``, used whenever Linux allows it):

* new user (when not root), mount, PID, network, IPC and UTS namespaces: it sees no other
  process, has no network, and its file system is a fresh root holding only the Python
  interpreter, its libraries and the system directories, all read-only, a 64 MiB tmpfs
  ``/grading`` as its current directory, and a read-only copy of its own submission. The
  submissions folder, the gradebook, the checkout and the ``hrl_teach`` package are not in
  it; a grader running as root drops to ``nobody`` before the submission's code runs;
* limits (``setrlimit``): address space (memory), CPU seconds, processes, file size, open
  files, no core dumps; every call has a wall-clock deadline, after which the whole PID
  namespace is killed;
* ``hrl_teach`` resolves to a stub whose names raise ``LibraryNotAvailable`` when used.

Where namespaces are not allowed (some containers, kernels that restrict unprivileged user
namespaces), ``isolation="process"`` runs the same child with the same limits in a fresh
temporary directory, but the child then sees the file system with the grader's own rights:
only the limits, the narrow channel and the library stub hold. :func:`isolation_level` says
which one this machine gets.
"""

from __future__ import annotations

import base64
import builtins
import contextlib
import inspect
import json
import os
import pwd
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrl_teach.homework import sandbox_child as wire
from hrl_teach.homework.core import CheckTimeout, Run

__all__ = [
    "Limits",
    "RemoteFunction",
    "Sandbox",
    "SandboxDied",
    "isolation_level",
]

_CHILD = Path(wire.__file__).resolve()
_SYSTEM_DIRS = ("/usr", "/lib", "/lib64", "/lib32", "/libx32", "/bin", "/sbin", "/etc")
_GRACE = 5.0
_LEVEL: dict[str, str] = {}
_LEVEL_LOCK = threading.Lock()


@dataclass(frozen=True)
class Limits:
    """What one sandboxed submission may use."""

    memory_mb: int = 2048
    """Address space (RLIMIT_AS); torch needs about 1 GiB of it just to load."""
    cpu_seconds: int = 600
    """CPU time over the child's whole life (RLIMIT_CPU)."""
    processes: int = 64
    """Processes and threads (RLIMIT_NPROC; counts the user's processes, all of them when not in namespaces)."""
    disk_mb: int = 64
    """Largest file (RLIMIT_FSIZE), and the size of the tmpfs ``/grading`` in namespaces."""
    load_seconds: float = 60.0
    """Wall-clock limit of loading the submission (its module-level code)."""


class SandboxDied(RuntimeError):
    """The child process ended while it was running the submission's code."""


class LibraryNotAvailable(ImportError):
    """The submission used ``hrl_teach`` while being graded (rebuilt from the child's report)."""


_BUILTIN_ERRORS = {
    name: obj
    for name, obj in vars(builtins).items()
    if isinstance(obj, type) and issubclass(obj, BaseException) and not issubclass(obj, (KeyboardInterrupt,))
}


def _exception(report: Mapping[str, Any]) -> BaseException:
    """The child's error as an exception of the same name (a built-in one where it is one)."""
    name = str(report.get("type", "Exception"))
    message = str(report.get("message", ""))
    if name == "CheckTimeout":
        return CheckTimeout(message)
    if name == "LibraryNotAvailable":
        return LibraryNotAvailable(message)
    cls = _BUILTIN_ERRORS.get(name)
    if cls is None or cls is SystemExit:
        cls = type(name if name.isidentifier() else "Exception", (Exception,), {"__module__": "submission"})
    try:
        return cls(message)
    except Exception:
        return Exception(message)


# =========================================================================== which isolation this machine allows
def _nobody() -> int:
    try:
        return pwd.getpwnam("nobody").pw_uid
    except KeyError:
        return 65534


def _read_only_paths() -> list[str]:
    """The interpreter's prefixes, the site directories inside them, and the system directories."""
    prefixes = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix}
    paths = set(_SYSTEM_DIRS)
    for p in prefixes:
        paths.add(os.path.realpath(p))
        paths.add(os.path.abspath(p))
    exe = os.path.realpath(sys.executable)
    paths.add(os.path.dirname(exe))
    found = sorted(p for p in paths if os.path.exists(p))
    return [p for p in found if not any(p != q and p.startswith(q.rstrip("/") + "/") for q in found)]


def _reachable_by_others() -> bool:
    """Can a user other than the grader's run this interpreter (every directory on the way searchable by all)?"""
    for start in {os.path.realpath(sys.executable), os.path.realpath(sys.prefix), os.path.realpath(sys.base_prefix)}:
        path = Path(start)
        for parent in [path, *path.parents]:
            if parent.is_dir() and not os.stat(parent).st_mode & 0o001:
                return False
    return True


def _inside_dir(read_only: Sequence[str]) -> str:
    """The sandbox's working directory: a top-level name that no read-only path lies under."""
    tops = {"/" + p.strip("/").split("/", 1)[0] for p in read_only}
    return next(d for d in (f"/grading{i or ''}" for i in range(100)) if d not in tops)


def _hidden_paths(extra: Sequence[str | os.PathLike[str]]) -> list[str]:
    import hrl_teach

    hidden = [str(Path(hrl_teach.__file__).resolve().parent), *(str(Path(p).resolve()) for p in extra)]
    return sorted(set(hidden))


def isolation_level() -> str:
    """``"namespaces"`` when this machine lets the grader build the full sandbox, else ``"process"`` (probed once)."""
    with _LEVEL_LOCK:
        if "level" not in _LEVEL:
            forced = os.environ.get("HRL_TEACH_SANDBOX", "")
            if forced in ("namespaces", "process"):
                _LEVEL["level"] = forced
            else:
                try:
                    with Sandbox({"probe.py": b""}, "probe.py", isolation="namespaces") as box:
                        box.load([])
                    _LEVEL["level"] = "namespaces"
                except SandboxDied:
                    _LEVEL["level"] = "process"
        return _LEVEL["level"]


# =========================================================================== the sandbox
class Sandbox:
    """One child process running one submission; use as a context manager (``with Sandbox(...) as box``)."""

    def __init__(
        self,
        files: Mapping[str, bytes],
        module: str,
        *,
        limits: Limits | None = None,
        isolation: str | None = None,
        hidden: Sequence[str | os.PathLike[str]] = (),
    ) -> None:
        self.files = dict(files)
        self.module = module
        self.limits = limits or Limits()
        self.isolation = isolation or isolation_level()
        self.hidden = list(hidden)
        self.proc: subprocess.Popen[bytes] | None = None
        self.tmp: str | None = None
        self.output = ""
        self.functions: dict[str, dict[str, Any]] = {}
        self._sequence = 0

    # ------------------------------------------------------------------ life
    def __enter__(self) -> Sandbox:
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def start(self) -> None:
        self.tmp = tempfile.mkdtemp(prefix="hrl_teach_sandbox_")
        os.chmod(self.tmp, 0o711)
        req_r, req_w = os.pipe()
        resp_r, resp_w = os.pipe()
        work = os.path.join(self.tmp, "work")
        config = {
            "isolation": self.isolation,
            "python": sys.executable,
            "rfd": req_r,
            "wfd": resp_w,
            "memory_mb": self.limits.memory_mb,
            "cpu_seconds": self.limits.cpu_seconds,
            "processes": self.limits.processes,
            "disk_mb": self.limits.disk_mb,
            "nobody": _nobody(),
            "drop_root": self.isolation == "namespaces" or _reachable_by_others(),
            "work": work,
            "child": os.path.join(self.tmp, "child.py"),
        }
        if self.isolation == "namespaces":
            os.makedirs(os.path.join(self.tmp, "root"))
            config["root"] = os.path.join(self.tmp, "root")
            config["read_only"] = _read_only_paths()
            config["hidden"] = _hidden_paths(self.hidden)
            config["inside"] = _inside_dir(config["read_only"])
            config["files"] = {name: base64.b64encode(data).decode() for name, data in self.files.items()}
        else:
            self._write_process_files(work)
        config_path = os.path.join(self.tmp, "config.json")
        Path(config_path).write_text(json.dumps(config), encoding="utf-8")
        log = open(os.path.join(self.tmp, "output.txt"), "wb")  # closed below, once the child has it
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-I", "-S", "-B", str(_CHILD), "boot", config_path],
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=log,
                pass_fds=(req_r, resp_w),
                close_fds=True,
                env={"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8"},
            )
        finally:
            log.close()
            os.close(req_r)
            os.close(resp_w)
        self._w, self._r = req_w, resp_r
        first = self._receive(self.limits.load_seconds + 30.0)
        if "boot_error" in first:
            self.close()
            raise SandboxDied(f"the sandbox could not start: {first['boot_error']}")
        if not first.get("ready"):
            self.close()
            raise SandboxDied("the sandbox sent something unexpected when it started")

    def _write_process_files(self, work: str) -> None:
        shutil.copyfile(_CHILD, os.path.join(self.tmp or "", "child.py"))
        folder = os.path.join(work, "submission")
        os.makedirs(os.path.join(work, "tmp"))
        for name, data in self.files.items():
            target = os.path.join(folder, name)
            os.makedirs(os.path.dirname(target), exist_ok=True)
            Path(target).write_bytes(data)
            os.chmod(target, 0o444)
        for dirpath, _, _ in os.walk(folder):
            os.chmod(dirpath, 0o555)
        if os.getuid() == 0 and _reachable_by_others():
            for path in (work, os.path.join(work, "tmp")):
                os.chown(path, _nobody(), -1)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def kill(self) -> None:
        """Stop the child and everything it started (its PID namespace dies with it; else its process group)."""
        if self.proc is None:
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError):
            self.proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=10)

    def close(self) -> None:
        self.kill()
        for fd in (getattr(self, "_w", None), getattr(self, "_r", None)):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._w = self._r = None
        if self.tmp:
            self.output = self._output_tail()
            for dirpath, _, _ in os.walk(self.tmp):
                with contextlib.suppress(OSError):
                    os.chmod(dirpath, 0o700)
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None

    def _output_tail(self, n: int = 2000) -> str:
        try:
            with open(os.path.join(self.tmp or "", "output.txt"), "rb") as f:
                f.seek(0, os.SEEK_END)
                f.seek(max(0, f.tell() - n))
                return f.read().decode("utf-8", "replace")
        except OSError:
            return ""

    # ------------------------------------------------------------------ talking
    def _death(self) -> SandboxDied:
        code = self.proc.wait(timeout=10) if self.proc is not None else None
        why = {
            -signal.SIGKILL: "killed (SIGKILL: out of memory, or stopped by the grader)",
            -signal.SIGXCPU: f"out of CPU time ({self.limits.cpu_seconds} s in all)",
            -signal.SIGXFSZ: f"it wrote a file larger than {self.limits.disk_mb} MiB",
            -signal.SIGSEGV: "it crashed (segmentation fault)",
        }.get(code or 0, f"exit status {code}")
        tail = self._output_tail().strip().splitlines()
        last = f"; last line it printed: {tail[-1][:200]}" if tail else ""
        return SandboxDied(f"the process running the submission ended ({why}){last}")

    def _receive(self, timeout: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        if self._r is None:
            raise SandboxDied("the sandbox is closed")
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                self.kill()
                raise CheckTimeout(f"did not finish within {timeout - _GRACE:g} s")
            ready, _, _ = select.select([self._r], [], [], min(left, 1.0))
            if ready:
                break
        try:
            message = wire.read_frame(self._r)
        except EOFError:
            self.kill()
            raise self._death() from None
        except (ValueError, UnicodeDecodeError, RecursionError) as exc:
            self.kill()
            raise SandboxDied(f"the process running the submission sent something unreadable ({exc})") from None
        if not isinstance(message, dict):
            self.kill()
            raise SandboxDied("the process running the submission sent something unreadable")
        return message

    def request(self, message: dict[str, Any], timeout: float) -> dict[str, Any]:
        """Send one request and wait up to ``timeout`` seconds for the answer; kills the child on any failure."""
        if not self.alive or self._w is None:
            raise SandboxDied("the process running the submission is gone")
        self._sequence += 1
        message = {**message, "id": self._sequence}
        try:
            wire.write_frame(self._w, message)
            reply = self._receive(timeout)
            if reply.get("id") != self._sequence:  # something in the child wrote on the channel itself
                raise SandboxDied("the process running the submission answered out of turn (it wrote on the channel)")
            return reply
        except BrokenPipeError:
            self.kill()
            raise self._death() from None
        except BaseException:
            self.kill()  # a time-out in the grader (or Ctrl-C) leaves the child busy: stop it
            raise

    def load(self, names: Sequence[str]) -> dict[str, Any]:
        """Load the submission; ``{"ok": True, "functions": {name: info}}`` or ``{"ok": False, "error": {...}}``."""
        reply = self.request(
            {
                "op": "load",
                "file": self._path(self.module),
                "folder": self._path(""),
                "names": list(names),
                "limit": self.limits.load_seconds,
            },
            self.limits.load_seconds + _GRACE,
        )
        if reply.get("ok"):
            functions = reply.get("functions")
            self.functions = {str(k): v for k, v in functions.items() if isinstance(v, dict)} if functions else {}
        return reply

    def _path(self, name: str) -> str:
        if self.isolation == "namespaces":
            base = os.path.join(_inside_dir(_read_only_paths()), "submission")
        else:
            base = os.path.join(self.tmp or "", "work", "submission")
        return os.path.join(base, name) if name else base

    def function(self, name: str) -> RemoteFunction:
        return RemoteFunction(self, name, self.functions.get(name, {}).get("params"))


# =========================================================================== a submission's function, called remotely
def _signature(params: Any) -> inspect.Signature | None:
    if not isinstance(params, list):
        return None
    try:
        return inspect.Signature(
            [
                inspect.Parameter(
                    str(name), inspect._ParameterKind(int(kind)), default=0 if has_default else inspect.Parameter.empty
                )
                for name, kind, has_default in params
            ]
        )
    except (TypeError, ValueError):
        return None


def _copy_back(original: Any, after: Any) -> None:
    """Make ``original`` (the grader's copy of an argument) what the child's copy became."""
    if isinstance(original, np.ndarray) and isinstance(after, np.ndarray):
        if original.shape == after.shape and original.flags.writeable:
            np.copyto(original, after, casting="unsafe")
    elif isinstance(original, np.random.Generator) and isinstance(after, np.random.Generator):
        if type(original.bit_generator) is type(after.bit_generator):
            original.bit_generator.state = after.bit_generator.state
    elif hasattr(original, "detach") and hasattr(after, "detach") and original.shape == after.shape:
        import torch

        with torch.no_grad():
            original.copy_(after.to(original.dtype))


class RemoteFunction:
    """Stands for the submission's function ``name``: ``fn(*args)`` runs it in the sandbox.

    Array, tensor and generator arguments are updated in place with what the child's copies
    became, so in-place updates are checked as usual. ``library_calls`` counts the calls that
    used ``hrl_teach`` (the submission is then flagged).
    """

    def __init__(self, sandbox: Sandbox, name: str, params: Any = None) -> None:
        self.sandbox = sandbox
        self.__name__ = self.__qualname__ = name
        self.__module__ = "submission"
        signature = _signature(params)
        if signature is not None:
            self.__signature__ = signature
        self.library_calls = 0
        self.time_limit: float | None = None

    def _timeout(self, limit: float | None) -> float:
        limit = limit if limit else self.time_limit
        return (limit if limit else float(self.sandbox.limits.cpu_seconds)) + _GRACE

    def _request(
        self, args: Sequence[Any], grad: Sequence[int] | None, limit: float | None, repeat: int | None = None
    ) -> dict[str, Any]:
        message = {"op": "call", "name": self.__name__, "args": [wire.encode(a) for a in args], "limit": limit}
        if grad:
            message["grad"] = list(grad)
        if repeat is not None:
            message["repeat"] = int(repeat)
        reply = self.sandbox.request(message, self._timeout(limit))
        try:
            after = [wire.decode(a) for a in reply.get("args") or ()]
        except (ValueError, TypeError, KeyError, RecursionError) as exc:
            raise SandboxDied(f"the submission's process sent arguments that cannot be read ({exc})") from None
        for original, new in zip(args, after, strict=False):
            _copy_back(original, new)
        return reply

    def _raise(self, reply: Mapping[str, Any]) -> None:
        report = reply.get("error") if isinstance(reply.get("error"), dict) else {"type": "Exception"}
        if report.get("type") == "LibraryNotAvailable":
            self.library_calls += 1
        exc = _exception(report)
        exc.student_trace = str(report.get("trace", ""))  # type: ignore[attr-defined]
        raise exc

    def __call__(self, *args: Any) -> Any:
        reply = self._request(args, None, self.time_limit)
        if not reply.get("ok"):
            self._raise(reply)
        try:
            return wire.decode(reply.get("value"))
        except (ValueError, TypeError, KeyError, RecursionError) as exc:
            raise SandboxDied(f"the submission's process sent a value that cannot be read ({exc})") from None

    def call_many(self, args: Sequence[Any], n: int) -> list[Any]:
        """``[fn(*args) for _ in range(n)]`` in one round trip (the same argument objects every time)."""
        reply = self._request(args, None, self.time_limit, repeat=n)
        if not reply.get("ok"):
            self._raise(reply)
        try:
            values = wire.decode(reply.get("value"))
        except (ValueError, TypeError, KeyError, RecursionError) as exc:
            raise SandboxDied(f"the submission's process sent values that cannot be read ({exc})") from None
        if not isinstance(values, list) or len(values) != n:
            raise SandboxDied("the submission's process sent the wrong number of values")
        return values

    def call_with_gradients(self, args: dict[str, Any], names: Sequence[str], limit: float | None) -> Run:
        """Call on ``args`` (the grader's copies); the child computes ∂(Σ value)/∂name for each of ``names``."""
        from hrl_teach.homework.core import student_trace

        keys = list(args)
        start = time.perf_counter()
        try:
            reply = self._request(list(args.values()), [keys.index(n) for n in names], limit)
            if not reply.get("ok"):
                self._raise(reply)
            value = wire.decode(reply.get("value"))
            grads = [wire.decode(g) for g in reply.get("grads") or ()]
        except KeyboardInterrupt:
            raise
        except BaseException as exc:
            trace = getattr(exc, "student_trace", "") or student_trace(exc)
            return Run(args=args, error=exc, trace=trace, seconds=time.perf_counter() - start)
        if len(grads) != len(names) or not all(isinstance(g, np.ndarray) for g in grads):
            died = SandboxDied("the submission's process sent gradients that cannot be read")
            return Run(args=args, error=died, seconds=time.perf_counter() - start)
        run = Run(value=value, args=args, seconds=float(reply.get("seconds") or 0.0), graph=bool(reply.get("graph")))
        run.gradients = {name: g.astype(float) for name, g in zip(names, grads, strict=True)}
        return run
