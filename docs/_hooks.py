"""mkdocs hook: pages generated from the repository's own Markdown files.

The README is the home page and ``tests/README.md``, ``design/README.md`` and
``benchmarks/RESULTS.md`` are pages of the site, read at build time so that there is one copy
of each text. Their links into ``docs/`` and to each other are rewritten to the site's pages;
any other relative link is left alone, so ``mkdocs build --strict`` reports it.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]

#: site page -> the repository file it is generated from.
PAGES = {
    "index.md": "README.md",
    "design-studies.md": "design/README.md",
    "benchmarks.md": "benchmarks/RESULTS.md",
    "test-references.md": "tests/README.md",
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


def on_files(files, config):
    for page, source in PAGES.items():
        text = (ROOT / source).read_text(encoding="utf-8")
        files.append(File.generated(config, page, content=_rewrite(text, source)))
    return files
