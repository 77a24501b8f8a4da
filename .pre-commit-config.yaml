# The checks .ci/run makes, before each commit: lint, format, type check. They run the tools
# installed with the dev extra (`pip install -e ".[dev]"`); nothing is downloaded.
# Enable once per checkout with `pre-commit install`; `pre-commit run --all-files` runs them all.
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
        name: mypy
        # the whole package, as [tool.mypy] in pyproject.toml says, not only the changed files
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
