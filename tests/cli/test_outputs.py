"""One policy for every command that writes (mrms.results._outputs), end to end.

Refuse an existing output unless ``--overwrite``; with it the old output goes,
all of it; never write over a device node, a FIFO or an input of the command;
never replace a folder that holds none of what the command writes.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from mrms.cli.main import EXIT_ERROR, EXIT_NOT_SYNCHRONIZED, main
from mrms.errors import OutputError
from mrms.results import Result
from mrms.results._outputs import (
    _install,
    check_output_dir,
    check_output_file,
    write_output_dir,
)

FAST = ["--duration", "0.1", "--dt", "0.005", "--quiet"]
#: A 0.1 s run is saved and does not synchronize (issue 14's verdict): exit status 5.
SAVED = EXIT_NOT_SYNCHRONIZED


def _err(capsys) -> str:
    return capsys.readouterr().err


@pytest.fixture()
def run_dir(tmp_path: Path) -> Path:
    out = tmp_path / "case1"
    assert main(["run", "paper-case1", *FAST, "--out", str(out)]) == SAVED
    return out


def test_run_onto_a_run_is_refused_and_overwrite_replaces_all_of_it(run_dir: Path, capsys):
    assert main(["plot", str(run_dir)]) == 0
    assert main(["replay", str(run_dir), "--html", str(run_dir / "replay.html"), "--fps", "5",
                 "--geometry", "collision"]) == 0
    before = (run_dir / "result.npz").read_bytes()
    capsys.readouterr()
    assert main(["run", "paper-case1", *FAST, "--set", "controller.kp=3",
                 "--out", str(run_dir)]) == EXIT_ERROR
    assert _err(capsys) == (f"mrms: error: --out {run_dir} already holds a run; pass "
                            "--overwrite to replace it (everything in the folder goes), or "
                            "choose another path\n")
    assert (run_dir / "result.npz").read_bytes() == before
    assert main(["run", "paper-case1", *FAST, "--set", "controller.kp=3", "--out", str(run_dir),
                 "--overwrite"]) == SAVED
    assert sorted(p.name for p in run_dir.iterdir()) == ["result.npz", "summary.json"]
    assert Result.load(run_dir).metadata["controller"]["kp"] == 3
    assert not [p for p in run_dir.parent.iterdir() if p.name.startswith(".")]  # no leftovers


def test_overwrite_never_replaces_a_folder_that_holds_no_run(tmp_path: Path, capsys):
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("precious")
    assert main(["run", "paper-case1", *FAST, "--out", str(home), "--overwrite"]) == EXIT_ERROR
    assert re.search(r"is a folder that holds no run \(none of result\.npz, summary\.json\); "
                     r"mrms does not replace it, even with --overwrite", _err(capsys))
    assert (home / "thesis.tex").read_text() == "precious"


def test_an_empty_folder_is_a_fine_target(tmp_path: Path):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["run", "paper-case1", *FAST, "--out", str(empty)]) == SAVED
    assert (empty / "result.npz").is_file()


def test_out_is_a_file(tmp_path: Path, capsys):
    target = tmp_path / "taken"
    target.write_text("x")
    assert main(["run", "paper-case1", *FAST, "--out", str(target), "--overwrite"]) == EXIT_ERROR
    assert _err(capsys) == (f"mrms: error: --out {target} is a regular file, not a folder: "
                            "choose another path\n")
    assert target.read_text() == "x"


def test_a_run_folder_holding_the_experiment_file_is_not_replaced(run_dir: Path, capsys):
    exp = run_dir / "exp.toml"
    assert main(["config", "show", "paper-case1"]) == 0
    exp.write_text(capsys.readouterr().out)
    assert main(["run", str(exp), *FAST, "--out", str(run_dir), "--overwrite"]) == EXIT_ERROR
    assert f"holds {exp}, an input of this command" in _err(capsys)
    assert exp.is_file()


def test_plot_refuses_existing_figures_and_overwrite_replaces_the_folder(run_dir: Path, capsys):
    assert main(["plot", str(run_dir)]) == 0
    (run_dir / "plots" / "joints.old.png").write_bytes(b"stale")
    capsys.readouterr()
    assert main(["plot", str(run_dir)]) == EXIT_ERROR
    assert f"--out {run_dir / 'plots'} already holds a set of plots" in _err(capsys)
    assert main(["plot", str(run_dir), "--overwrite", "--format", "svg"]) == 0
    assert sorted(p.suffix for p in (run_dir / "plots").iterdir()) == [".csv", ".md"] + [".svg"] * 6
    # The run folder itself as --out: replacing it would destroy the input.
    assert main(["plot", str(run_dir), "--out", str(run_dir), "--overwrite"]) == EXIT_ERROR
    assert f"holds {run_dir / 'result.npz'}, an input of this command" in _err(capsys)
    assert (run_dir / "result.npz").is_file()


def test_replay_html_policy(run_dir: Path, tmp_path: Path, capsys):
    html = tmp_path / "r.html"
    html.write_text("old")
    args = ["replay", str(run_dir), "--fps", "5", "--geometry", "collision", "--html"]
    assert main([*args, str(html)]) == EXIT_ERROR
    assert f"--html {html} exists; pass --overwrite to replace it" in _err(capsys)
    assert main([*args, str(html), "--overwrite"]) == 0
    assert html.read_text().startswith("<!DOCTYPE html>") or "<html" in html.read_text()
    npz = run_dir / "result.npz"
    assert main([*args, str(npz), "--overwrite"]) == EXIT_ERROR
    assert f"--html {npz} is an input of this command" in _err(capsys)
    assert Result.load(run_dir).q.shape[0] > 0


@pytest.mark.parametrize("argv", [
    ["replay", "{run}", "--html", "{node}", "--overwrite"],
    ["sweep", "paper-case1", "--set", "sim.duration=0.1", "--out", "{node}", "--overwrite"],
    ["scaling", "dof", "--quick", "--dofs", "2", "--out", "{node_dir}", "--overwrite"],
])
@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_outputs_never_go_to_a_device_or_a_fifo(run_dir: Path, tmp_path: Path, capsys, argv,
                                                kind):
    if kind == "device":
        node, node_dir = Path("/dev/null"), tmp_path / "dev"
        node_dir.mkdir()
        (node_dir / "scaling-dof.csv").symlink_to("/dev/null")
        expected = "a character device"
    else:
        node, node_dir = tmp_path / "pipe", tmp_path / "fifos"
        os.mkfifo(node)
        node_dir.mkdir()
        os.mkfifo(node_dir / "scaling-dof.csv")
        expected = r"a FIFO \(named pipe\)"
    argv = [a.format(run=run_dir, node=node, node_dir=node_dir) for a in argv]
    assert main(argv) == EXIT_ERROR
    assert re.search(rf"is {expected}; mrms writes its outputs to regular files only",
                     _err(capsys))
    if kind == "device":
        assert Path("/dev/null").is_char_device()


def test_scaling_refuses_existing_study_files_before_running(tmp_path: Path, capsys):
    (tmp_path / "scaling-dof.md").write_text("an earlier study")
    assert main(["scaling", "dof", "--quick", "--dofs", "2", "--out", str(tmp_path)]) == EXIT_ERROR
    err = _err(capsys)
    assert f"--out {tmp_path / 'scaling-dof.md'} exists; pass --overwrite" in err
    assert "runs of" not in err  # refused before any run started
    assert (tmp_path / "scaling-dof.md").read_text() == "an earlier study"


def test_sweep_out_may_not_be_its_experiment_file(tmp_path: Path, capsys):
    exp = tmp_path / "exp.toml"
    assert main(["config", "show", "paper-case1"]) == 0
    exp.write_text(capsys.readouterr().out)
    assert main(["sweep", str(exp), "--out", str(exp), "--overwrite"]) == EXIT_ERROR
    assert f"--out {exp} is an input of this command" in _err(capsys)
    assert exp.read_text().startswith("#") or "[sim]" in exp.read_text()


# ------------------------------------------------------------- the mechanism
def test_write_output_dir_leaves_the_target_alone_on_failure(tmp_path: Path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "result.npz").write_bytes(b"old")
    with pytest.raises(RuntimeError, match="boom"), \
            write_output_dir(target, overwrite=True, markers=("result.npz",)) as tmp:
        (tmp / "result.npz").write_bytes(b"new")
        raise RuntimeError("boom")
    assert (target / "result.npz").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("exchange", [True, False])
def test_install_replaces_the_old_folder_by_exchange_or_two_renames(tmp_path: Path,
                                                                   monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr("mrms.results._outputs._exchange", lambda a, b: False)
    target, new = tmp_path / "out", tmp_path / ".out.new.tmp"
    (target / "plots").mkdir(parents=True)
    (target / "result.npz").write_bytes(b"old")
    new.mkdir()
    (new / "result.npz").write_bytes(b"new")
    _install(new, target)
    assert sorted(p.name for p in target.iterdir()) == ["result.npz"]
    assert (target / "result.npz").read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_symlinked_target_writes_where_the_link_points(tmp_path: Path):
    real = tmp_path / "real.html"
    real.write_text("old")
    link = tmp_path / "link.html"
    link.symlink_to(real)
    assert check_output_file(link, overwrite=True) == real.resolve()
    with pytest.raises(OutputError, match="exists; pass --overwrite"):
        check_output_file(link, overwrite=False)


def test_a_parent_that_is_a_file_is_named(tmp_path: Path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match=r"--out .*f/sub/out: .*f is a regular file, not a "
                                          r"folder"):
        check_output_dir(tmp_path / "f" / "sub" / "out", overwrite=False, markers=("x",))


def test_rerunning_a_saved_run_into_its_own_folder_is_refused(run_dir: Path, capsys):
    assert main(["run", str(run_dir), *FAST, "--out", str(run_dir), "--overwrite"]) == EXIT_ERROR
    assert f"holds {run_dir / 'result.npz'}, an input of this command" in _err(capsys)
    assert main(["run", str(run_dir), *FAST, "--out", str(run_dir.parent / "again")]) == SAVED
