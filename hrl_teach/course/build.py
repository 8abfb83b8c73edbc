"""The course as a website: the notebooks and chapters, executed in fast mode, as a Jupyter Book.

The tool is Jupyter Book 1 (Sphinx, MyST-NB and the Sphinx Book Theme): it installs from PyPI
alone and builds offline. Jupyter Book 2 (mystmd) downloads its site template from the web at
build time, which a CI machine without internet cannot do (``docs/README.md`` says more).

:func:`build_site`:

1. takes executed copies of the notebooks (``executed``: a folder laid out like the checkout,
   ``notebooks/*.ipynb`` and ``chapters/*.ipynb``, written by the test suite when
   ``HRL_TEACH_EXECUTED`` names it), or executes them itself in fast mode (HRL_TEACH_FAST=1,
   the chapters training into a temporary ``HRL_TEACH_RESULTS``), refusing an executed copy
   whose cells differ from the notebook's (stale);
2. makes the student edition of each (its ``solution`` cells dropped, outputs kept; it refuses
   a notebook that would still show a solution, :mod:`hrl_teach.course.editions`);
3. stages a book: ``docs/``'s pages and ``_config.yml``, the notebooks, a generated
   ``_toc.yml`` (three parts: the course, the paper's experiments, the reference), a local copy
   of MathJax (npm's ``mathjax`` package in ``docs/node_modules``, installed by
   ``npm ci --prefix docs`` when missing, so that equations render with no network);
4. runs Jupyter Book with execution off, and copies the HTML to ``out``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat

from hrl_teach.course.editions import (
    course_sources,
    edition,
    is_solution,
    reference_fingerprints,
    reference_names,
)
from hrl_teach.errors import UserError

__all__ = ["PARTS", "build_site", "execute_course", "find_mathjax", "stage_book"]

#: The site's parts: caption, landing page in docs/, the checkout folder whose notebooks follow it.
PARTS = (
    ("The course", "course", "notebooks"),
    ("The paper's experiments", "experiments", "chapters"),
    ("Reference", "paper_setup", None),
)
DOCS_PAGES = ("index.md", "course.md", "experiments.md", "paper_setup.md", "_config.yml", "favicon.svg")
MATHJAX_ENTRY = "tex-chtml.js"
#: What tex-chtml.js loads on demand (TeX extensions, fonts, the menu); the rest of MathJax (20 MB) stays out.
MATHJAX_PARTS = ("input", "output", "ui", "a11y", "adaptors")
CELL_TIMEOUT = 1800  # seconds; a chapter's training cell is the longest
_KERNEL = "hrl-teach-course"


# =========================================================================== executing
def execute_course(root: Path, dest: Path, *, timeout: int = CELL_TIMEOUT) -> list[Path]:
    """Execute every notebook and chapter under ``root`` in fast mode into ``dest`` (same layout)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError

    written = []
    with tempfile.TemporaryDirectory(prefix="hrl_teach_course_") as tmp:
        spec_dir = Path(tmp, "kernels", _KERNEL)
        spec_dir.mkdir(parents=True)
        env = {"HRL_TEACH_FAST": "1", "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
        spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"], "env": env}
        spec.update(display_name="hrl_teach course (fast mode)", language="python")
        (spec_dir / "kernel.json").write_text(json.dumps(spec), encoding="utf-8")
        specs = KernelSpecManager(kernel_dirs=[str(spec_dir.parent)])
        results = Path(tmp, "results")
        for path in course_sources(root):
            rel = path.relative_to(root)
            print(f"executing {rel} (fast mode)", flush=True)
            nb = nbformat.read(path, as_version=4)
            km = KernelManager(kernel_name=_KERNEL, kernel_spec_manager=specs)
            client = NotebookClient(
                nb, km=km, kernel_name=_KERNEL, timeout=timeout, resources={"metadata": {"path": str(path.parent)}}
            )
            try:
                client.execute(env={**os.environ, **env, "HRL_TEACH_RESULTS": str(results)})
            except CellExecutionError as exc:
                first = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
                raise UserError(f"{rel} failed to run in fast mode ({first}); fix the notebook first") from None
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            nbformat.write(nb, target)
            written.append(target)
    return written


def _cells_signature(nb: nbformat.NotebookNode) -> list[tuple[str, str]]:
    return [(c.cell_type, c.source if isinstance(c.source, str) else "".join(c.source)) for c in nb.cells]


def load_executed(root: Path, executed: Path) -> dict[Path, nbformat.NotebookNode]:
    """The executed copy of every notebook and chapter, checked to be of the notebook as it is now."""
    copies, missing = {}, []
    for path in course_sources(root):
        rel = path.relative_to(root)
        copy = executed / rel
        if not copy.exists():
            missing.append(str(rel))
            continue
        nb = nbformat.read(copy, as_version=4)
        source = nbformat.read(path, as_version=4)
        # the tests execute the student edition: the same cells less the solution ones
        student = nbformat.v4.new_notebook(cells=[c for c in source.cells if not is_solution(c)])
        if _cells_signature(nb) not in (_cells_signature(source), _cells_signature(student)):
            raise UserError(
                f"{copy} is stale (its cells differ from {rel}); re-run the tests with "
                f"HRL_TEACH_EXECUTED={executed} or build without --executed"
            )
        copies[rel] = nb
    if missing:
        raise UserError(
            f"no executed copy of {', '.join(missing)} in {executed}; run the tests with "
            f"HRL_TEACH_EXECUTED={executed} or build without --executed"
        )
    return copies


# =========================================================================== staging
def find_mathjax(docs: Path, *, install: bool = True) -> Path:
    """The folder of MathJax's browser build (``es5/``), installing npm's package into ``docs`` when missing."""
    es5 = docs / "node_modules" / "mathjax" / "es5"
    if not (es5 / MATHJAX_ENTRY).exists() and install and (docs / "package.json").exists():
        npm = shutil.which("npm")
        if npm is None:
            raise UserError("MathJax is missing and npm is not installed; install Node.js (npm) or run npm ci in docs/")
        command = [npm, "ci" if (docs / "package-lock.json").exists() else "install", "--no-audit", "--no-fund"]
        done = subprocess.run(command, cwd=docs, capture_output=True, text=True)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["(no output)"]
            raise UserError(f"`npm ci` in {docs} failed ({tail[0]}); run it by hand to see why")
    if not (es5 / MATHJAX_ENTRY).exists():
        raise UserError(f"MathJax not found at {es5}; run `npm ci --prefix {docs}`")
    return es5


def _title(nb: nbformat.NotebookNode, fallback: str) -> str:
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            match = re.search(r"^#\s+(.+)$", cell.source, re.MULTILINE)
            if match:
                return match.group(1).strip()
    return fallback


def _toc(parts: list[tuple[str, str, list[str]]]) -> str:
    lines = ["# Generated by hrl_teach.course.build: one part per folder.", "format: jb-book", "root: index", "parts:"]
    for caption, landing, files in parts:
        lines += [f"  - caption: {json.dumps(caption)}", "    chapters:", f"      - file: {landing}"]
        lines += [f"      - file: {f}" for f in files]
    return "\n".join(lines) + "\n"


def stage_book(docs: Path, notebooks: dict[Path, nbformat.NotebookNode], book: Path, mathjax: Path | None) -> Path:
    """Lay out a Jupyter Book in ``book``: docs' pages, the notebooks, the table of contents, MathJax."""
    for page in DOCS_PAGES:
        if not (docs / page).exists():
            raise UserError(f"{docs / page} is missing; the site's pages live in docs/")
    book.mkdir(parents=True, exist_ok=True)
    for page in DOCS_PAGES:
        shutil.copy2(docs / page, book / page)
    parts = []
    for caption, landing, folder in PARTS:
        files, listing = [], []
        for rel, nb in sorted(notebooks.items()):
            if folder is not None and rel.parts[0] == folder:
                (book / rel).parent.mkdir(parents=True, exist_ok=True)
                nbformat.write(nb, book / rel)
                files.append(rel.with_suffix("").as_posix())
                listing.append(f"- [{_title(nb, rel.stem)}]({rel.as_posix()})")
        if listing:
            with (book / f"{landing}.md").open("a", encoding="utf-8") as page:
                page.write("\n## Contents\n\n" + "\n".join(listing) + "\n")
        parts.append((caption, landing, files))
    (book / "_toc.yml").write_text(_toc(parts), encoding="utf-8")
    if mathjax is not None:
        target = book / "_vendor" / "mathjax"  # not _static: Jupyter Book would include every .js file there
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(mathjax / MATHJAX_ENTRY, target / MATHJAX_ENTRY)
        for part in MATHJAX_PARTS:
            if (mathjax / part).is_dir():
                shutil.copytree(mathjax / part, target / part, dirs_exist_ok=True)
    return book


# =========================================================================== building
#: Appended to the conf.py Jupyter Book generates. sphinx-thebe (live code through Binder, which
#: this offline site cannot reach) declares its settings twice per page, a console error.
CONF_OVERRIDES = """
# --- hrl_teach.course.build
extensions = [e for e in extensions if e != "sphinx_thebe"]
# Without a default the theme's first script reads an empty mode and logs a console error.
html_context = {**globals().get("html_context", {}), "default_mode": "auto"}
"""


def _jupyter_book(book: Path, build_dir: Path) -> None:
    """Sphinx's conf.py from the book's _config.yml by ``jupyter-book config sphinx``, then ``sphinx-build``."""
    try:
        import jupyter_book  # noqa: F401
    except ImportError:
        raise UserError("jupyter-book is not installed; pip install -e '.[docs]'") from None
    build_dir.mkdir(parents=True, exist_ok=True)
    log = build_dir / "build.log"
    jb = [sys.executable, "-c", "from jupyter_book.cli.main import main; main()"]
    steps = [
        [*jb, "config", "sphinx", str(book)],
        [sys.executable, "-m", "sphinx", "-b", "html", "--keep-going", "-q", str(book), str(build_dir / "html")],
    ]
    with log.open("w", encoding="utf-8") as out:
        for n, command in enumerate(steps):
            done = subprocess.run(command, capture_output=True, text=True)
            out.write(f"$ {' '.join(command)}\n{done.stdout}\n{done.stderr}\n")
            if done.returncode != 0:
                raise UserError(
                    f"the site's build failed at `{' '.join(command[-4:])}` (exit {done.returncode}); log: {log}"
                )
            if n == 0:
                with (book / "conf.py").open("a", encoding="utf-8") as conf:
                    conf.write(CONF_OVERRIDES)
    if not (build_dir / "html" / "index.html").exists():
        raise UserError(f"the site's build wrote no index.html; log: {log}")


def build_site(
    root: Path,
    out: Path,
    *,
    executed: Path | None = None,
    which: str = "student",
    mathjax: Path | None = None,
) -> Path:
    """Build the course's website from the checkout ``root`` into ``out``; returns ``out/index.html``."""
    docs = root / "docs"
    if not course_sources(root):
        raise UserError(f"no notebooks under {root}/notebooks or {root}/chapters; run from the checkout")
    if out.exists() and any(out.iterdir()) and not (out / "index.html").exists():
        raise UserError(f"--out {out} is a non-empty folder that is not a site; give a new or empty folder")
    mathjax = mathjax if mathjax is not None else find_mathjax(docs)
    if not (mathjax / MATHJAX_ENTRY).exists():
        raise UserError(f"--mathjax {mathjax} holds no {MATHJAX_ENTRY}; give MathJax 3's es5 folder")
    with tempfile.TemporaryDirectory(prefix="hrl_teach_site_") as tmp:
        tmp = Path(tmp)
        if executed is None:
            execute_course(root, tmp / "executed")
            executed = tmp / "executed"
        copies = load_executed(root, executed)
        fingerprints, names = reference_fingerprints(), reference_names()
        pages = {
            rel: edition(nb, which, str(rel), keep_outputs=True, fingerprints=fingerprints, names=names)
            for rel, nb in copies.items()
        }
        book = stage_book(docs, pages, tmp / "book", mathjax)
        _jupyter_book(book, tmp / "build")
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(tmp / "build" / "html", out)
        shutil.copy2(tmp / "build" / "build.log", out / "_build.log")
    return out / "index.html"
