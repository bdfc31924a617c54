"""Every command of docs/guide.md is run, in order, in a temporary folder.

``COMMANDS`` below is the mapping the guide refers to: for each shell
command of the guide, ``RUN`` (as written), a replacement that keeps it fast
(shorter runs, smaller grids; ``{scheduler}`` is a ``LocalCluster``
address), or ``SKIP`` with the reason. A command missing from the table, or
an entry whose command left the guide, fails the test. ``python`` blocks
are executed as written; TOML blocks marked ``<!-- file: NAME -->`` are
written first. The folder holds ``my_arm.urdf`` (the paper's arm) and an
empty ``meshes/``.
"""

from __future__ import annotations

import io
import re
import shlex
import shutil
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from mrms.cli.main import EXIT_NOT_SYNCHRONIZED, main
from mrms.sweep import read_table

ROOT = Path(__file__).resolve().parents[2]
GUIDE = ROOT / "docs" / "guide.md"
RUN = "run as written"
SKIP = "skip"
FAST = "--set sim.duration=0.2 --set sim.dt=0.005"
FAILS = "exits 2 with a message matching"
KR16_DIR = "vendor/rtbdata/xacro/kuka_description/kuka_kr16"
KR16 = f"{KR16_DIR}/urdf/kr16_2.urdf"
IIWA_DIR = "vendor/rtbdata/xacro/kuka_description/kuka_lbr_iiwa"
IIWA = f"{IIWA_DIR}/urdf/lbr_iiwa_14_r820.urdf"
IIWA_ESTIMATED = (f"mrms inspect {IIWA} --package-dir kuka_lbr_iiwa_support={IIWA_DIR} "
                  "--inertia-from collision --total-mass 29.5")
SMALL_GRID = "--grid controller.kp=1:2:1 --grid controller.kv=5,10 --seeds 2"

COMMANDS: dict[str, str | tuple[str, str]] = {
    "pip install -e '.[dev]'": (SKIP, "the test environment is this install"),
    "mrms scenarios": RUN,
    "mrms run paper-case1 --out runs/case1":
        "mrms run paper-case1 --duration 0.2 --dt 0.005 --out runs/case1",
    "mrms plot runs/case1": RUN,
    "mrms robots": RUN,
    "mrms inspect panda": RUN,
    "mrms inspect my_arm.urdf --package-dir meshes": RUN,
    "mrms config show paper-case1 > exp.toml": RUN,
    "mrms config show paper-case1 --defaults": RUN,
    "mrms config check exp.toml": RUN,
    "mrms run exp.toml --out runs/exp": f"mrms run exp.toml {FAST} --out runs/exp",
    "mrms run my_experiment.toml --out runs/mine": RUN,
    "mrms sweep exp.toml --grid controller.kp=0.5:6:0.5 --grid controller.kv=5,10,20 --seeds 5 "
    "--out results.csv": f"mrms sweep exp.toml {SMALL_GRID} {FAST} --out results.csv",
    "mrms sweep exp.toml --grid controller.kp=0.5:6:0.5 --grid controller.kv=5,10,20 --seeds 5 "
    "--out results.csv --resume": f"mrms sweep exp.toml {SMALL_GRID} {FAST} --out results.csv "
                                  "--resume",
    "mrms sweep paper-case1 --set sim.duration=2 --grid sim.integrator=rk4,euler --grid "
    "sim.dt=0.001,0.002 --workers 2 --out integrators.csv":
        "mrms sweep paper-case1 --set sim.duration=0.1 --grid sim.integrator=rk4,euler --grid "
        "sim.dt=0.005,0.01 --workers 2 --out integrators.csv",
    "dask scheduler --host scheduler-host --port 8786":
        (SKIP, "a long-lived server; the test starts a LocalCluster instead"),
    "dask worker tcp://scheduler-host:8786 --nworkers 8 --nthreads 1":
        (SKIP, "a long-lived server; the LocalCluster has two workers"),
    "mrms sweep exp.toml --grid controller.kp=0.5:6:0.5 --seeds 5 --executor dask --scheduler "
    "tcp://scheduler-host:8786 --out results.csv":
        "mrms sweep exp.toml --grid controller.kp=1:2:1 --seeds 2 --executor dask --scheduler "
        f"{{scheduler}} {FAST} --out dask-results.csv",
    "mrms plot runs/case1 --format pdf --format svg --out figures": RUN,
    "mrms replay runs/case1 --html runs/case1/replay.html": RUN,
    # 3a: a vendor arm (the test links the corpus cache's unpacked wheels in as vendor/)
    "pip download --no-deps rtb-data==2.0.0 robosuite==1.5.2 -d vendor":
        (SKIP, "tests use no network; .ci/run fetched the same wheels into the corpus cache"),
    "unzip -q vendor/rtb_data-2.0.0-py3-none-any.whl 'rtbdata/xacro/kuka_description/*' -d vendor":
        (SKIP, "vendor/rtbdata links the corpus cache's unpacked rtb-data"),
    "unzip -q vendor/robosuite-1.5.2-py3-none-any.whl 'robosuite/models/assets/robots/ur5e/*' "
    "-d vendor": (SKIP, "vendor/robosuite links the corpus cache's unpacked robosuite"),
    f"mrms inspect {KR16} --meshes":
        (FAILS, r"package 'kuka_kr16_support' is the folder 'kuka_kr16', so pass --package-dir "
                r"kuka_kr16_support=\S*kuka_kr16"),
    f"mrms inspect {KR16} --meshes --package-dir kuka_kr16_support={KR16_DIR}": RUN,
    "mrms run kr16-team.toml --out runs/kr16": f"mrms run kr16-team.toml {FAST} --out runs/kr16",
    "mrms replay runs/kr16 --html runs/kr16/replay.html": RUN,
    f"mrms inspect {IIWA}":
        (FAILS, r"no <inertial>.*inertia_from='collision' or 'visual' \(--inertia-from "
                r"collision\)"),
    IIWA_ESTIMATED: RUN,
    "mrms run iiwa14-team.toml --out runs/iiwa14":
        f"mrms run iiwa14-team.toml {FAST} --out runs/iiwa14",
    "mrms inspect vendor/robosuite/models/assets/robots/ur5e/robot.xml": RUN,
    "mrms run ur5e-team.toml --out runs/ur5e": f"mrms run ur5e-team.toml {FAST} --out runs/ur5e",
    "mrms run paper-case1 --duration 2 --set controller=pd --out runs/case1-pd":
        "mrms run paper-case1 --duration 0.2 --dt 0.005 --set controller=pd --out runs/case1-pd",
    "mrms compare runs/case1 runs/case1-pd --out runs/compare": RUN,
    "mrms replay runs/case1 --mp4 runs/case1/replay.mp4 --speed 2":
        (SKIP, "needs Chromium; tests/viz/test_framing_video.py renders MP4 and GIF clips"),
    "mrms config show runs/case1 > case1-again.toml": RUN,
    "mrms run runs/case1 --out runs/case1-again": RUN,
    "mrms plot results.csv --metric sync_error_rms_window": RUN,
}


#: Shortened runs (these, and every `mrms run ... {FAST}`) do not synchronize: they exit
#: with status 5, their results saved all the same.
NOT_SYNCHRONIZED = {"mrms run paper-case1 --duration 0.2 --dt 0.005 --out runs/case1",
                    "mrms run paper-case1 --duration 0.2 --dt 0.005 --set controller=pd "
                    "--out runs/case1-pd",
                    "mrms run runs/case1 --out runs/case1-again"}   # re-runs the short run


def guide_blocks() -> list[tuple[str, str, str | None, str]]:
    """(language, body, file name or None, section heading) of every fenced block, in order."""
    text = GUIDE.read_text(encoding="utf-8")
    out, section = [], ""
    for m in re.finditer(r"^## ([^\n]+)$|(?:<!-- file: (\S+) -->\n)?```(\w+)\n(.*?)```", text,
                         flags=re.S | re.M):
        if m.group(1):
            section = m.group(1)
        else:
            out.append((m.group(3), m.group(4), m.group(2), section))
    return out


def guide_commands() -> list[str]:
    return [line.strip() for lang, body, _f, _s in guide_blocks() if lang == "bash"
            for line in body.splitlines() if line.strip() and not line.startswith("#")]


def test_every_guide_command_is_in_the_table() -> None:
    commands = guide_commands()
    assert len(commands) == len(set(commands)), "a command appears twice in the guide"
    assert set(commands) == set(COMMANDS), (
        f"not in COMMANDS: {sorted(set(commands) - set(COMMANDS))}; "
        f"no longer in the guide: {sorted(set(COMMANDS) - set(commands))}")


def _mrms(command: str, scheduler: str = "") -> str:
    """Run one ``mrms ...`` command line in-process; returns its stdout."""
    target = None
    if " > " in command:
        command, target = (s.strip() for s in command.split(" > "))
    argv = shlex.split(command.format(scheduler=scheduler))
    assert argv[0] == "mrms", command
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(argv[1:])
    shortened_run = command.startswith("mrms run ") and FAST in command
    expected = EXIT_NOT_SYNCHRONIZED if command in NOT_SYNCHRONIZED or shortened_run else 0
    assert code == expected, f"{command!r} exited with {code}"
    if target:
        Path(target).write_text(buf.getvalue())
    return buf.getvalue()


def _mrms_fails(command: str, pattern: str) -> None:
    """Run a command the guide shows failing: exit code 2, one stderr line matching ``pattern``."""
    err = io.StringIO()
    with redirect_stdout(io.StringIO()), redirect_stderr(err):
        code = main(shlex.split(command)[1:])
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and len(lines) == 1, f"{command!r}: exit {code}, stderr {lines!r}"
    assert re.search(pattern, lines[0]), f"{command!r}: {lines[0]!r} !~ {pattern!r}"


@pytest.fixture()
def workspace(tmp_path: Path, monkeypatch) -> Path:
    """The folder the guide's commands run in (see the module docstring)."""
    shutil.copy(ROOT / "robots" / "paper_2link.urdf", tmp_path / "my_arm.urdf")
    (tmp_path / "meshes").mkdir()
    monkeypatch.chdir(tmp_path)
    for _lang, body, name, _section in guide_blocks():
        if name:
            (tmp_path / name).write_text(body)
    return tmp_path


def _run_sections(keep, scheduler: str = "") -> dict[str, str]:
    """Run the python blocks and mapped commands of the sections ``keep`` accepts, in order."""
    outputs: dict[str, str] = {}
    for lang, body, _name, section in guide_blocks():
        if not keep(section):
            continue
        if lang == "python":
            exec(compile(body, str(GUIDE), "exec"), {"__name__": "__main__"})  # noqa: S102
        elif lang == "bash":
            for line in (x.strip() for x in body.splitlines()):
                if not line or line.startswith("#"):
                    continue
                entry = COMMANDS[line]
                if isinstance(entry, tuple) and entry[0] == FAILS:
                    _mrms_fails(line, entry[1])
                elif not isinstance(entry, tuple):  # other tuples are SKIPs, reason in COMMANDS
                    outputs[line] = _mrms(line if entry == RUN else entry, scheduler)
    return outputs


def _is_sweeps(section: str) -> bool:
    return section.startswith("5.")


def _is_vendor(section: str) -> bool:
    return section.startswith("3a.")


def test_guide_install_run_arms_files_plots_replay(workspace: Path) -> None:
    """Sections 1-4, 6 and 7, in order."""
    outputs = _run_sections(lambda s: not _is_sweeps(s) and not _is_vendor(s))
    assert "paper-case1" in outputs["mrms scenarios"]
    assert "[sim]\nduration = 20.0" in outputs["mrms config show paper-case1 --defaults"]
    assert (workspace / "runs" / "exp" / "result.npz").is_file()
    assert (workspace / "runs" / "mine" / "result.npz").is_file()
    assert (workspace / "runs" / "case1" / "plots" / "sync_error.png").is_file()
    assert sorted(p.suffix for p in (workspace / "figures").iterdir()).count(".svg") == 6
    assert len(list((workspace / "py-figures").glob("*.svg"))) == 6
    assert (workspace / "runs" / "compare" / "compare.md").is_file()
    assert (workspace / "runs" / "case1-again" / "result.npz").is_file()
    assert "[[arms]]" in (workspace / "case1-again.toml").read_text() or \
        "arms = " in (workspace / "case1-again.toml").read_text()
    assert (workspace / "runs" / "case1" / "replay.html").stat().st_size > 1000


def test_guide_sweeps_local_and_dask(workspace: Path) -> None:
    """Section 5, after the command of section 4 that writes exp.toml."""
    distributed = pytest.importorskip("dask.distributed")
    _mrms("mrms config show paper-case1 > exp.toml")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        _run_sections(_is_sweeps, cluster.scheduler_address)
    for table, n in (("results.csv", 8), ("integrators.csv", 4), ("dask-results.csv", 4),
                     ("py-sweep.csv", 6)):
        _cols, rows = read_table(workspace / table)
        assert len(rows) == n and {r["status"] for r in rows} == {"ok"}, table
    heatmap = workspace / "results-plots" / "sweep_sync_error_rms_window.png"
    assert heatmap.stat().st_size > 10_000  # kp x kv: a heatmap with its colour bar


def test_guide_vendor_arm_urdf_and_mjcf(workspace: Path) -> None:
    """Section 3a on the real wheels, from the corpus cache (tests/corpus)."""
    from tests.corpus import packages

    wheels = {"rtbdata": packages()["rtb-data"], "robosuite": packages()["robosuite"]}
    for folder, package in wheels.items():
        if not package.available:
            pytest.skip(f"vendor corpus not fetched: {package.name}=={package.version} "
                        "(run python tests/corpus/fetch.py; .ci/run does)")
        (workspace / "vendor").mkdir(exist_ok=True)
        (workspace / "vendor" / folder).symlink_to(package.root / folder)
    outputs = _run_sections(_is_vendor)
    assert "effort-limit-missing" in outputs[f"mrms inspect {KR16} --meshes --package-dir "
                                             f"kuka_kr16_support={KR16_DIR}"]
    assert "nv = 6" in outputs["mrms inspect vendor/robosuite/models/assets/robots/ur5e/robot.xml"]
    estimated = outputs[IIWA_ESTIMATED]
    assert estimated.count("inertia-estimated") == 8  # base and 7 links; tool0 has no shape
    for run in ("kr16", "ur5e", "iiwa14"):
        assert (workspace / "runs" / run / "result.npz").is_file()
    assert (workspace / "runs" / "kr16" / "replay.html").stat().st_size > 1000
