"""mkdocs hook: pages generated from the repository's own Markdown files.

The README is the home page and ``tests/README.md``, ``design/README.md`` and
``benchmarks/RESULTS.md`` are pages of the site, read at build time so that there is one copy
of each text. Their links into ``docs/`` and to each other are rewritten to the site's pages;
any other relative link is left alone, so ``mkdocs build --strict`` reports it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]

#: site page -> the repository file it is generated from.
PAGES = {
    "index.md": "README.md",
    "design-studies.md": "design/README.md",
    "benchmarks.md": "benchmarks/RESULTS.md",
    "test-references.md": "tests/README.md",
    "contributing.md": "CONTRIBUTING.md",
}
#: link target in the repository (relative to the root) -> the same text in the site.
_TARGETS = {source: page for page, source in PAGES.items()}


def _rewrite(text: str, source: str) -> str:
    base = Path(source).parent

    def link(match: re.Match) -> str:
        target = match.group(2)
        if re.match(r"[a-z]+:|#", target):
            return match.group(0)
        path, _, anchor = target.partition("#")
        resolved = (base / path).as_posix() if str(base) != "." else path
        resolved = re.sub(r"(^|/)[^/]+/\.\./", r"\1", resolved)
        if resolved in _TARGETS:
            new = _TARGETS[resolved]
        elif resolved.startswith("docs/"):
            new = resolved.removeprefix("docs/")
        else:
            return match.group(0)
        return f"{match.group(1)}({new}{'#' + anchor if anchor else ''})"

    return re.sub(r"(\]\s?)\(([^)\s]+)\)", link, text)


def _executed_notebooks(files, folder: Path):
    """Render the notebooks that ``pytest -m slow`` executed instead of running them again.

    ``EFN_DOCS_NOTEBOOKS=DIR`` names the folder where ``tests/test_notebooks.py`` wrote each
    executed notebook (CI: the slow tests run first). Every notebook must be there, with its
    outputs, or the build fails: the site never shows a notebook without its figures.
    """
    if os.environ.get("EFN_DOCS_EXECUTE", "true").lower() != "false":
        raise PluginError(
            "EFN_DOCS_NOTEBOOKS is set: also set EFN_DOCS_EXECUTE=false, or the notebooks run twice"
        )
    for notebook in [f for f in files if f.src_uri.startswith("notebooks/")]:
        if not notebook.src_uri.endswith(".ipynb"):
            continue
        executed = folder / Path(notebook.src_uri).name
        if not executed.is_file():
            raise PluginError(
                f"EFN_DOCS_NOTEBOOKS={folder}: {executed.name} is missing (run "
                f"`EFN_DOCS_NOTEBOOKS={folder} pytest -m slow tests/test_notebooks.py` first)"
            )
        if executed.stat().st_mtime < Path(notebook.abs_src_path).stat().st_mtime:
            raise PluginError(f"{executed} is older than {notebook.src_uri}: execute it again")
        # Whatever wraps the file (mkdocs-jupyter's NotebookFile) reads it from abs_src_path.
        notebook.abs_src_path = str(executed)


def on_files(files, config):
    for page, source in PAGES.items():
        text = (ROOT / source).read_text(encoding="utf-8")
        files.append(File.generated(config, page, content=_rewrite(text, source)))
    folder = os.environ.get("EFN_DOCS_NOTEBOOKS")
    if folder:
        _executed_notebooks(files, Path(folder))
    return files
