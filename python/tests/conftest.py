"""Shared fixtures: the `omnikeeper` binary (the reference the package must
match) and the GPU adapter.

GPU tests skip where no adapter exists, unless OMNI_KEEPER_REQUIRE_GPU=1 (as
in CI), where a missing adapter fails them, as in the Rust tests. The binary
is `$OMNIKEEPER_BIN`, else the repository's `target/{release,debug}/omnikeeper`
(`cargo test` builds the debug one); without it the CLI comparisons skip,
unless OMNI_KEEPER_REQUIRE_GPU=1.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures"
REQUIRED = os.environ.get("OMNI_KEEPER_REQUIRE_GPU") == "1"


def _missing(what: str) -> None:
    if REQUIRED:
        pytest.fail(f"{what} (OMNI_KEEPER_REQUIRE_GPU=1)")
    pytest.skip(what)


@pytest.fixture(scope="session")
def gpu() -> dict:
    import omni_keeper

    try:
        return omni_keeper.adapter()
    except RuntimeError as e:
        _missing(f"no GPU adapter: {e}")


@pytest.fixture(scope="session")
def cli() -> "Cli":
    env = os.environ.get("OMNIKEEPER_BIN")
    candidates = [Path(env)] if env else [REPO / "target" / p / "omnikeeper" for p in ("release", "debug")]
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return Cli(c)
    _missing(f"no omnikeeper binary at {', '.join(map(str, candidates))} (run cargo build or set OMNIKEEPER_BIN)")


class Cli:
    """Runs the `omnikeeper` binary."""

    def __init__(self, path: Path):
        self.path = path

    def run(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.path), *map(str, args)], capture_output=True, text=True, timeout=600)

    def ok(self, *args: str) -> str:
        p = self.run(*args)
        assert p.returncode == 0, f"omnikeeper {' '.join(map(str, args))} failed: {p.stderr}"
        return p.stdout

    def error(self, *args: str) -> str:
        """The one-line message of a failing command (after `error: `)."""
        p = self.run(*args)
        assert p.returncode != 0, f"omnikeeper {' '.join(map(str, args))} succeeded"
        line = p.stderr.strip().splitlines()[-1]
        assert line.startswith("omnikeeper: error: "), line
        return line[len("omnikeeper: error: "):]
