"""Outputs onto hostile targets (issue 16, items 2 and 7): device nodes, inputs of the
run reached through symlinks, folders, read-only and full disks.

Every case is exit status 2 with one line on stderr naming the target the user
gave (never a hidden temporary file, never an internal error), the target is
left as it was, and no temporary file stays behind. The disks are small tmpfs
mounts (root with CAP_SYS_ADMIN); where mounting is not allowed those cases skip.
"""

from __future__ import annotations

import os
import stat
import subprocess
from pathlib import Path

import pytest

from tests.adversarial._cli import one_line_exit_2, run_mrms

COMMANDS = {
    "run": lambda run, d: ["run", "paper-case1", "--set", "sim.duration=0.2", "--quiet",
                           "--out", str(d / "run")],
    "plot": lambda run, d: ["plot", str(run), "--out", str(d / "plots")],
    "replay": lambda run, d: ["replay", str(run), "--html", str(d / "r.html")],
    "sweep": lambda run, d: ["sweep", "paper-case1", "--set", "sim.duration=0.1", "--quiet",
                             "--workers", "1", "--out", str(d / "s.csv")],
}


_mrms = run_mrms


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hostile") / "run"
    proc = _mrms("run", "paper-case1", "--set", "sim.duration=0.5", "--quiet", "--out", str(out))
    # A 0.5 s run is saved but has not synchronized yet: exit 5 (EXIT_NOT_SYNCHRONIZED).
    assert proc.returncode == 5, proc.stderr
    assert (out / "result.npz").is_file() and (out / "summary.json").is_file()
    return out


def _mount(folder: Path, options: str) -> None:
    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        folder.rmdir()
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip() or proc.returncode}); "
                    "needs root with CAP_SYS_ADMIN")


@pytest.fixture(params=["full", "read-only"])
def disk(request, tmp_path: Path):
    folder = tmp_path / request.param
    if request.param == "full":
        _mount(folder, "size=64k")
        (folder / "filler").write_bytes(b"\0" * 60 * 1024)  # a few kB left: runs do not fit
        reason = "No space left on device (free some space or choose another disk)"
    else:
        _mount(folder, "ro,size=64k")
        reason = "Read-only file system (choose a writable folder)"
    try:
        yield folder, reason
    finally:
        subprocess.run(["umount", str(folder)], check=False)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_full_and_read_only_disks_are_one_line_naming_the_output(run: Path, disk,
                                                                  command: str) -> None:
    folder, reason = disk
    before = sorted(p.name for p in folder.iterdir())
    argv = COMMANDS[command](run, folder)
    proc = _mrms(*argv)
    if command == "sweep" and folder.name == "full" and proc.returncode == 0:
        pytest.fail("the sweep's table fitted in the space left; shrink it")  # pragma: no cover
    line = one_line_exit_2(proc)
    target = argv[-1]
    assert target in line and reason in line, line
    assert ".tmp" not in line
    left = sorted(p.name for p in folder.iterdir())
    assert not [n for n in left if n.endswith(".tmp")], left  # no temporary file stays
    if command != "sweep":  # a sweep keeps the rows it wrote, for --resume
        assert left == before


@pytest.mark.parametrize("command", ["run", "plot", "replay", "sweep"])
@pytest.mark.parametrize("overwrite", [False, True])
def test_dev_full_is_never_replaced(run: Path, tmp_path: Path, command: str,
                                    overwrite: bool) -> None:
    argv = COMMANDS[command](run, tmp_path)
    argv[-1] = "/dev/full"
    line = one_line_exit_2(_mrms(*argv, *(["--overwrite"] if overwrite else [])))
    assert "/dev/full is a character device" in line
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_inputs_of_the_run_are_never_outputs(run: Path, tmp_path: Path) -> None:
    link = tmp_path / "innocent.html"
    link.symlink_to(run / "result.npz")
    data = (run / "result.npz").read_bytes()
    for target in (link, run / "result.npz", run / "summary.json"):
        for extra in ([], ["--overwrite"]):
            line = one_line_exit_2(_mrms("replay", str(run), "--html", str(target), *extra))
            assert "is an input of this command" in line or "exists" in line, line
    for extra in ([], ["--overwrite"]):
        line = one_line_exit_2(_mrms("replay", str(run), "--html", str(run), *extra))
        assert "is a folder" in line
    assert (run / "result.npz").read_bytes() == data and link.is_symlink()


def test_a_file_the_system_will_not_replace_is_one_line(run: Path) -> None:
    """/proc/self/status is a regular file whose folder takes no new files."""
    line = one_line_exit_2(_mrms("replay", str(run), "--html", "/proc/self/status",
                                  "--overwrite"))
    assert "/status: No such file or directory" in line and ".tmp" not in line
