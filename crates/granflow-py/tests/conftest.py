"""Shared fixtures: the repository root and the command-line tool the package is checked against."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Runs the `granflow` binary (GRANFLOW_BIN, or target/release/granflow built by
    `cargo build --release`) and returns its stdout; fails on a non-zero exit."""
    binary = os.environ.get("GRANFLOW_BIN", str(ROOT / "target" / "release" / "granflow"))
    if not os.path.exists(binary):
        pytest.fail(f"{binary} not found: run `cargo build --release` first (or set GRANFLOW_BIN)")

    def run(*args: str) -> str:
        out = subprocess.run([binary, *args], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return out.stdout

    return run
