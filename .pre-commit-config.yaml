# pre-commit hooks: `pip install -e ".[dev]" && pre-commit install`, then they run on every
# commit (`pre-commit run --all-files` runs them on the whole tree). They use the tools of the
# development environment (language: system), so the versions are those pyproject.toml pins,
# and mypy sees jax, equinox and the other dependencies it checks against.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (efn_jax)
        # The whole package at once ([tool.mypy] in pyproject.toml), not file by file.
        entry: mypy
        language: system
        pass_filenames: false
        files: ^(efn_jax/|pyproject\.toml$)
