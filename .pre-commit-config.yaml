# Local hooks with the tools in .venv (deploy/setup.sh installs them): works offline. Install with
# `.venv/bin/pre-commit install`; run all with `.venv/bin/pre-commit run --all-files`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check wayfinder services tests bench
        language: system
        pass_filenames: false
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check wayfinder services tests bench
        language: system
        pass_filenames: false
        types: [python]
      - id: mypy
        name: mypy (pyproject.toml [tool.mypy])
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types_or: [python, pyi, toml]
      - id: generated-code
        name: wayfinder/msgs matches proto/
        entry: .venv/bin/wayfinder gen-proto --check
        language: system
        pass_filenames: false
        files: ^(proto/|wayfinder/msgs/|constraints\.txt$)
