"""Generated serial chains build in Pinocchio and have consistent dynamics."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ConfigError
from mrms.robots.chain import MAX_LINKS, chain_urdf, parse_chain_name

# Named tolerances.
DYN_REL_TOL = 1e-9  # RNEA(ABA(tau)) vs tau, ABA vs M^-1 (tau - h), relative
GEOM_ATOL = 1e-12
N_SAMPLE = (1, 2, 3, 7, 16, 32, 64)
N_STATES = 5
SEED = 7


def _build(n: int, planar: bool) -> pin.Model:
    return pin.buildModelFromXML(chain_urdf(n, planar=planar))


def _mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    m = pin.crba(model, data, q).copy()
    return np.triu(m) + np.triu(m, 1).T


def _rel(actual: np.ndarray, expected: np.ndarray) -> float:
    return float(np.linalg.norm(actual - expected) / max(np.linalg.norm(expected), 1e-12))


@pytest.mark.parametrize("planar", [False, True], ids=["spatial", "planar"])
@pytest.mark.parametrize("n", N_SAMPLE)
def test_builds_with_n_dof(n: int, planar: bool) -> None:
    model = _build(n, planar)
    assert model.nq == model.nv == n
    assert [model.names[i] for i in range(1, model.njoints)] == [
        f"joint{i}" for i in range(1, n + 1)
    ]
    for frame in ["base_link", "tool0", *(f"link{i}" for i in range(1, n + 1))]:
        assert model.existFrame(frame), frame
    np.testing.assert_allclose(model.lowerPositionLimit, -np.pi)
    np.testing.assert_allclose(model.upperPositionLimit, np.pi)
    np.testing.assert_allclose(model.velocityLimit, 3.0)
    assert np.all(model.effortLimit > 0.0)
    assert np.all(np.diff(model.effortLimit) < 0.0)  # outer joints carry less
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        assert inertia.mass > 0.0
        a, b, c = np.linalg.eigvalsh(inertia.inertia)
        assert a > 0.0 and a + b >= c


@pytest.mark.parametrize("planar", [False, True], ids=["spatial", "planar"])
@pytest.mark.parametrize("n", N_SAMPLE)
def test_default_scaling_keeps_reach_and_mass(n: int, planar: bool) -> None:
    model = _build(n, planar)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(n))
    tip = data.oMf[model.getFrameId("tool0")].translation
    expected = [1.0, 0.0, 0.0] if planar else [0.0, 0.0, 1.0]
    np.testing.assert_allclose(tip, expected, atol=GEOM_ATOL)
    total_mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert total_mass == pytest.approx(10.0, rel=1e-12)


@pytest.mark.parametrize("planar", [False, True], ids=["spatial", "planar"])
@pytest.mark.parametrize("n", N_SAMPLE)
def test_mass_matrix_pd_and_rnea_inverts_aba(n: int, planar: bool) -> None:
    model = _build(n, planar)
    data = model.createData()
    rng = np.random.default_rng(SEED + n)
    for _ in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        tau = rng.uniform(-1.0, 1.0, n) * model.effortLimit
        np.linalg.cholesky(_mass_matrix(model, data, q))  # raises if not PD
        ddq = pin.aba(model, data, q, dq, tau).copy()
        assert _rel(pin.rnea(model, data, q, dq, ddq), tau) < DYN_REL_TOL


@pytest.mark.parametrize("planar", [False, True], ids=["spatial", "planar"])
def test_aba_equals_inverse_mass_times_bias(planar: bool) -> None:
    n = 8
    model = _build(n, planar)
    data = model.createData()
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        tau = rng.uniform(-1.0, 1.0, n) * model.effortLimit
        m = _mass_matrix(model, data, q)
        h = pin.nonLinearEffects(model, data, q, dq).copy()
        expected = np.linalg.solve(m, tau - h)
        assert _rel(pin.aba(model, data, q, dq, tau), expected) < DYN_REL_TOL


def test_planar_chain_stays_in_plane() -> None:
    n = 2
    model = _build(n, planar=True)
    data = model.createData()
    rng = np.random.default_rng(SEED)
    tool = model.getFrameId("tool0")
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        # every joint axis, in the world frame, is the horizontal y axis
        jac = pin.computeJointJacobians(model, data, q)
        np.testing.assert_allclose(jac[3:, :], np.tile([[0.0], [-1.0], [0.0]], n), atol=GEOM_ATOL)
        pin.forwardKinematics(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        assert abs(data.oMf[tool].translation[1]) < GEOM_ATOL
        v = pin.getFrameVelocity(model, data, tool, pin.LOCAL_WORLD_ALIGNED)
        assert abs(v.linear[1]) < GEOM_ATOL
        np.testing.assert_allclose(v.angular[[0, 2]], 0.0, atol=GEOM_ATOL)


def test_spatial_chain_axes_not_all_parallel() -> None:
    root = ET.fromstring(chain_urdf(7))
    axes = [j.find("axis").get("xyz") for j in root.iter("joint") if j.get("type") == "revolute"]
    assert axes == ["0 0 1", "0 1 0", "1 0 0", "0 0 1", "0 1 0", "1 0 0", "0 0 1"]
    assert all(a != b for a, b in zip(axes, axes[1:], strict=False))


def test_explicit_parameters_and_name() -> None:
    text = chain_urdf(3, link_length=0.5, link_mass=2.0, name="my <arm>")
    root = ET.fromstring(text)
    assert root.get("name") == "my <arm>"
    model = pin.buildModelFromXML(text)
    assert all(model.inertias[i].mass == 2.0 for i in range(1, 4))
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(3))
    np.testing.assert_allclose(
        data.oMf[model.getFrameId("tool0")].translation, [0.0, 0.0, 1.5], atol=GEOM_ATOL
    )
    assert ET.fromstring(chain_urdf(4, planar=True)).get("name") == "chain-4-planar"
    assert ET.fromstring(chain_urdf(4)).get("name") == "chain-4"


@pytest.mark.parametrize("bad", [0, -3, MAX_LINKS + 1, 3.0, 2.5, True, "4", None])
def test_bad_n_links(bad: object) -> None:
    with pytest.raises(ConfigError, match=r"chain length must be an integer in \[1, 64\], got"):
        chain_urdf(bad)  # type: ignore[arg-type]


def test_bad_n_links_message_names_value() -> None:
    with pytest.raises(ConfigError, match=r"^chain length must be an integer in \[1, 64\], got 0$"):
        chain_urdf(0)


def test_numpy_integer_accepted() -> None:
    assert pin.buildModelFromXML(chain_urdf(np.int64(5))).nq == 5


@pytest.mark.parametrize(("key", "unit"), [("link_length", "m"), ("link_mass", "kg")])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "1.0", True])
def test_bad_length_or_mass(key: str, unit: str, bad: object) -> None:
    with pytest.raises(ConfigError, match=rf"{key} must be a finite number > 0 \[{unit}\], got"):
        chain_urdf(3, **{key: bad})  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", ["", "   ", 3])
def test_bad_name(bad: object) -> None:
    with pytest.raises(ConfigError, match="chain name must be a non-empty string"):
        chain_urdf(3, name=bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("chain-1", (1, False)),
        ("chain-7", (7, False)),
        ("chain-64", (64, False)),
        ("chain-2-planar", (2, True)),
        ("chain-64-planar", (64, True)),
    ],
)
def test_parse_chain_name(name: str, expected: tuple[int, bool]) -> None:
    assert parse_chain_name(name) == expected


@pytest.mark.parametrize("name", ["paper_2link", "ur5", "chain", "chainsaw", "Chain-3", ""])
def test_parse_non_chain_name(name: str) -> None:
    assert parse_chain_name(name) is None


@pytest.mark.parametrize(
    "name",
    [
        "chain-0",
        "chain-65",
        "chain-x",
        "chain-",
        "chain-07",
        "chain-3-spatial",
        "chain-3-",
        "chain-1000",
        "chain--3",
        "chain-3-planar-planar",
    ],
)
def test_parse_bad_chain_name(name: str) -> None:
    with pytest.raises(
        ConfigError,
        match=r"invalid chain name .*: expected 'chain-N' or 'chain-N-planar' "
        r"with N an integer in 1\.\.64",
    ):
        parse_chain_name(name)
