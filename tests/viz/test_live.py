"""The live view: a throttled simulator observer that draws in the background."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from mrms.errors import ConfigError
from mrms.robots import load_arm
from mrms.scenarios.build import build_simulator
from mrms.scenarios.builtin import get_scenario
from mrms.viz import LiveView
from tests.viz._helpers import FLOAT32_ATOL, gone, listening_addresses


class _Clock:
    """A wall clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def perf_counter(self) -> float:
        return self.now


def test_observer_draws_at_most_fps_frames_per_wall_clock_second(monkeypatch):
    import mrms.viz.live as live

    arm = load_arm("paper-2link")
    with LiveView([arm, arm], fps=8, trails=False) as view:
        clock = _Clock()
        monkeypatch.setattr(live, "time", clock)
        q = np.stack([arm.q_home, arm.q_home])
        accepted = 0
        dt = 1.0 / 128  # binary fractions: exact clock arithmetic
        for step in range(200):  # 200 samples, 128 per wall-clock second
            clock.now = 100.0 + dt * step
            before = view._last_accept
            view(dt * step, q)
            accepted += view._last_accept != before
        monkeypatch.undo()
        view.flush()
        assert view.calls == 200
        assert accepted == len(range(0, 200, 16))  # one every 1/8 s = 16 samples
        assert 1 <= view.frames_drawn <= accepted  # newest-wins: never more than accepted


def test_live_view_of_a_run_shows_its_last_drawn_sample():
    exp = get_scenario("paper-case1").with_overrides(["sim.duration=0.3"])
    sim = build_simulator(exp, progress=False)
    seen = []
    with LiveView.attach(sim, fps=1000, trails=True) as view:
        assert sim.observer is view
        for ip, _ in listening_addresses(view.server.pid):
            assert ip == "127.0.0.1"
        original = view.scene.display

        def spy(q_all):
            seen.append(np.array(q_all))
            original(q_all)

        view.scene.display = spy
        result = sim.run()
        view.flush()
        assert view.calls == result.t.size and view.frames_drawn == len(seen) >= 1
        assert view.error is None
        # the recorded scene holds the last drawn configuration of follower 2
        arm = sim.team.followers[1]
        root = view.scene.roots[2]
        state = {umsgpack.unpackb(c)["path"]: umsgpack.unpackb(c)
                 for c in view._recorder.commands()}
        geom = arm.geometry("visual")
        data, gdata = arm.model.createData(), geom.createData()
        pin.forwardKinematics(arm.model, data, seen[-1][2])
        pin.updateGeometryPlacements(arm.model, data, geom, gdata)
        for obj, M in zip(geom.geometryObjects, gdata.oMg, strict=True):
            matrix = state[f"/meshcat/{root}/visuals/{obj.name}"]["matrix"]
            np.testing.assert_allclose(np.reshape(matrix, (4, 4)).T, M.homogeneous,
                                       atol=FLOAT32_ATOL)
        view.show_result(result, fps=10)
        assert "set_animation" in umsgpack.unpackb(view._recorder.commands()[-1])["type"]
        assert "mrms live view" in view.html()
        pid = view.server.pid
    assert gone(pid)


def test_a_dead_server_stops_drawing_but_not_the_run():
    exp = get_scenario("paper-case1").with_overrides(["sim.duration=0.2"])
    sim = build_simulator(exp, progress=False)
    view = LiveView.attach(sim, fps=1000)
    view.server.close()
    result = sim.run()  # must not raise
    view.flush()
    assert result.t.size == view.calls
    assert view.error is not None
    view.close()


def test_bad_fps_is_refused():
    arm = load_arm("paper-2link")
    with pytest.raises(ConfigError, match="live view fps must be a finite number > 0"):
        LiveView([arm, arm], fps=0)
