"""The public surface: one namespace, documented, and enough for every user-facing file.

References: the API reference pages (``docs/api/*.md``, rendered by mkdocstrings from the
docstrings) and the files a user reads or runs — notebooks, benchmarks, README, design studies,
the documentation pages and the docstring examples. None of them may need a private module
(``efn_jax._name``): what they use must be importable from ``efn_jax`` itself.
"""

import ast
import json
import re
import types
from pathlib import Path

import efn_jax as ej

ROOT = Path(__file__).resolve().parents[1]
# ``efn_jax._name``, ``from efn_jax import _name`` (also inside a list of names) and ``ej._name``
PRIVATE = re.compile(
    r"\befn_jax\._[A-Za-z]\w*|\bfrom efn_jax import [^\n]*?\b_[A-Za-z]\w*|\bej\._[A-Za-z]\w*"
)


def _public_names():
    helpers = {"importlib", "TYPE_CHECKING"}
    return sorted(
        name
        for name in dir(ej)
        if not name.startswith("_")
        and name not in helpers
        and not isinstance(getattr(ej, name), types.ModuleType)
    )


def test_every_public_name_is_in_the_api_reference():
    pages = "".join(path.read_text() for path in sorted((ROOT / "docs" / "api").glob("*.md")))
    documented = set(re.findall(r"^::: efn_jax\.(\w+)\s*$", pages, re.M))
    names = _public_names()
    assert len(names) > 100  # the namespace was read (not an empty dir())
    assert [n for n in names if n not in documented] == []
    # and nothing documented that does not exist
    assert sorted(documented - set(names)) == []


def test_lazy_names_resolve_and_are_declared_for_type_checkers():
    # ``efn_jax.__getattr__`` imports these on first use; the ``TYPE_CHECKING`` block is what a
    # type checker or an IDE sees instead. The two lists must agree.
    source = (ROOT / "efn_jax" / "__init__.py").read_text()
    tree = ast.parse(source)
    declared = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for statement in node.body:
                declared |= {alias.asname or alias.name for alias in statement.names}
    assert declared == set(ej._LAZY)
    for name, module in ej._LAZY.items():
        value = getattr(ej, name)
        assert value is getattr(__import__(f"efn_jax{module}", fromlist=[name]), name)


def _user_facing_texts():
    """(file, text) for every user-facing file: code of notebooks, whole text otherwise."""
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        cells = json.loads(path.read_text())["cells"]
        yield path, "\n".join("".join(c["source"]) for c in cells)
    patterns = ["benchmarks/*.py", "design/*.py", "design/*.md", "docs/*.md", "docs/api/*.md"]
    for pattern in patterns:
        for path in sorted(ROOT.glob(pattern)):
            yield path, path.read_text()
    # (CHANGELOG.md may name past internals: it is a record, not instructions.)
    yield ROOT / "README.md", (ROOT / "README.md").read_text()
    for path in sorted((ROOT / "efn_jax").glob("*.py")):
        examples = [
            line for line in path.read_text().splitlines() if line.strip().startswith(">>>")
        ]
        yield path, "\n".join(examples)


def test_no_user_facing_file_needs_a_private_name():
    found = {
        str(path.relative_to(ROOT)): sorted(set(PRIVATE.findall(text)))
        for path, text in _user_facing_texts()
        if PRIVATE.search(text)
    }
    assert found == {}


def test_the_private_name_pattern_catches_what_it_should():
    # the test above must be able to fail: its pattern matches imports, attribute paths and
    # doctest lines, and not public names or other packages
    for text in (
        "from efn_jax._solvers._frf import _frf",
        "import efn_jax._core._pressure as p",
        ">>> efn_jax._design._optimise.design(...)",
        "see `efn_jax._budget`",
        "from efn_jax import _plot",
        "from efn_jax import fit, _design as d",
        "ej._sharding.sweep",
    ):
        assert PRIVATE.search(text), text
    for text in (
        "import efn_jax as ej",
        "ej.sweep(fn, batch)",
        "my_efn_jax._x",
        "efn_jax.Model",
        "from efn_jax import fit, read_data",
        "obj._x",
    ):
        assert not PRIVATE.search(text), text


def test_no_docstring_or_page_points_to_a_file_outside_the_repository():
    # DESIGN.md is the founders' brief, not part of the repository: the docstrings and pages
    # refer to docs/physics.md and the module docstrings instead.
    offenders = [
        str(path.relative_to(ROOT))
        for pattern in ("efn_jax/*.py", "docs/*.md", "docs/api/*.md", "README.md")
        for path in sorted(ROOT.glob(pattern))
        if "DESIGN.md" in path.read_text()
    ]
    assert offenders == []
