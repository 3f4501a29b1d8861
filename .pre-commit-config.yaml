# pre-commit hooks (https://pre-commit.com): `pip install pre-commit && pre-commit install`.
# The same checks scripts/test.sh runs, with the same pinned tool versions as requirements.txt.
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        entry: ruff format
        types_or: [python, pyi]
      - id: ruff-check
        name: ruff check
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        entry: ruff check --fix
        types_or: [python, pyi]
      - id: clang-format
        name: clang-format
        language: python
        additional_dependencies: ["clang-format==23.1.5"]
        entry: clang-format -i
        types_or: [c++, c]
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: trailing-whitespace
        exclude: '\.(bvh|md)$|^tests/fixtures/'
      - id: end-of-file-fixer
        exclude: '^tests/fixtures/|^tests/fuzz/seeds/'
      - id: check-yaml
      - id: check-toml
