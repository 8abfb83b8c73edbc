"""Every notebook under notebooks/ runs top to bottom in fast mode: as shipped (exercise stubs) and solved.

Every chapter under chapters/ (the paper's four experiments; no exercises) runs top to bottom once in fast
mode too, training its experiment at the fast scale into a fresh ``HRL_TEACH_RESULTS`` folder (minutes);
select these tests with ``-k chapter``.

* **Student edition** (``student``): as shipped, without the cells tagged ``solution`` (those that show a
  solution or a library reference implementation). The exercise cells still ``raise NotImplementedError``;
  the check cells must show "not implemented" and the notebook must go on with the reference solutions.
* **Solved**, every cell, each exercise cell (a code cell tagged ``exercise``) replaced by the reference
  (``name = hw.reference("name")``), so the ✓ path and the ``solution`` cells run too and every check must pass.

Static checks: cells are tagged (``exercise`` stubs, ``check`` cells after them, ``solution`` wherever library
source is shown), the student edition shows no library source, and each notebook's "Next" names the next one.

The kernel is a private kernel spec written for this test session that runs *this*
interpreter (the virtualenv's) with ``HRL_TEACH_FAST=1``, so no kernel spec installed elsewhere
(a user-wide ``python3`` pointing at another Python) can be picked up; the first cell asserts it.
New notebooks are picked up automatically.
"""

from __future__ import annotations

import ast
import json
import os
import re
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

from hrl_teach import homework as hw
from hrl_teach.course.editions import edition
from hrl_teach.errors import UserError

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(p for p in NOTEBOOK_DIR.glob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
CHAPTER_DIR = NOTEBOOK_DIR.parent / "chapters"
CHAPTERS = sorted(p for p in CHAPTER_DIR.glob("*.ipynb") if ".ipynb_checkpoints" not in p.parts)
CELL_TIMEOUT = 300  # seconds per cell
CHAPTER_CELL_TIMEOUT = 1800  # a chapter's run() cell trains its experiment when no fast results are there yet
KERNEL_NAME = "hrl-teach-test"
_PROBE = "\n".join(
    [
        "import json, os, sys",
        "print(json.dumps({'executable': sys.executable, 'fast': os.environ.get('HRL_TEACH_FAST')}))",
    ]
)


def exercise_cells(nb: nbformat.NotebookNode) -> list[tuple[int, str]]:
    """``(index, function name)`` of the cells tagged ``exercise``."""
    found = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and "exercise" in cell.metadata.get("tags", []):
            defs = [n.name for n in ast.parse(cell.source).body if isinstance(n, ast.FunctionDef)]
            assert len(defs) == 1, f"exercise cell {i} must define exactly one function, defines {defs}"
            found.append((i, defs[0]))
    return found


def tagged(cell: nbformat.NotebookNode, tag: str) -> bool:
    return tag in cell.metadata.get("tags", [])


def student_edition(nb: nbformat.NotebookNode, name: str = "notebook") -> nbformat.NotebookNode:
    """What a student gets: ``hrl-teach course release``'s student edition (no ``solution`` cells; refuses leaks)."""
    try:
        return edition(nb, "student", name)
    except UserError as exc:
        pytest.fail(f"{name}: {exc}", pytrace=False)


def shows_library_source(source: str) -> bool:
    """Does a code cell display library source (``show(...)`` of hrl_teach.notebook, ``inspect.getsource``)?"""
    return bool(re.search(r"^\s*show\(|getsource\(", source, re.MULTILINE))


def solved(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """A copy with every exercise stub replaced by the reference solution."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    for i, name in exercise_cells(nb):
        nb.cells[i].source = f"{name} = hw.reference({name!r})  # solved by tests/test_notebooks.py"
    return nb


@pytest.fixture(scope="session")
def kernel_specs(tmp_path_factory: pytest.TempPathFactory) -> KernelSpecManager:
    """A kernel spec directory with one spec: this interpreter and the inline backend (execute() sets the mode)."""
    root = tmp_path_factory.mktemp("kernels")
    spec_dir = root / KERNEL_NAME
    spec_dir.mkdir()
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "hrl_teach tests (fast mode)",
        "language": "python",
        "env": {"MPLBACKEND": "module://matplotlib_inline.backend_inline"},  # HRL_TEACH_FAST: execute() sets it
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec), encoding="utf-8")
    return KernelSpecManager(kernel_dirs=[str(root)])


def execute(
    nb: nbformat.NotebookNode,
    specs: KernelSpecManager,
    name: str,
    *,
    cwd: Path = NOTEBOOK_DIR,
    timeout: int = CELL_TIMEOUT,
    fast: str = "1",
) -> nbformat.NotebookNode:
    """Run ``nb`` (with a probe cell first) in the test kernel, in ``cwd``; fail with the failing cell's error."""
    nb = nbformat.from_dict(json.loads(json.dumps(nb)))
    nb.cells.insert(0, nbformat.v4.new_code_cell(_PROBE))
    km = KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=specs)
    client = NotebookClient(
        nb,
        km=km,
        kernel_name=KERNEL_NAME,
        timeout=timeout,
        resources={"metadata": {"path": str(cwd)}},
    )
    try:
        client.execute(env={**os.environ, "HRL_TEACH_FAST": fast})
    except CellExecutionError as exc:
        pytest.fail(f"{name}: a cell failed\n{exc}", pytrace=False)
    probe = json.loads(nb.cells[0].outputs[0]["text"])
    assert os.path.realpath(probe["executable"]) == os.path.realpath(sys.executable), (
        f"the kernel ran {probe['executable']}, not the test's interpreter {sys.executable}"
    )
    assert probe["fast"] == fast, f"the kernel did not get HRL_TEACH_FAST={fast}"
    return nb


def save_executed(done: nbformat.NotebookNode, path: Path) -> None:
    """With ``HRL_TEACH_EXECUTED=DIR``, keep the executed notebook as ``DIR/<folder>/<name>`` (the course site's input).

    The probe cell is removed and the notebook's own kernelspec restored, so its cells are those of
    ``path``: ``hrl-teach course build --executed DIR`` refuses a copy whose cells differ.
    """
    folder = os.environ.get("HRL_TEACH_EXECUTED")
    if not folder:
        return
    nb = nbformat.from_dict(json.loads(json.dumps(done)))
    nb.cells.pop(0)
    original = nbformat.read(path, as_version=4)
    if "kernelspec" in original.metadata:
        nb.metadata["kernelspec"] = original.metadata["kernelspec"]
    target = Path(folder) / path.parent.name / path.name
    target.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, target)


def check_results(nb: nbformat.NotebookNode) -> list[str]:
    """The text of every CheckResult the notebook displayed (they start with ✓ or ✗)."""
    texts = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            text = out.get("data", {}).get("text/plain", "") if out.get("output_type") == "execute_result" else ""
            if text.startswith(("✓ ", "✗ ")):
                texts.append(text)
    return texts


# --------------------------------------------------------------------------- static checks (no kernel)
def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path: Path):
    """Notebooks are committed with outputs cleared, so no figure can be stale (CI executes them)."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"{path.name}: clear the outputs of cells {dirty} before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_exercise_cells_are_stubs_of_registered_exercises(path: Path):
    nb = nbformat.read(path, as_version=4)
    for i, name in exercise_cells(nb):
        assert name in hw.exercise_names(), f"{path.name} cell {i}: {name!r} is not a registered exercise"
        assert "raise NotImplementedError" in nb.cells[i].source, f"{path.name} cell {i} ships a solution"
        later = "".join(c.source for c in nb.cells[i + 1 :] if c.cell_type == "code")
        assert f"hw.check({name})" in later, f"{path.name}: no `hw.check({name})` after the exercise cell {i}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_cells_are_tagged_exercise_check_and_solution(path: Path):
    """``check`` on every homework check, ``solution`` wherever library source is shown, never both on one cell."""
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        tags = set(cell.metadata.get("tags", []))
        assert tags <= {"exercise", "check", "solution"}, f"{path.name} cell {i}: unknown tags {tags}"
        assert len(tags) <= 1, f"{path.name} cell {i} has tags {tags}: one role per cell"
        if cell.cell_type != "code":
            continue
        if "hw.check(" in cell.source:
            assert "check" in tags, f"{path.name} cell {i} runs hw.check but is not tagged `check`"
        if shows_library_source(cell.source):
            assert "solution" in tags, f"{path.name} cell {i} shows library source but is not tagged `solution`"
    for i, name in exercise_cells(nb):
        nxt = next(c for c in nb.cells[i + 1 :] if c.cell_type == "code")
        assert tagged(nxt, "check") and f"hw.check({name})" in nxt.source, (
            f"{path.name}: the code cell after exercise {name!r} must be its `check` cell"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_student_edition_shows_no_solution(path: Path):
    nb = student_edition(nbformat.read(path, as_version=4), path.name)
    leaks = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and shows_library_source(c.source)]
    assert not leaks, f"{path.name}: the student edition still shows library source in cells {leaks}"
    for i, name in exercise_cells(nb):
        assert "raise NotImplementedError" in nb.cells[i].source, f"{path.name}: {name} ships solved"


def test_notebooks_are_numbered_in_course_order():
    numbers = [int(p.name[:2]) for p in NOTEBOOKS]
    assert numbers == list(range(1, len(NOTEBOOKS) + 1)), [p.name for p in NOTEBOOKS]


@pytest.mark.parametrize("path", NOTEBOOKS[:-1], ids=lambda p: p.stem)
def test_next_points_to_the_next_notebook(path: Path):
    """The last "**Next" paragraph of a notebook names the file of the one after it, and no other notebook."""
    nb = nbformat.read(path, as_version=4)
    following = NOTEBOOKS[NOTEBOOKS.index(path) + 1].name
    markdown = [c.source for c in nb.cells if c.cell_type == "markdown"]
    nexts = [text[text.rindex("**Next") :] for text in markdown if "**Next" in text]
    assert nexts, f"{path.name} has no **Next:** pointer"
    named = set(re.findall(r"(?<![/\w])\d\d_\w+\.ipynb", nexts[-1]))  # chapters/… are not notebooks here
    assert named == {following}, f"{path.name}: Next names {sorted(named)}, expected {following}"


# --------------------------------------------------------------------------- execution
@pytest.mark.parametrize("mode", ["student", "solved"])
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path: Path, mode: str, kernel_specs: KernelSpecManager):
    nb = nbformat.read(path, as_version=4)
    names = [name for _, name in exercise_cells(nb)]
    if mode == "solved":
        if not names:
            pytest.skip("no exercises")
        nb = solved(nb)
    else:
        nb = student_edition(nb, path.name)
    done = execute(nb, kernel_specs, f"{path.name} ({mode})")
    if mode == "student":  # the edition the website shows
        save_executed(done, path)
    results = check_results(done)
    assert len(results) == len(names), f"expected one displayed check per exercise {names}, found {results}"
    for name, text in zip(names, results, strict=True):
        if mode == "student":
            assert text.startswith(f"✗ {name}: Not implemented yet"), text
        else:
            assert text.startswith(f"✓ {name}: passed"), text


# --------------------------------------------------------------------------- chapters (the paper's experiments)
def test_there_are_chapters():
    assert [p.name[:3] for p in CHAPTERS] == ["01_", "02_", "03_", "04_"], (
        f"one chapter per experiment in {CHAPTER_DIR}"
    )


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: f"chapter-{p.stem}")
def test_chapter_committed_without_outputs_or_exercises(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count)]
    assert not dirty, f"{path.name}: clear the outputs of cells {dirty} before committing"
    assert not exercise_cells(nb), f"{path.name}: chapters have no exercise cells"
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", f"{path.name}: no python3 kernelspec"
    number = int(path.name[:2])
    sources = "".join(c.source for c in nb.cells if c.cell_type == "code")
    assert f"get_experiment({number})" in sources, f"{path.name} does not run experiment {number}"


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: f"chapter-{p.stem}")
def test_chapter_runs_top_to_bottom(path: Path, kernel_specs: KernelSpecManager, tmp_path, monkeypatch):
    monkeypatch.setenv("HRL_TEACH_RESULTS", str(tmp_path))  # trains what it shows, whatever results/ holds
    nb = nbformat.read(path, as_version=4)
    # the smoke scale (Scale.smoke: seconds, nothing converges): the fast scale's verdicts cost minutes per chapter
    done = execute(nb, kernel_specs, path.name, cwd=CHAPTER_DIR, timeout=CHAPTER_CELL_TIMEOUT, fast="smoke")
    save_executed(done, path)
    assert list(tmp_path.glob("*-smoke*/**/checkpoint.pt")), f"{path.name} did not train into HRL_TEACH_RESULTS"
    images = sum("image/png" in out.get("data", {}) for cell in done.cells for out in cell.get("outputs", []))
    assert images >= 2, f"{path.name}: expected its figures, found {images} images"
    tables = [
        out["data"]["text/html"]
        for cell in done.cells
        for out in cell.get("outputs", [])
        if out.get("output_type") == "execute_result" and "text/html" in out.get("data", {})
    ]
    assert any("verdict" in html for html in tables), f"{path.name}: the claims table was not shown"
