"""hrl_teach.course: student/instructor editions, the website's staging and build, and the browser check.

The editions are tested on small synthetic notebooks (each way of showing a solution must be
refused) and on the real notebooks (no solution survives the student edition). The checker is
tested on tiny synthetic sites, one problem each, in Debian's Chromium; a tiny synthetic course
is built with Jupyter Book and must pass the checker (MathJax from the site, images, links).
"""

from __future__ import annotations

import base64
import inspect
import io
import shutil
from pathlib import Path

import nbformat
import pytest

from hrl_teach import homework as hw
from hrl_teach.course import editions
from hrl_teach.course.build import PARTS, _toc, load_executed, stage_book
from hrl_teach.errors import UserError

ROOT = Path(__file__).resolve().parent.parent
new_code, new_md = nbformat.v4.new_code_cell, nbformat.v4.new_markdown_cell


@pytest.fixture(scope="module")
def refs() -> dict:
    """The references' fingerprints and names, computed once (importing every exercise takes a while)."""
    return {"fingerprints": editions.reference_fingerprints(), "names": editions.reference_names()}


def notebook(*cells: nbformat.NotebookNode) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.cells = list(cells)
    return nb


def tagged(cell: nbformat.NotebookNode, *tags: str) -> nbformat.NotebookNode:
    cell.metadata["tags"] = list(tags)
    return cell


def with_output(cell: nbformat.NotebookNode, text: str) -> nbformat.NotebookNode:
    cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
    cell.execution_count = 1
    return cell


def student(nb: nbformat.NotebookNode, refs: dict, **kw) -> nbformat.NotebookNode:
    return editions.edition(nb, "student", "synthetic.ipynb", **refs, **kw)


REFERENCE_CODE = inspect.getsource(hw.reference("q_learning_update"))
STUB = 'def q_learning_update(q, s, a, r, s_next, terminal, alpha, gamma):\n    raise NotImplementedError("yours")\n'


# =========================================================================== editions: synthetic notebooks
def test_student_edition_drops_solution_cells_and_clears_outputs(refs):
    nb = notebook(
        new_md("# A notebook"),
        with_output(new_code("x = 1\nprint(x)"), "1\n"),
        tagged(with_output(new_code("show([td.q_learning_update])"), REFERENCE_CODE), "solution"),
        tagged(new_code(STUB), "exercise"),
    )
    out = student(nb, refs)
    assert [c.source for c in out.cells] == [nb.cells[0].source, nb.cells[1].source, nb.cells[3].source]
    assert all(c.outputs == [] and c.execution_count is None for c in out.cells if c.cell_type == "code")
    assert len(nb.cells) == 4 and nb.cells[1].outputs, "the source notebook must not change"
    kept = student(nb, refs, keep_outputs=True)
    assert kept.cells[1].outputs and len(kept.cells) == 3


def test_instructor_edition_keeps_everything(refs):
    nb = notebook(tagged(with_output(new_code("import inspect\ninspect.getsource(f)"), REFERENCE_CODE), "solution"))
    assert editions.edition(nb, "instructor", "x") == nb


@pytest.mark.parametrize(
    "cells, reason",
    [
        pytest.param(
            [new_code("import inspect\nsrc = inspect.getsource(td.q_learning_update)")],
            "shows the source of q_learning_update via getsource",
            id="getsource-on-a-reference",
        ),
        pytest.param(
            [
                new_code("import inspect\ndef show(fs):\n    for f in fs:\n        print(inspect.getsource(f))"),
                new_code("for f in [td.sarsa_update]:\n    show([f])"),
            ],
            "shows the source of sarsa_update via show",
            id="helper-in-a-loop",
        ),
        pytest.param(
            [new_code('source = __import__("inspect").getsource(hw.reference("epsilon_greedy"))')],
            "epsilon_greedy",
            id="getsource-of-hw-reference",
        ),
        pytest.param([new_code("td.q_learning_update??")], "IPython magic", id="double-question-mark"),
        pytest.param([new_code("%psource td.q_learning_update")], "IPython magic", id="psource"),
        pytest.param([new_code(REFERENCE_CODE)], "reproduces the reference q_learning_update", id="pasted-reference"),
        pytest.param(
            [new_md("The answer:\n\n```python\n" + REFERENCE_CODE + "```\n")],
            "reproduces the reference code of q_learning_update",
            id="markdown-with-the-code",
        ),
        pytest.param(
            [tagged(new_code(REFERENCE_CODE), "exercise")], "not a stub", id="exercise-cell-with-the-solution"
        ),
        pytest.param(
            [tagged(new_code("def helper():\n    return 3"), "solution"), new_code("y = helper() + 1")],
            "uses helper, defined only in the solution cell 0",
            id="kept-cell-needs-a-dropped-one",
        ),
    ],
)
def test_student_edition_refuses_a_notebook_that_still_shows_a_solution(cells, reason, refs):
    with pytest.raises(UserError, match="student edition refused") as caught:
        student(notebook(*cells), refs)
    message = str(caught.value)
    assert reason in message and "\n" not in message, message


def test_printed_reference_in_an_output_is_refused_when_outputs_are_kept(refs):
    nb = notebook(with_output(new_code("print(secret)"), REFERENCE_CODE))
    assert student(nb, refs).cells[0].outputs == []  # a released notebook has no outputs: nothing shows
    with pytest.raises(UserError, match="its output shows the reference code of q_learning_update"):
        student(nb, refs, keep_outputs=True)


def test_showing_other_library_code_and_using_references_is_allowed(refs):
    nb = notebook(
        new_code("import inspect\nfrom hrl_teach.envs import render\nprint(inspect.getsource(render.plot_maze))"),
        new_code('q_learning_update = hw.reference("q_learning_update")  # carry on with the reference'),
        tagged(new_code("def solution_only():\n    return 1"), "solution"),
        new_code("def solution_only():\n    return 2\nsolution_only()"),  # redefined in a kept cell: fine
        tagged(new_code(STUB), "exercise"),
    )
    assert len(student(nb, refs).cells) == 4


def test_unknown_edition_is_a_user_error():
    with pytest.raises(UserError, match="choose student or instructor"):
        editions.edition(notebook(), "teacher")


# =========================================================================== editions: the real notebooks
def test_real_student_edition_shows_no_solution(tmp_path, refs):
    written = editions.release("student", tmp_path, ROOT)
    sources = editions.course_sources(ROOT)
    assert len(written) == len(sources) and any(p.parent.name == "chapters" for p in written)
    n_solution_cells = 0
    for source in sources:
        original = nbformat.read(source, as_version=4)
        n_solution_cells += sum(editions.is_solution(c) for c in original.cells)
        released = nbformat.read(tmp_path / source.relative_to(ROOT), as_version=4)
        assert not any(editions.is_solution(c) for c in released.cells)
        assert all(not c.get("outputs") for c in released.cells if c.cell_type == "code")
        assert not editions.solution_leaks(released, source.name, **refs)
        text = "\n".join(c.source for c in released.cells)
        for key, lines in refs["fingerprints"].items():
            shown = sum(line in {editions._normalise(t) for t in text.splitlines()} for line in lines)
            assert shown < max(editions.LEAK_MIN_LINES, len(lines) * editions.LEAK_SHARE), (source.name, key)
    assert n_solution_cells > 0, "the notebooks tag their reference cells `solution`"


def test_real_instructor_edition_is_the_notebooks_as_they_are(tmp_path):
    editions.release("instructor", tmp_path, ROOT)
    for source in editions.course_sources(ROOT):
        copy = tmp_path / source.relative_to(ROOT)
        assert nbformat.read(copy, as_version=4) == nbformat.read(source, as_version=4)


def test_release_command_refuses_with_one_line_and_writes_nothing(tmp_path, capsys):
    from hrl_teach.cli import main

    root = tmp_path / "root"
    (root / "notebooks").mkdir(parents=True)
    nbformat.write(notebook(new_code("print(inspect.getsource(td.sarsa_update))")), root / "notebooks" / "01_x.ipynb")
    out = tmp_path / "out"
    assert main(["course", "release", "--edition", "student", "--out", str(out), "--root", str(root)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hrl-teach: error: student edition refused: notebooks/01_x.ipynb cell 0") and "\n" not in err
    assert not out.exists()
    assert main(["course", "release", "--edition", "instructor", "--out", str(out), "--root", str(root)]) == 0
    assert (out / "notebooks" / "01_x.ipynb").exists()


# =========================================================================== staging the book
def test_toc_has_the_three_parts_with_the_notebooks_in_order(tmp_path):
    docs = ROOT / "docs"
    nbs = {
        Path("notebooks/02_b.ipynb"): notebook(new_md("# Two")),
        Path("notebooks/01_a.ipynb"): notebook(new_md("# One")),
        Path("chapters/01_c.ipynb"): notebook(new_md("# Chapter")),
    }
    book = stage_book(docs, nbs, tmp_path / "book", None)
    toc = (book / "_toc.yml").read_text()
    assert toc == _toc(
        [
            (PARTS[0][0], "course", ["notebooks/01_a", "notebooks/02_b"]),
            (PARTS[1][0], "experiments", ["chapters/01_c"]),
            (PARTS[2][0], "paper_setup", []),
        ]
    )
    assert "[One](notebooks/01_a.ipynb)" in (book / "course.md").read_text()
    assert "[Chapter](chapters/01_c.ipynb)" in (book / "experiments.md").read_text()


def test_executed_copies_must_exist_and_match_the_notebooks(tmp_path):
    root, executed = tmp_path / "root", tmp_path / "executed"
    for folder in (root / "notebooks", executed / "notebooks"):
        folder.mkdir(parents=True)
    nbformat.write(notebook(new_code("x = 1")), root / "notebooks" / "01_a.ipynb")
    with pytest.raises(UserError, match="no executed copy of notebooks/01_a.ipynb"):
        load_executed(root, executed)
    nbformat.write(notebook(new_code("x = 2")), executed / "notebooks" / "01_a.ipynb")
    with pytest.raises(UserError, match="is stale"):
        load_executed(root, executed)
    nbformat.write(notebook(with_output(new_code("x = 1"), "ran")), executed / "notebooks" / "01_a.ipynb")
    (copy,) = load_executed(root, executed).values()
    assert copy.cells[0].outputs[0]["text"] == "ran"


# =========================================================================== the browser check
def _browser_or_skip():
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -e '.[docs]')")
    from hrl_teach.course.check import CHROMIUM

    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install -y chromium)")


def _png() -> bytes:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1, 1))
    fig.add_subplot().plot([0, 1], [0, 1])
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def _site(folder: Path, index_body: str, other_body: str = "<p>other</p>") -> Path:
    folder.mkdir(parents=True)
    (folder / "favicon.ico").write_bytes(b"")
    (folder / "pic.png").write_bytes(_png())
    head = '<head><meta charset="utf-8"><link rel="icon" href="data:,"><title>t</title></head>'
    (folder / "index.html").write_text(f"<!DOCTYPE html><html>{head}<body>{index_body}</body></html>")
    other = f'<!DOCTYPE html><html>{head}<body><h1 id="top">x</h1>{other_body}</body></html>'
    (folder / "other.html").write_text(other)
    return folder


CLEAN = (
    '<a href="other.html">o</a> <a href="other.html#top">t</a> <img src="pic.png"> <a href="https://example.org/">e</a>'
)


def test_checker_passes_a_clean_site(tmp_path):
    _browser_or_skip()
    from hrl_teach.course.check import check_site

    report = check_site(_site(tmp_path / "site", CLEAN), tmp_path / "shots")
    assert report.ok, report.problems
    assert sorted(report.pages) == ["index.html", "other.html"] and report.images == 1
    assert report.external_links == {"https://example.org/"}, "external links are listed, not followed"
    assert [p.name for p in report.screenshots] == ["00-landing.png"] and report.screenshots[0].stat().st_size > 0


@pytest.mark.parametrize(
    "body, kind, detail",
    [
        (CLEAN + '<a href="missing.html">m</a>', "link", "no such file: missing.html"),
        (CLEAN + '<a href="other.html#nowhere">n</a>', "link", "no #nowhere in other.html"),
        (CLEAN + '<img src="missing.png">', "image", "missing.png"),
        (CLEAN + '<script>console.error("something broke")</script>', "console", "something broke"),
        (CLEAN + "<script>undefinedFunction()</script>", "console", "undefinedFunction"),
    ],
    ids=["broken-link", "broken-fragment", "missing-image", "console-error", "uncaught-exception"],
)
def test_checker_catches_each_problem(tmp_path, body, kind, detail):
    _browser_or_skip()
    from hrl_teach.course.check import check_site

    report = check_site(_site(tmp_path / "site", body))
    found = [p for p in report.problems if p.kind == kind and detail in p.detail and p.page == "index.html"]
    assert found, report.problems


def test_check_command_on_a_folder_without_a_site(tmp_path, capsys):
    from hrl_teach.cli import main

    assert main(["course", "check", str(tmp_path)]) == 2
    assert "has no index.html" in capsys.readouterr().err


# =========================================================================== a tiny course, built and checked
def test_tiny_course_builds_and_passes_the_browser_check(tmp_path, refs):
    _browser_or_skip()
    pytest.importorskip("jupyter_book", reason="jupyter-book is not installed (pip install -e '.[docs]')")
    from hrl_teach.course.build import build_site, find_mathjax
    from hrl_teach.course.check import check_site

    try:
        find_mathjax(ROOT / "docs")
    except UserError as exc:
        pytest.skip(str(exc))
    root = tmp_path / "root"
    shutil.copytree(ROOT / "docs", root / "docs", ignore=shutil.ignore_patterns("node_modules"))
    (root / "docs" / "node_modules").symlink_to(ROOT / "docs" / "node_modules")
    image = nbformat.v4.new_output("display_data", data={"image/png": base64.b64encode(_png()).decode()})
    figure = new_code("plot()")
    figure.outputs, figure.execution_count = [image], 1
    lesson = notebook(new_md("# 01 · A lesson\n\nThe update $Q(s,a) \\leftarrow r + \\gamma \\max_b Q(s',b)$."), figure)
    lesson.cells.append(tagged(with_output(new_code("show(reference)"), REFERENCE_CODE), "solution"))
    chapter = notebook(new_md("# 01 · An experiment\n\n$$\\bar x = \\frac{1}{n}\\sum_i x_i$$"))
    for rel, nb in (("notebooks/01_lesson.ipynb", lesson), ("chapters/01_experiment.ipynb", chapter)):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, root / rel)
    site = tmp_path / "site"
    build_site(root, site, executed=root)
    lesson_html = (site / "notebooks" / "01_lesson.html").read_text()
    assert "<img" in lesson_html and "raise NotImplementedError" not in lesson_html
    assert "show(reference)" not in lesson_html, "the student site drops solution cells"
    report = check_site(site, tmp_path / "shots")
    assert report.ok, [str(p) for p in report.problems]
    assert {"index.html", "course.html", "notebooks/01_lesson.html", "paper_setup.html"} <= set(report.pages)
    assert report.images >= 1
    assert [p.name for p in report.screenshots] == [
        "00-landing.png",
        "01-the-course.png",
        "02-the-paper-s-experiments.png",
        "03-reference.png",
    ]


# =========================================================================== docs/paper_setup.md
def test_paper_setup_has_sections_1_to_10_and_cites_nothing_outside_the_repository():
    text = (ROOT / "docs" / "paper_setup.md").read_text(encoding="utf-8")
    headings = [line.split()[1] for line in text.splitlines() if line.startswith("## §")]
    assert headings == [f"§{n}" for n in range(1, 11)]
    for page in (ROOT / "docs").glob("*.md"):
        assert "shared/" not in page.read_text(encoding="utf-8"), f"{page.name} points outside the repository"
