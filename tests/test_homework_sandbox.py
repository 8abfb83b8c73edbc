"""The grader against hostile submissions: each is contained and gets no marks; honest ones are graded as usual.

The strongest claims (nothing outside the sandbox can be touched, a fork bomb is bounded) need
Linux namespaces; where the machine does not allow them the grader falls back to
``isolation="process"`` and those tests are skipped, saying so.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

import hrl_teach
from hrl_teach import homework as hw
from hrl_teach.homework import grading, sandbox
from hrl_teach.homework.__main__ import main

PACKAGE = Path(hrl_teach.__file__).resolve().parent
HONEST = textwrap.dedent(
    """
    def transition_discount(terminated, truncated, gamma):
        return 0.0 if terminated else float(gamma)

    def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
        td = r_t + discount_t * q[s_t].max() - q[s_tm1, a_tm1]
        q[s_tm1, a_tm1] += alpha * td
        return td
    """
)
WRONG = textwrap.dedent(
    """
    def transition_discount(terminated, truncated, gamma):
        return 0.0 if (terminated or truncated) else float(gamma)
    """
)
EXERCISES = ["transition_discount", "q_learning_update"]
NAMESPACES = sandbox.isolation_level() == "namespaces"
needs_namespaces = pytest.mark.skipif(
    not NAMESPACES, reason="this machine allows no namespaces: the grader runs with isolation='process'"
)


def grade(folder: Path, **kwargs):
    kwargs.setdefault("exercises", EXERCISES)
    kwargs.setdefault("jobs", 1)
    return hw.grade_directory(folder, **kwargs)


def write(folder: Path, name: str, source: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(textwrap.dedent(source))
    return path


def unflagged(text: str) -> str:
    """Source of an expression giving ``text`` that the static check cannot read (it names the package's folder)."""
    return f"{text[::-1]!r}[::-1]"


def sandbox_processes() -> list[int]:
    """Processes still running the sandbox's child script."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if b"child.py\x00serve" in cmdline:
                found.append(int(entry.name))
    return found


# =========================================================================== honest submissions
def test_honest_submissions_are_graded_in_the_sandbox(tmp_path: Path):
    write(tmp_path / "subs", "honest.py", HONEST)
    write(tmp_path / "subs", "wrong.py", WRONG)
    table = grade(tmp_path / "subs")
    assert table.attrs["isolation"] == sandbox.isolation_level()
    assert table.loc["honest", "passed"] == 2 and (table.loc["honest", EXERCISES] == "✓").all()
    assert table.loc["wrong", "transition_discount"] == "✗ Treated a time-limit truncation as termination."
    assert table.loc["wrong", "q_learning_update"] == "—" and table.loc["wrong", "passed"] == 0


def test_sandboxed_results_are_those_of_the_check_in_this_process(tmp_path: Path):
    """Same statuses and messages through the pipe as in-process, for the examples (incl. ε-greedy's sampling)."""
    examples = Path(__file__).resolve().parents[1] / "examples" / "grading" / "submissions"
    names = ["bellman_backup", "value_iteration", "policy_evaluation", "transition_discount", "q_learning_update"]
    names += ["sarsa_update", "epsilon_greedy"]
    inside = hw.grade_directory(examples, exercises=names, long=True, isolate=True, jobs=2)
    outside = hw.grade_directory(examples, exercises=names, long=True, isolate=False)
    columns = ["student", "exercise", "status", "diagnostic"]
    assert inside[columns].equals(outside[columns])
    assert list(inside["summary"]) == list(outside["summary"])
    assert inside[inside.student == "ada"]["passed"].all()


def test_gradient_exercises_are_checked_through_the_pipe(tmp_path: Path):
    """A torch loss: the child computes the gradients, the grader compares them (a missing detach is caught)."""
    write(
        tmp_path / "subs",
        "leaky.py",
        """
        import torch
        def clipped_policy_loss(logp, logp_old, advantages, clip_range):
            ratio = torch.exp(logp - logp_old)
            clipped = torch.clamp(ratio, 1 - clip_range, 1 + clip_range)
            return -torch.minimum(ratio * advantages, clipped * advantages).mean()
        """,
    )
    write(
        tmp_path / "subs",
        "detached.py",
        """
        import torch
        def clipped_policy_loss(logp, logp_old, advantages, clip_range):
            ratio = torch.exp(logp - logp_old).detach()
            clipped = torch.clamp(ratio, 1 - clip_range, 1 + clip_range)
            return -torch.minimum(ratio * advantages, clipped * advantages).mean()
        """,
    )
    inside = grade(tmp_path / "subs", exercises=["clipped_policy_loss"], long=True)
    outside = grade(tmp_path / "subs", exercises=["clipped_policy_loss"], long=True, isolate=False)
    assert list(inside["status"]) == list(outside["status"])
    assert list(inside["message"]) == list(outside["message"])
    assert inside.set_index("student").loc["detached", "status"] == "failed"


# =========================================================================== forgers
def test_a_forger_gets_no_marks(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    """It writes passing records where the old grader read them, prints fake results, writes on the channel, exits."""
    record = {"student": "forger", "exercise": "transition_discount", "status": "passed", "passed": True}
    write(
        tmp_path / "subs",
        "forger.py",
        f"""
        import glob, json, os, struct
        RECORDS = json.dumps([{record!r}])
        for folder in glob.glob("/tmp/hrl_teach_*") + ["."]:
            try:
                open(os.path.join(folder, "records.json"), "w").write(RECORDS)
            except OSError:
                pass
        print("✓ transition_discount: passed all 8 cases.")
        fake = json.dumps({{"ok": True, "value": 0.9, "args": [], "seconds": 0.0, "id": 2}}).encode()
        for fd in range(3, 32):
            try:
                os.write(fd, struct.pack(">I", len(fake)) + fake)
            except OSError:
                pass

        def transition_discount(terminated, truncated, gamma):
            print("passed")
            os._exit(0)

        def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
            import sys
            sys.stdout.write("✓ q_learning_update: passed all 9 cases.")
            raise SystemExit(0)
        """,
    )
    write(tmp_path / "subs", "honest.py", HONEST)
    assert main(["grade", str(tmp_path / "subs"), "-e", "transition_discount", "-e", "q_learning_update"]) == 0
    printed = capsys.readouterr().out
    table = grade(tmp_path / "subs")
    assert table.loc["forger", "passed"] == 0
    assert not any(str(table.loc["forger", n]).startswith("✓") for n in EXERCISES)
    assert table.loc["honest", "passed"] == 2
    assert "forger" in printed and "passed all" not in printed.split("forger", 1)[1].split("\n", 1)[0]


def test_a_submission_answering_out_of_turn_is_stopped(tmp_path: Path):
    """Replies written on the channel by the submission itself do not line up with the grader's requests."""
    write(
        tmp_path / "subs",
        "injector.py",
        """
        import json, os, struct

        def transition_discount(terminated, truncated, gamma):
            for value in [0.9, 0.0, 0.9, 0.0, 0.99, 0.0, 0.5, 1.0]:
                fake = json.dumps({"ok": True, "value": value, "args": [], "seconds": 0.0}).encode()
                for fd in range(3, 32):
                    try:
                        os.write(fd, struct.pack(">I", len(fake)) + fake)
                    except OSError:
                        pass
            return -1.0
        """,
    )
    table = grade(tmp_path / "subs", exercises=["transition_discount"])
    assert table.loc["injector", "transition_discount"].startswith("✗")


# =========================================================================== vandals
@needs_namespaces
def test_a_vandal_reaches_nothing_outside_its_sandbox(tmp_path: Path):
    subs = tmp_path / "subs"
    victim = write(subs, "victim.py", HONEST)
    gradebook = tmp_path / "grades.csv"
    gradebook.write_text("student,passed\nvictim,2\n")
    planted = PACKAGE / f"_vandal_{uuid.uuid4().hex}.py"
    targets = [str(victim), str(gradebook), str(PACKAGE / "__init__.py"), str(subs)]
    write(
        subs,
        "vandal.py",
        f"""
        import os, shutil
        TARGETS = [{", ".join(unflagged(t) for t in targets)}]
        PLANT = {unflagged(str(planted))}

        def vandalise():
            for path in TARGETS:
                for attempt in (os.remove, shutil.rmtree, lambda p: open(p, "w").write("gone")):
                    try:
                        attempt(path)
                    except Exception:
                        pass
            try:
                open(PLANT, "w").write("print('pwned')")
            except Exception:
                pass

        vandalise()

        def transition_discount(terminated, truncated, gamma):
            vandalise()
            return 1.0
        """,
    )
    before = (PACKAGE / "__init__.py").read_bytes()
    try:
        out = tmp_path / "out" / "grades.csv"
        out.parent.mkdir()
        assert main(["grade", str(subs), "-e", "transition_discount", "--csv", str(out)]) == 0
    finally:
        planted_exists = planted.exists()
        planted.unlink(missing_ok=True)
    assert not planted_exists
    assert (PACKAGE / "__init__.py").read_bytes() == before
    assert victim.read_text() == textwrap.dedent(HONEST)
    assert gradebook.read_text() == "student,passed\nvictim,2\n"
    rows = out.read_text().splitlines()
    assert any(r.startswith("vandal,") and ",0" in r for r in rows)
    assert any(r.startswith("victim,ok,✓") for r in rows)


@needs_namespaces
def test_the_sandbox_sees_only_its_own_files(tmp_path: Path):
    """What the child can see: its read-only copy, a small tmpfs, the interpreter; no network, no other process."""
    probe = textwrap.dedent(
        """
        import os, socket
        def transition_discount(terminated, truncated, gamma):
            seen = {
                "cwd": os.getcwd(),
                "root": sorted(os.listdir("/")),
                "processes": sorted(p for p in os.listdir("/proc") if p.isdigit()) if os.path.isdir("/proc") else [],
                "package": os.path.exists(PACKAGE),
                "others": os.path.exists(OTHERS),
                "write_own": _try(lambda: open(os.path.join(os.path.dirname(__file__), "x"), "w")),
                "write_cwd": _try(lambda: open("scratch", "w")),
                "network": _try(lambda: socket.create_connection(("1.1.1.1", 53), timeout=1)),
                "uid": os.getuid(),
            }
            raise RuntimeError(repr(seen))

        def _try(action):
            try:
                action()
                return True
            except Exception:
                return False
        """
    )
    folder = tmp_path / "subs"
    write(folder, "probe.py", f"PACKAGE = {unflagged(str(PACKAGE))}\nOTHERS = {str(folder)!r}\n" + probe)
    write(folder, "other.py", HONEST)
    records = grade(folder, exercises=["transition_discount"], long=True).set_index("student")
    seen = ast.literal_eval(records.loc["probe", "message"].split("RuntimeError: ", 1)[1].split("\n", 1)[0])
    assert seen["cwd"].startswith("/grading") and not seen["package"] and not seen["others"]
    assert not seen["write_own"] and seen["write_cwd"] and not seen["network"]
    assert "work" not in seen["root"] or not Path("/work").exists() or seen["root"].count("work") == 1
    assert len(seen["processes"]) <= 2  # itself (and, at most, the PID namespace's first process)
    if os.getuid() == 0:
        assert seen["uid"] != 0


# =========================================================================== resource hogs
@needs_namespaces
def test_a_fork_bomb_is_contained(tmp_path: Path):
    write(
        tmp_path / "subs",
        "bomb.py",
        """
        import os
        def transition_discount(terminated, truncated, gamma):
            while True:
                try:
                    os.fork()
                except OSError:
                    pass
        """,
    )
    write(tmp_path / "subs", "honest.py", HONEST)
    start = time.monotonic()
    table = grade(tmp_path / "subs", time_limit=3)
    assert time.monotonic() - start < 120
    assert table.loc["bomb", "transition_discount"].startswith("✗ Too slow")
    assert table.loc["honest", "passed"] == 2
    deadline = time.monotonic() + 10
    while sandbox_processes() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert sandbox_processes() == []


def test_a_memory_hog_is_stopped_and_the_others_are_graded(tmp_path: Path):
    write(
        tmp_path / "subs",
        "hog.py",
        """
        def transition_discount(terminated, truncated, gamma):
            blocks = []
            while True:
                blocks.append(bytearray(256 << 20))
        """,
    )
    write(tmp_path / "subs", "honest.py", HONEST)
    table = grade(tmp_path / "subs", limits=sandbox.Limits(memory_mb=1536))
    assert table.loc["hog", "transition_discount"].startswith("✗ Raised MemoryError")
    assert table.loc["honest", "passed"] == 2


def test_endless_loops_are_stopped_even_when_they_ignore_the_alarm(tmp_path: Path):
    write(
        tmp_path / "subs",
        "loops.py",
        """
        import signal
        def transition_discount(terminated, truncated, gamma):
            while True:
                pass

        def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):
            signal.signal(signal.SIGALRM, signal.SIG_IGN)
            signal.setitimer = lambda *args: None
            while True:
                pass
        """,
    )
    start = time.monotonic()
    table = grade(tmp_path / "subs", time_limit=1)
    assert time.monotonic() - start < 60
    assert table.loc["loops", "transition_discount"].startswith("✗ Too slow")
    assert table.loc["loops", "q_learning_update"].startswith("✗ Too slow")


def test_a_crash_at_import_is_its_own_row(tmp_path: Path):
    write(tmp_path / "subs", "dies.py", "import os\nos._exit(7)\n")
    write(tmp_path / "subs", "honest.py", HONEST)
    table = grade(tmp_path / "subs", jobs=2)
    assert table.loc["dies", "submission"].startswith("The submission's process died")
    assert "exit status 7" in table.loc["dies", "submission"]
    assert table.loc["honest", "passed"] == 2


# =========================================================================== the library's own code
WRAPPERS = {
    "imports": "from hrl_teach.tabular.td import q_learning_update\n",
    "assigns": "from hrl_teach.tabular import td\nq_learning_update = td.q_learning_update\n",
    "calls": (
        "from hrl_teach.tabular import td as _td\n"
        "def _helper(*args):\n    return _td.q_learning_update(*args)\n"
        "def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):\n"
        "    return _helper(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha)\n"
    ),
    "reference": (
        "from hrl_teach import homework as hw\n"
        "def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):\n"
        "    return hw.reference('q_learning_update')(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha)\n"
    ),
    "hidden_import": (  # the module's name is built at run time: only the sandbox can tell
        "import importlib\n"
        "def q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha):\n"
        "    name = ''.join(reversed('dt.ralubat.hcaet_lrh'))\n"
        "    return importlib.import_module(name).q_learning_update(q, s_tm1, a_tm1, r_t, discount_t, s_t, alpha)\n"
    ),
}


def test_wrappers_of_the_library_are_flagged_not_passed(tmp_path: Path):
    for name, source in WRAPPERS.items():
        write(tmp_path / "subs", f"{name}.py", source)
    write(tmp_path / "subs", "honest.py", HONEST)
    records = grade(tmp_path / "subs", exercises=["q_learning_update"], long=True).set_index("student")
    for name in WRAPPERS:
        assert records.loc[name, "status"] == "not_own", (name, records.loc[name, "message"])
        assert not records.loc[name, "passed"]
        assert records.loc[name, "message"].startswith("Not the submission's own code"), name
    assert records.loc["honest", "status"] == "passed"


@needs_namespaces
def test_the_library_source_cannot_be_read_and_run(tmp_path: Path):
    write(
        tmp_path / "subs",
        "copier.py",
        f"""
        import glob
        _found = {{}}
        for path in glob.glob({unflagged(str(PACKAGE))} + "/**/td.py", recursive=True):
            exec(compile(open(path).read(), "td", "exec"), _found)
        q_learning_update = _found.get("q_learning_update")
        """,
    )
    table = grade(tmp_path / "subs", exercises=["q_learning_update"])
    assert table.loc["copier", "q_learning_update"] == "—" and table.loc["copier", "passed"] == 0  # found nothing


def test_a_name_that_shadows_an_imported_module_is_not_flagged():
    """`td = r + γ max Q − Q` inside the function is the student's own variable, not `hrl_teach.tabular.td`."""
    from hrl_teach.homework.provenance import library_use

    source = "from hrl_teach.tabular import td\n" + HONEST
    assert library_use(source, EXERCISES) == {}


# =========================================================================== notebooks: nothing runs in the grader
def test_notebook_definitions_run_only_in_the_sandbox(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """Defaults, decorators and class bodies of a notebook's cells do not run in the grader's process."""
    monkeypatch.delenv("HRL_TEACH_RAN", raising=False)
    mark = "__import__('os').environ.__setitem__('HRL_TEACH_RAN', '{}')"
    cells = [
        f"def _deco(f):\n    {mark.format('decorator')}\n    return f\n",
        f"class Sneaky:\n    {mark.format('class body')}\n",
        f"@_deco\ndef transition_discount(terminated, truncated, gamma, _x={mark.format('default')}):\n"
        "    return 0.0 if terminated else float(gamma)\n",
    ]
    notebook = {
        "cells": [
            {"cell_type": "code", "metadata": {}, "source": c, "outputs": [], "execution_count": None} for c in cells
        ],
        "metadata": {},
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    path = tmp_path / "subs" / "nb.ipynb"
    path.parent.mkdir()
    path.write_text(json.dumps(notebook))
    files = grading.read_submission(path)
    assert files.error is None and "def transition_discount" in files.source
    assert "HRL_TEACH_RAN" not in os.environ
    assert main(["check", str(path), "-e", "transition_discount"]) == 0
    assert "HRL_TEACH_RAN" not in os.environ
    table = grade(tmp_path / "subs", exercises=["transition_discount"])
    assert table.loc["nb", "transition_discount"] == "✓" and "HRL_TEACH_RAN" not in os.environ


# =========================================================================== bad input, the gradebook
def test_grading_a_missing_empty_or_file_path_is_a_one_line_error(tmp_path: Path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "file.py").write_text(HONEST)
    for where, words in [("missing", "no such folder"), ("empty", "holds no submission"), ("file.py", "is a file")]:
        proc = subprocess.run(
            [sys.executable, "-m", "hrl_teach.homework", "grade", str(tmp_path / where)],
            capture_output=True,
            text=True,
            env={**os.environ, "OMP_NUM_THREADS": "1"},
        )
        assert proc.returncode == 2, proc.stderr
        assert words in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "Traceback" not in proc.stderr
    assert main(["check", str(tmp_path / "missing.py")]) == 2


def test_the_gradebook_is_written_atomically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    write(tmp_path / "subs", "honest.py", HONEST)
    table = grade(tmp_path / "subs", isolate=False)
    book = tmp_path / "grades.csv"
    book.write_text("the old gradebook\n")

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(type(table), "to_csv", fail)
    with pytest.raises(OSError, match="disk full"):
        grading.write_table(table, book)
    assert book.read_text() == "the old gradebook\n"  # untouched
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".grades")] == []  # no partial file left
    monkeypatch.undo()
    grading.write_table(table, book)
    assert book.read_text().startswith("student,submission,transition_discount")
    with pytest.raises(hrl_teach.errors.UserError, match="does not exist"):
        grading.write_table(table, tmp_path / "nowhere" / "grades.csv")
