"""Repository-wide pytest configuration."""

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent


@pytest.fixture(autouse=True)
def _lint_from_repo_root(request, monkeypatch):
    """
    Run the ament linter tests from the repository top.

    ament_flake8 and ament_pep257 lint the current working directory, so a
    linter test must not depend on where pytest was started from.
    """
    if request.node.get_closest_marker('linter') is not None:
        monkeypatch.chdir(REPO_ROOT)
