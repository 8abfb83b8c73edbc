"""The grader's child process: load one submission, call its functions on the inputs it is sent, send back outputs.

This file runs on its own, as a script (``python -I sandbox_child.py boot CONFIG``), inside
the sandbox that :mod:`hrl_teach.homework.sandbox` builds; it imports nothing from
``hrl_teach`` (the library is made unreachable here, see :class:`LibraryBlocker`). The
parent imports the wire format (:func:`encode`, :func:`decode`, :func:`read_frame`,
:func:`write_frame`) from it, so both sides speak the same one.

The channel is narrow on purpose: requests are JSON frames with the inputs of one call; the
answers are JSON frames with what the function returned and its arguments afterwards, as
plain numbers and arrays (``numpy.frombuffer`` of allow-listed dtypes), never pickles. The
child decides nothing: the parent compares every output with its own reference and writes
every verdict.

Phases: ``boot`` (namespaces, mounts, limits; then it replaces itself by ``serve``) and
``serve`` (the request loop). See the module docstring of :mod:`hrl_teach.homework.sandbox`.
"""

from __future__ import annotations

import base64
import collections
import contextlib
import ctypes
import importlib.abc
import importlib.machinery
import importlib.util
import io
import json
import os
import resource
import signal
import struct
import sys
import time
import traceback
from typing import Any

#: Largest frame either side accepts (bytes).
MAX_FRAME = 64 << 20
_DTYPE_KINDS = "biufc"
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
_TORCH_DTYPES = ("float16", "bfloat16", "float32", "float64", "int8", "int16", "int32", "int64", "uint8", "bool")
_LIBRARY = "hrl_teach"


# =========================================================================== framing
def write_frame(fd: int, message: Any) -> None:
    """Send one JSON message: 4-byte big-endian length, then UTF-8 JSON."""
    data = json.dumps(message, allow_nan=True).encode("utf-8")
    if len(data) > MAX_FRAME:
        raise ValueError(f"message of {len(data)} bytes is over the {MAX_FRAME}-byte limit")
    view = memoryview(struct.pack(">I", len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exact(fd: int, n: int) -> bytes:
    chunks, left = [], n
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            raise EOFError("the other side closed the channel")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def read_frame(fd: int) -> Any:
    """Receive one message sent by :func:`write_frame` (raises EOFError when the other side is gone)."""
    (size,) = struct.unpack(">I", _read_exact(fd, 4))
    if size > MAX_FRAME:
        raise ValueError(f"frame of {size} bytes is over the {MAX_FRAME}-byte limit")
    return json.loads(_read_exact(fd, size).decode("utf-8"))


# =========================================================================== values on the wire
class Opaque:
    """Stands for a value the wire does not carry (an object of some class): only its type's name crosses."""

    def __init__(self, type_name: str) -> None:
        self.type_name = type_name

    def __repr__(self) -> str:
        return f"<{self.type_name} object>"


_NAMEDTUPLES: dict[tuple[str, tuple[str, ...]], type] = {}


def _identifier(text: Any, default: str) -> str:
    text = str(text)
    return text if text.isidentifier() and not text.startswith("__") else default


def _array(x: Any) -> dict[str, Any]:
    import numpy as np

    x = np.asarray(x)
    x = x if x.flags.c_contiguous else x.copy(order="C")  # (np.ascontiguousarray would make a 0-d array 1-d)
    return {"$": "nd", "dtype": x.dtype.str, "shape": list(x.shape), "data": base64.b64encode(x.tobytes()).decode()}


def encode(x: Any, _depth: int = 0) -> Any:
    """A JSON-able form of ``x``: numbers, strings, arrays, tensors, generators, tuples, lists, dicts, named tuples."""
    if _depth > 20:
        return {"$": "opaque", "type": "deeply nested value"}
    if x is None or isinstance(x, (bool, int, float, str)):
        if isinstance(x, int) and not isinstance(x, bool) and abs(x) > 1 << 1000:
            return {"$": "opaque", "type": "int with more than 300 digits"}
        return x
    module = type(x).__module__ or ""
    if module.startswith("numpy"):
        import numpy as np

        if isinstance(x, np.ndarray) and x.dtype.kind in _DTYPE_KINDS and not x.dtype.fields:
            return _array(x)
        if isinstance(x, np.generic) and x.dtype.kind in _DTYPE_KINDS:
            return {**_array(np.asarray(x)), "$": "npscalar"}
        if isinstance(x, np.random.Generator) and type(x.bit_generator).__name__ in _BIT_GENERATORS:
            state = x.bit_generator.state
            return {"$": "rng", "name": type(x.bit_generator).__name__, "state": encode(state, _depth + 1)}
    if module.startswith("torch") and type(x).__name__ in ("Tensor", "Parameter"):
        dtype = str(x.dtype).removeprefix("torch.")
        if dtype in _TORCH_DTYPES:
            values = x.detach().cpu()
            values = values.float() if dtype == "bfloat16" else values
            return {"$": "tensor", "dtype": dtype, "grad": bool(x.requires_grad), "array": _array(values.numpy())}
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        fields = [str(f) for f in x._fields]
        values = [encode(v, _depth + 1) for v in x]
        return {"$": "namedtuple", "name": type(x).__name__, "fields": fields, "values": values}
    if isinstance(x, tuple):
        return {"$": "tuple", "v": [encode(v, _depth + 1) for v in x]}
    if isinstance(x, list):
        return [encode(v, _depth + 1) for v in x]
    if isinstance(x, dict):
        return {"$": "dict", "items": [[encode(k, _depth + 1), encode(v, _depth + 1)] for k, v in x.items()]}
    if isinstance(x, Opaque):
        return {"$": "opaque", "type": x.type_name}
    return {"$": "opaque", "type": type(x).__name__}


def _decode_array(d: dict[str, Any]) -> Any:
    import numpy as np

    dtype = np.dtype(str(d["dtype"]))
    if dtype.kind not in _DTYPE_KINDS or dtype.fields or dtype.hasobject:
        raise ValueError(f"dtype {dtype} is not allowed on the wire")
    shape = tuple(int(n) for n in d["shape"])
    data = base64.b64decode(str(d["data"]), validate=True)
    count = 1
    for n in shape:
        if n < 0:
            raise ValueError("negative dimension")
        count *= n
    if count * dtype.itemsize != len(data):
        raise ValueError("array data does not match its shape")
    return np.frombuffer(data, dtype=dtype).reshape(shape).copy()


def decode(x: Any, _depth: int = 0) -> Any:
    """The value :func:`encode` encoded (unknown objects as :class:`Opaque`); raises ValueError on bad input."""
    if _depth > 22:
        raise ValueError("too deeply nested")
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, list):
        return [decode(v, _depth + 1) for v in x]
    if not isinstance(x, dict):
        raise ValueError(f"unexpected {type(x).__name__} on the wire")
    kind = x.get("$")
    if kind == "nd":
        return _decode_array(x)
    if kind == "npscalar":
        return _decode_array(x)[()]
    if kind == "tuple":
        return tuple(decode(v, _depth + 1) for v in x["v"])
    if kind == "dict":
        return {decode(k, _depth + 1): decode(v, _depth + 1) for k, v in x["items"]}
    if kind == "namedtuple":
        fields = tuple(_identifier(f, f"field_{i}") for i, f in enumerate(x["fields"]))
        if len(set(fields)) != len(fields):
            raise ValueError("repeated field names")
        key = (_identifier(x["name"], "NamedTuple"), fields)
        if key not in _NAMEDTUPLES:
            _NAMEDTUPLES[key] = collections.namedtuple(key[0], fields)
        return _NAMEDTUPLES[key](*[decode(v, _depth + 1) for v in x["values"]])
    if kind == "rng":
        import numpy as np

        name = str(x["name"])
        if name not in _BIT_GENERATORS:
            raise ValueError(f"bit generator {name!r} is not allowed")
        gen = np.random.Generator(getattr(np.random, name)())
        gen.bit_generator.state = decode(x["state"], _depth + 1)
        return gen
    if kind == "tensor":
        import torch

        dtype = str(x["dtype"])
        if dtype not in _TORCH_DTYPES:
            raise ValueError(f"tensor dtype {dtype!r} is not allowed")
        tensor = torch.from_numpy(_decode_array(x["array"])).to(getattr(torch, dtype))
        return tensor.requires_grad_(True) if x.get("grad") and tensor.is_floating_point() else tensor
    if kind == "opaque":
        return Opaque(str(x.get("type", "object"))[:80])
    raise ValueError(f"unknown value kind {kind!r} on the wire")


# =========================================================================== the library, unreachable
class LibraryNotAvailable(ImportError):
    """Raised when a submission uses ``hrl_teach`` while it is graded."""


class _Unavailable:
    """What ``hrl_teach`` and every name in it are while grading: usable in imports, failing when used."""

    def __init__(self, path: str) -> None:
        object.__setattr__(self, "__hrl_teach_stub__", path)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Unavailable(f"{object.__getattribute__(self, '__hrl_teach_stub__')}.{name}")

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        path = object.__getattribute__(self, "__hrl_teach_stub__")
        raise LibraryNotAvailable(
            f"{path} is the library's code, which is not available while your work is graded: "
            "write the exercise yourself"
        )

    def __repr__(self) -> str:
        return f"<{object.__getattribute__(self, '__hrl_teach_stub__')} (not available while grading)>"


class _StubModule(type(sys)):  # type: ignore[misc]
    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Unavailable(f"{self.__name__}.{name}")


class LibraryBlocker(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Resolves every ``hrl_teach…`` import to a stub whose names raise :class:`LibraryNotAvailable` when called."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if fullname == _LIBRARY or fullname.startswith(_LIBRARY + "."):
            return importlib.machinery.ModuleSpec(fullname, self, is_package=True)
        return None

    def create_module(self, spec: Any) -> Any:
        module = _StubModule(spec.name)
        module.__path__ = []
        module.__hrl_teach_stub__ = spec.name
        return module

    def exec_module(self, module: Any) -> None:
        return None


def make_library_unreachable() -> None:
    """Forget every way this interpreter knows to import ``hrl_teach``, then install :class:`LibraryBlocker`."""
    for name in [m for m in sys.modules if m == _LIBRARY or m.startswith(_LIBRARY + ".")]:
        del sys.modules[name]
    kept = []
    for finder in sys.meta_path:
        try:
            found = finder.find_spec(_LIBRARY, None) if hasattr(finder, "find_spec") else None
        except Exception:
            found = None
        origin = getattr(found, "origin", None) or ""
        if found is not None and not isinstance(finder, importlib.machinery.PathFinder) and origin != "built-in":
            continue  # an editable install's finder
        kept.append(finder)
    sys.meta_path[:] = [LibraryBlocker(), *kept]
    sys.path[:] = [p for p in sys.path if not os.path.isdir(os.path.join(p or ".", _LIBRARY))]
    sys.path_importer_cache.clear()


def is_library(obj: Any) -> bool:
    """Is ``obj`` (or, for a function, a global its code uses) a stand-in for something of ``hrl_teach``?"""
    try:
        if "__hrl_teach_stub__" in getattr(obj, "__dict__", {}) or isinstance(obj, _Unavailable):
            return True
    except Exception:
        return False
    code, env = getattr(obj, "__code__", None), getattr(obj, "__globals__", None)
    if code is None or not isinstance(env, dict):
        return False
    seen, todo = set(), [code]
    while todo:
        c = todo.pop()
        if id(c) in seen:
            continue
        seen.add(id(c))
        if any(s for s in c.co_consts if isinstance(s, str) and _LIBRARY in s):
            return True
        for name in c.co_names:
            value = env.get(name)
            if isinstance(value, (_Unavailable, _StubModule)):
                return True
        todo += [k for k in c.co_consts if hasattr(k, "co_names")]
    return False


# =========================================================================== serving calls
class _Timeout(BaseException):
    pass


@contextlib.contextmanager
def _alarm(seconds: float | None):
    if not seconds or seconds <= 0:
        yield
        return

    def fire(signum: int, frame: Any) -> None:
        raise _Timeout(f"did not finish within {seconds:g} s")

    signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)


def _error(exc: BaseException, files: tuple[str, ...]) -> dict[str, Any]:
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename.startswith(files)]
    trace = "".join(traceback.format_list(frames[-4:]) + traceback.format_exception_only(type(exc), exc)).rstrip()
    name = "CheckTimeout" if isinstance(exc, _Timeout) else type(exc).__name__
    if isinstance(exc, SystemExit):
        message = f"called sys.exit({exc.code!r})"
    else:
        message = str(exc)
    return {"type": name[:80], "message": message[:2000], "trace": trace[-4000:]}


class _Server:
    def __init__(self, rfd: int, wfd: int) -> None:
        self.rfd, self.wfd = rfd, wfd
        self.functions: dict[str, Any] = {}
        self.files: tuple[str, ...] = ()

    def load(self, request: dict[str, Any]) -> dict[str, Any]:
        path, folder = str(request["file"]), str(request["folder"])
        self.files = (folder,)
        sys.path.insert(0, folder)
        buffer = io.StringIO()
        try:
            with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer), _alarm(request.get("limit")):
                spec = importlib.util.spec_from_file_location("submission", path)
                module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
                sys.modules["submission"] = module
                spec.loader.exec_module(module)  # type: ignore[union-attr]
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # whatever the student's module does
            return {"ok": False, "error": _error(exc, self.files), "output": buffer.getvalue()[-2000:]}
        found = {}
        for name in request["names"]:
            fn = getattr(module, name, None)
            if fn is None or not callable(fn):
                continue
            self.functions[name] = fn
            found[name] = {"params": _parameters(fn), "library": is_library(fn), "type": type(fn).__name__}
        return {"ok": True, "functions": found, "output": buffer.getvalue()[-2000:]}

    def call(self, request: dict[str, Any]) -> dict[str, Any]:
        fn = self.functions[str(request["name"])]
        args = [decode(a) for a in request["args"]]
        wanted = [int(i) for i in request.get("grad") or ()]
        repeat = request.get("repeat")
        values: list[Any] = []
        start = time.perf_counter()
        try:
            with _alarm(request.get("limit")):
                if repeat is not None:  # many calls on the same arguments (a sampling policy)
                    for _ in range(max(0, min(int(repeat), 100_000))):
                        values.append(fn(*args))
                    value = values
                else:
                    value = fn(*args)
                grads, graph = _gradients(value, [args[i] for i in wanted]) if wanted else (None, True)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # a student's code may raise anything, SystemExit included
            seconds = time.perf_counter() - start
            reply = {"ok": False, "error": _error(exc, self.files), "args": _encode_args(args), "seconds": seconds}
            if repeat is not None:
                reply["values"] = [encode(v) for v in values]
            return reply
        seconds = time.perf_counter() - start
        if wanted and graph:
            value = value.detach()
        reply = {"ok": True, "value": encode(value), "args": _encode_args(args), "seconds": seconds}
        if wanted:
            reply["grads"] = [encode(g) for g in grads]
            reply["graph"] = graph
        return reply

    def serve(self) -> None:
        write_frame(self.wfd, {"ready": True})
        while True:
            try:
                request = read_frame(self.rfd)
            except EOFError:
                return
            op = request.get("op")
            if op == "load":
                reply = self.load(request)
            elif op == "call":
                reply = self.call(request)
            else:
                reply = {"ok": False, "error": {"type": "ProtocolError", "message": f"unknown op {op!r}", "trace": ""}}
            reply["id"] = request.get("id")
            try:
                write_frame(self.wfd, reply)
            except ValueError as exc:  # too big
                too_big = {"type": "ValueError", "message": f"your function's output is too large ({exc})", "trace": ""}
                write_frame(self.wfd, {"ok": False, "error": too_big, "args": [], "seconds": 0.0, "id": reply["id"]})


def _encode_args(args: list[Any]) -> list[Any]:
    return [encode(a.detach() if hasattr(a, "detach") and getattr(a, "requires_grad", False) else a) for a in args]


def _parameters(fn: Any) -> list[list[Any]] | None:
    import inspect

    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return None
    return [[p.name, int(p.kind), p.default is not inspect.Parameter.empty] for p in sig.parameters.values()]


def _gradients(value: Any, inputs: list[Any]) -> tuple[list[Any], bool]:
    """∂(Σ value)/∂x for each tensor input (zeros where none reaches it); ``graph`` False when value has no graph."""
    import torch

    graph = isinstance(value, torch.Tensor) and value.requires_grad
    grads: list[Any] = [None] * len(inputs)
    if graph:
        wanted = [i for i, x in enumerate(inputs) if isinstance(x, torch.Tensor) and x.requires_grad]
        found = torch.autograd.grad(value.sum(), [inputs[i] for i in wanted], allow_unused=True)
        for i, g in zip(wanted, found, strict=True):
            grads[i] = g
    out = []
    for x, g in zip(inputs, grads, strict=True):
        g = torch.zeros_like(x) if g is None else g.detach()
        out.append(g.cpu().double().numpy())
    return out, graph


# =========================================================================== boot: namespaces, mounts, limits
_CLONE_NEWNS, _CLONE_NEWUSER, _CLONE_NEWPID, _CLONE_NEWNET, _CLONE_NEWIPC, _CLONE_NEWUTS = (
    0x00020000,
    0x10000000,
    0x20000000,
    0x40000000,
    0x08000000,
    0x04000000,
)
_MS_RDONLY, _MS_NOSUID, _MS_NODEV, _MS_REMOUNT, _MS_BIND, _MS_REC, _MS_PRIVATE = 1, 2, 4, 32, 4096, 16384, 1 << 18
_MNT_DETACH = 2
_SYS_PIVOT_ROOT = {"x86_64": 155, "aarch64": 41}


class _Libc:
    def __init__(self) -> None:
        self.lib = ctypes.CDLL(None, use_errno=True)

    def _check(self, result: int, what: str) -> None:
        if result != 0:
            err = ctypes.get_errno()
            raise OSError(err, f"{what}: {os.strerror(err)}")

    def unshare(self, flags: int) -> None:
        self._check(self.lib.unshare(ctypes.c_int(flags)), "unshare")

    def mount(self, source: str | None, target: str, fstype: str | None, flags: int, data: str | None = None) -> None:
        enc = [None if s is None else s.encode() for s in (source, target, fstype, data)]
        self._check(self.lib.mount(enc[0], enc[1], enc[2], ctypes.c_ulong(flags), enc[3]), f"mount {target}")

    def umount(self, target: str) -> None:
        self._check(self.lib.umount2(target.encode(), ctypes.c_int(_MNT_DETACH)), f"umount {target}")

    def pivot_root(self, new: str, old: str) -> None:
        number = _SYS_PIVOT_ROOT.get(os.uname().machine)
        if number is None:
            raise OSError(0, "pivot_root: unknown system call number on this machine")
        self._check(self.lib.syscall(ctypes.c_long(number), new.encode(), old.encode()), "pivot_root")

    def die_with_parent(self) -> None:
        self.lib.prctl(ctypes.c_int(1), ctypes.c_ulong(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG


def _bind(libc: _Libc, root: str, path: str, *, writable: bool = False) -> None:
    target = root + path
    if os.path.isdir(path):
        os.makedirs(target, exist_ok=True)
    else:
        os.makedirs(os.path.dirname(target), exist_ok=True)
        with open(target, "a"):
            pass
    libc.mount(path, target, None, _MS_BIND | _MS_REC)
    if not writable:
        _read_only(libc, target)


def _read_only(libc: _Libc, target: str) -> None:
    """Remount a bind mount read-only, keeping the flags a user namespace may not drop (atime, noexec, …)."""
    kept = os.statvfs(target).f_flag & (_MS_NOSUID | _MS_NODEV | 8 | 1024 | 2048 | 4096)
    libc.mount(None, target, None, _MS_REMOUNT | _MS_BIND | _MS_RDONLY | _MS_NOSUID | _MS_NODEV | kept)


def _build_root(libc: _Libc, config: dict[str, Any]) -> None:
    """A new root file system: the interpreter and its libraries read-only, a small tmpfs to work in, nothing else."""
    root = config["root"]
    libc.mount(None, "/", None, _MS_REC | _MS_PRIVATE)
    libc.mount("tmpfs", root, "tmpfs", _MS_NOSUID | _MS_NODEV, "size=16m,mode=755")
    for path in config["read_only"]:
        if os.path.exists(path):
            _bind(libc, root, path)
    for path in config.get("hidden", ()):
        if os.path.isdir(root + path):
            libc.mount("tmpfs", root + path, "tmpfs", _MS_RDONLY | _MS_NOSUID | _MS_NODEV, "size=4k,mode=555")
    for dev in ("/dev/null", "/dev/zero", "/dev/urandom", "/dev/random"):
        _bind(libc, root, dev, writable=True)
    work = root + config["inside"]
    os.makedirs(work)
    libc.mount("tmpfs", work, "tmpfs", _MS_NOSUID | _MS_NODEV, f"size={int(config['disk_mb'])}m,mode=777")
    os.makedirs(work + "/tmp")
    os.makedirs(work + "/submission")
    for name, data in config["files"].items():
        target = os.path.join(work, "submission", name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        with open(target, "wb") as f:
            f.write(base64.b64decode(data))
    os.chmod(work + "/tmp", 0o777)
    libc.mount(work + "/submission", work + "/submission", None, _MS_BIND)
    _read_only(libc, work + "/submission")
    with open(root + "/child.py", "wb") as f, open(__file__, "rb") as src:
        f.write(src.read())
    os.makedirs(root + "/proc")
    with contextlib.suppress(OSError):
        libc.mount("proc", root + "/proc", "proc", _MS_NOSUID | _MS_NODEV)
    os.makedirs(root + "/.old")
    libc.pivot_root(root, root + "/.old")
    os.chdir("/")
    libc.umount("/.old")
    os.rmdir("/.old")
    libc.mount(None, "/", None, _MS_REMOUNT | _MS_RDONLY | _MS_NOSUID | _MS_NODEV)


def _set_limits(config: dict[str, Any]) -> None:
    mb = 1 << 20
    limits = {
        resource.RLIMIT_AS: int(config["memory_mb"]) * mb,
        resource.RLIMIT_CPU: int(config["cpu_seconds"]),
        resource.RLIMIT_FSIZE: int(config["disk_mb"]) * mb,
        resource.RLIMIT_NOFILE: 256,
        resource.RLIMIT_CORE: 0,
        resource.RLIMIT_NPROC: int(config["processes"]),
    }
    for which, value in limits.items():
        _, hard = resource.getrlimit(which)
        value = value if hard == resource.RLIM_INFINITY else min(value, hard)
        resource.setrlimit(which, (value, value))


def _write_map(path: str, text: str) -> None:
    with open(path, "w") as f:
        f.write(text)


def _boot(config_path: str) -> None:
    """Enter the sandbox and become ``serve``; on failure, say why on the channel and exit 3."""
    with open(config_path) as f:
        config = json.load(f)
    wfd, rfd = int(config["wfd"]), int(config["rfd"])
    libc = _Libc()
    namespaces = config["isolation"] == "namespaces"
    try:
        os.setsid()
        if namespaces:
            uid, gid = os.getuid(), os.getgid()
            flags = _CLONE_NEWNS | _CLONE_NEWPID | _CLONE_NEWNET | _CLONE_NEWIPC | _CLONE_NEWUTS
            if uid != 0:
                libc.unshare(_CLONE_NEWUSER | flags)
                _write_map("/proc/self/setgroups", "deny")
                _write_map("/proc/self/uid_map", f"{uid} {uid} 1")
                _write_map("/proc/self/gid_map", f"{gid} {gid} 1")
            else:
                libc.unshare(flags)
            pid = os.fork()  # the child is process 1 of the new PID namespace
            if pid:
                _, status = os.waitpid(pid, 0)
                os._exit(os.waitstatus_to_exitcode(status) & 0xFF)
            libc.die_with_parent()
            _build_root(libc, config)
            child, work = "/child.py", config["inside"]
            os.chdir(work)
        else:
            os.chdir(config["work"])
            child, work = config["child"], config["work"]
        if os.getuid() == 0 and config["drop_root"]:  # root becomes nobody: no capability is left
            os.setgroups([])
            os.setgid(int(config["nobody"]))
            os.setuid(int(config["nobody"]))
        _set_limits(config)
    except Exception as exc:
        with contextlib.suppress(Exception):
            write_frame(wfd, {"boot_error": f"{type(exc).__name__}: {exc}"})
        os._exit(3)
    env = {
        "PATH": "/usr/bin:/bin",
        "HOME": work,
        "TMPDIR": work + "/tmp",
        "LANG": "C.UTF-8",
        "PYTHONHASHSEED": "0",
        "PYTHONDONTWRITEBYTECODE": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "NUMBA_NUM_THREADS": "1",
        "NUMBA_CACHE_DIR": work + "/tmp/numba",
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": work + "/tmp/mpl",
    }
    os.execve(config["python"], [config["python"], "-I", "-B", child, "serve", str(rfd), str(wfd)], env)


def main(argv: list[str]) -> None:
    if len(argv) == 2 and argv[0] == "boot":
        _boot(argv[1])
    elif len(argv) == 3 and argv[0] == "serve":
        rfd, wfd = int(argv[1]), int(argv[2])
        make_library_unreachable()
        _Server(rfd, wfd).serve()
    else:
        print("usage: sandbox_child.py boot CONFIG | serve RFD WFD", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main(sys.argv[1:])
