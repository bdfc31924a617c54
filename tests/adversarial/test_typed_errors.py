"""Hostile inputs that used to end in an internal error (exit 70) get a typed one-line
error (issue 16, item 7): nesting too deep for the parsers (TOML files, ``--set``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from mrms.errors import ConfigError
from mrms.scenarios.experiment import parse_value
from mrms.scenarios.toml_io import load_experiment_text

DEEP = "[" * 200_000 + "]" * 200_000


def test_a_200k_deep_toml_array_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"deep\.toml: arrays or tables nested too deep to "
                       r"read \(an experiment nests at most 12 levels\)"):
        load_experiment_text(f'name = "x"\nseed = {DEEP}\n', source="deep.toml")


def test_a_deep_set_value_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"--set value '\[\[\[.*nested too deep to read"):
        parse_value(DEEP)


def test_cli_deep_toml_and_set_are_one_line(tmp_path: Path) -> None:
    (tmp_path / "deep.toml").write_text(f'name = "x"\nseed = {DEEP}\n')
    deep_set = "seed=" + "[" * 20_000 + "]" * 20_000  # argv has a 128 kB limit per argument
    for argv in (["config", "check", "deep.toml"], ["config", "check", "paper-case1", "--set",
                                                     deep_set]):
        proc = subprocess.run([sys.executable, "-m", "mrms.cli.main", *argv], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "nested too deep to read" in lines[0], proc.stderr
