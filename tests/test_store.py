"""The result store: exclusive claims (stale ones taken over), atomic writes, appended CSVs, the machine record."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pandas as pd
import pytest
import torch

from hrl_teach.errors import UserError
from hrl_teach.experiments import store

_HOLD = textwrap.dedent(
    """
    import sys, time
    from hrl_teach.experiments.store import claim
    with claim(sys.argv[1]):
        print("held", flush=True)
        time.sleep(120)
    """
)


def _holder(folder):
    proc = subprocess.Popen([sys.executable, "-c", _HOLD, str(folder)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_claimed_folder_is_refused_in_one_line_naming_the_holder_and_taken_over_when_it_dies(tmp_path):
    proc = _holder(tmp_path)
    try:
        with pytest.raises(store.FolderClaimed) as refused:
            with store.claim(tmp_path):
                pass
        message = str(refused.value)
        assert f"pid {proc.pid}" in message and "wait for that run to finish" in message and "\n" not in message
        assert isinstance(refused.value, UserError)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    with store.claim(tmp_path):  # the dead holder's claim is stale: the kernel dropped its lock
        holder = json.loads((tmp_path / store.CLAIM_FILE).read_text())
        assert holder["pid"] == os.getpid()


def test_one_process_cannot_claim_a_folder_twice(tmp_path):
    with store.claim(tmp_path):
        with pytest.raises(store.FolderClaimed, match="is being trained by pid"):
            with store.claim(tmp_path):
                pass
    with store.claim(tmp_path):  # released on leaving the block
        pass


def test_atomic_write_keeps_the_old_file_when_the_writer_fails_and_leaves_no_temporaries(tmp_path):
    target = tmp_path / "checkpoint.pt"
    store.atomic_write_text(target, "old")

    def broken(path):
        path.write_text("half", encoding="utf-8")
        raise RuntimeError("killed mid-write")

    with pytest.raises(RuntimeError, match="mid-write"):
        store.atomic_write(target, broken)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint.pt"]
    names = {store.temporary_name(target).name for _ in range(50)}
    assert len(names) == 50 and all(n.startswith(".checkpoint.pt.") and n.endswith(".partial") for n in names)
    assert f".{os.getpid()}." in next(iter(names))
    left = store.temporary_name(target)
    left.write_text("a killed writer's")
    assert store.remove_temporaries(tmp_path) == [left] and sorted(p.name for p in tmp_path.iterdir()) == [target.name]


def test_appended_csv_reads_back_as_the_whole_frame_with_one_header(tmp_path):
    frame = pd.DataFrame({"agent": [0, 1, 0, 1, 0], "length": [9.5, 8.0, 7.25, 6.0, 5.0]})
    path = tmp_path / "episodes.csv"
    store.append_csv(path, frame.iloc[:2])
    store.append_csv(path, frame.iloc[2:2])  # nothing new: nothing written
    store.append_csv(path, frame.iloc[2:])
    pd.testing.assert_frame_equal(pd.read_csv(path), frame)
    whole = tmp_path / "whole.csv"
    store.write_csv(whole, frame)
    assert path.read_bytes() == whole.read_bytes()


def test_create_exclusive_creates_once(tmp_path):
    path = tmp_path / "plan.json"
    assert store.create_exclusive(path, "first")
    assert not store.create_exclusive(path, "second")
    assert path.read_text() == "first" and sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_an_unwritable_folder_is_a_one_line_error(tmp_path):
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(UserError, match=r"cannot write in .*a_file.*choose a writable results folder"):
        store.check_writable(tmp_path / "a_file" / "run")
    assert store.check_writable(tmp_path / "new" / "run").is_dir()
    assert list((tmp_path / "new" / "run").iterdir()) == []
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "read_only"
        locked.mkdir(mode=0o500)
        with pytest.raises(UserError, match="Permission denied"):
            store.check_writable(locked)


def test_environment_json_records_the_cpu_and_the_library_versions_once_per_machine(tmp_path):
    first = store.record_environment(tmp_path, step=0)
    (record,) = first["runs"]
    assert record["numpy"] == np.__version__ and record["numba"] == numba.__version__
    assert record["torch"].split("+")[0] == torch.__version__.split("+")[0]
    assert record["python"] == ".".join(map(str, sys.version_info[:3]))
    assert record["cpu"] and record["cores"] == os.cpu_count() and record["from_step"] == 0
    assert store.record_environment(tmp_path, step=500) == first  # same machine resuming: nothing new
    saved = json.loads((tmp_path / store.ENVIRONMENT_FILE).read_text())
    saved["runs"][0]["cpu"] = "another CPU"
    (tmp_path / store.ENVIRONMENT_FILE).write_text(json.dumps(saved))
    runs = store.record_environment(tmp_path, step=700)["runs"]
    assert [r["cpu"] for r in runs] == ["another CPU", record["cpu"]] and runs[1]["from_step"] == 700


def test_read_json_names_a_garbage_file(tmp_path):
    (tmp_path / "job.json").write_bytes(b"\x00\xff garbage")
    with pytest.raises(UserError, match=r"job.json is not valid JSON .*delete it"):
        store.read_json(tmp_path / "job.json")
