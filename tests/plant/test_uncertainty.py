"""Uncertainty models: physical validity, determinism, formulas, round trips, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pinocchio as pin
import pytest

from mrms.errors import ConfigError
from mrms.plant import (
    Disturbance,
    InertialScaling,
    JointFriction,
    Plant,
    RandomInertial,
    TipPayload,
    Uncertainty,
    uncertainty_from_dict,
)
from mrms.robots import load_arm
from tests._tolerances import (
    FORMULA_ATOL,
    MASS_ATOL,
    NOISE_OUT_OF_BAND_FRACTION,
    NOISE_RMS_RTOL,
    PSEUDO_INERTIA_MIN_REL_EIG,
    SCALING_REL_TOL,
    SEED,
    TRIANGLE_RTOL,
)

N_SEEDS = 40
RANDOM_INERTIAL_ARMS = ["paper-2link", "ur5", "panda", "kinova", "so100"]


def _pseudo_inertia(inertia: pin.Inertia) -> np.ndarray:
    """4×4 pseudo-inertia [[Σ, m c], [m cᵀ, m]], Σ = ½ tr(I_o) 1 − I_o about the body origin.

    Written from the definition (not from mrms' helper): J = ∫ [x; 1][x; 1]ᵀ dm.
    """
    m, c = inertia.mass, np.array(inertia.lever)
    i_o = np.array(inertia.inertia) + m * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axis
    sigma = 0.5 * np.trace(i_o) * np.eye(3) - i_o
    return np.block([[sigma, m * c[:, None]], [m * c[None, :], np.array([[m]])]])


def _check_physical(inertia: pin.Inertia, where: str) -> None:
    assert inertia.mass > 0 and math.isfinite(inertia.mass), where
    eig = np.linalg.eigvalsh(_pseudo_inertia(inertia))
    assert eig[0] > PSEUDO_INERTIA_MIN_REL_EIG * eig[-1], f"{where}: pseudo-inertia {eig}"
    moments = np.linalg.eigvalsh(np.array(inertia.inertia))
    assert moments[0] > 0, f"{where}: principal moments {moments}"
    a, b, c = moments  # ascending
    assert a + b >= c * (1 - TRIANGLE_RTOL), f"{where}: triangle inequality {moments}"


def _body_params(model: pin.Model) -> np.ndarray:
    return np.array([np.array(i.toDynamicParameters()) for i in model.inertias])


# --------------------------------------------------------------------------- random inertial


@pytest.mark.parametrize("name", RANDOM_INERTIAL_ARMS)
@pytest.mark.parametrize("scale", [0.1, 0.3])
def test_random_inertial_keeps_every_body_physical(name: str, scale: float) -> None:
    arm = load_arm(name)
    for i in range(1, arm.model.njoints):  # the nominal bodies are valid to begin with
        _check_physical(arm.model.inertias[i], f"{name} nominal body {i}")
    for seed in range(N_SEEDS):
        plant = Plant(arm, [RandomInertial(scale)], seed=seed)
        for i in range(1, plant.model.njoints):
            _check_physical(plant.model.inertias[i], f"{name} seed {seed} body {i}")


def test_random_inertial_is_seeded() -> None:
    arm = load_arm("ur5")
    model = RandomInertial(0.1)
    first = [_body_params(Plant(arm, [model], seed=s).model) for s in range(N_SEEDS)]
    again = [_body_params(Plant(arm, [model], seed=s).model) for s in range(N_SEEDS)]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    nominal = _body_params(arm.model)
    for k in range(N_SEEDS):
        assert not np.allclose(first[k][1:], nominal[1:])
        for j in range(k):
            assert not np.allclose(first[k][1:], first[j][1:]), (j, k)
    # The universe body (fixed base) is never touched.
    for params in first:
        np.testing.assert_array_equal(params[0], nominal[0])


def test_random_inertial_size_of_the_change() -> None:
    """Masses move by a few times ``scale`` (relative), and scale 0 changes nothing."""
    arm = load_arm("ur5")
    nominal = np.array([i.mass for i in arm.model.inertias[1:]])
    ratios = np.array([
        [i.mass for i in Plant(arm, [RandomInertial(0.05)], seed=s).model.inertias[1:]]
        for s in range(N_SEEDS)
    ]) / nominal
    assert 0.005 < np.std(ratios) < 0.5
    assert abs(np.median(ratios) - 1) < 0.1
    unchanged = Plant(arm, [RandomInertial(0.0)], seed=1).model
    np.testing.assert_allclose(_body_params(unchanged), _body_params(arm.model),
                               rtol=SCALING_REL_TOL, atol=MASS_ATOL)


# --------------------------------------------------------------------------- friction


def test_friction_opposes_velocity_and_equals_the_formula() -> None:
    friction = JointFriction(viscous=(0.5, 1.5, 0.0), coulomb=(0.3, 0.0, 0.2), smoothing=0.02)
    state = friction.prepare(3, np.random.default_rng(0))
    rng = np.random.default_rng(SEED)
    for v in rng.normal(0.0, 1.0, size=(200, 3)):
        out = np.zeros(3)
        friction.torque(state, 0.0, np.zeros(3), v, out)
        expected = -(np.array([0.5, 1.5, 0.0]) * v + np.array([0.3, 0.0, 0.2]) * np.tanh(v / 0.02))
        np.testing.assert_allclose(out, expected, atol=FORMULA_ATOL)
        assert np.all(out * v <= 0)  # dissipative, joint by joint
        assert np.all(np.sign(out) == -np.sign(v))  # every joint has some friction
    out = np.zeros(3)
    friction.torque(state, 0.0, np.zeros(3), np.zeros(3), out)
    np.testing.assert_array_equal(out, 0.0)  # smooth: no torque at rest


def test_friction_adds_to_out() -> None:
    friction = JointFriction(viscous=1.0, coulomb=0.0)
    state = friction.prepare(2, np.random.default_rng(0))
    out = np.array([10.0, 20.0])
    friction.torque(state, 0.0, np.zeros(2), np.array([1.0, -2.0]), out)
    np.testing.assert_allclose(out, [9.0, 22.0], atol=FORMULA_ATOL)


def test_friction_spread_varies_per_plant_within_bounds() -> None:
    friction = JointFriction(viscous=1.0, coulomb=0.5, spread=0.3)
    draws = [friction.prepare(6, np.random.default_rng(s)) for s in range(N_SEEDS)]
    b = np.array([d["b"] for d in draws])
    c = np.array([d["c"] for d in draws])
    assert np.all((b >= 0.7) & (b <= 1.3)) and np.all((c >= 0.35) & (c <= 0.65))
    assert np.std(b) > 0.05
    again = friction.prepare(6, np.random.default_rng(3))
    np.testing.assert_array_equal(again["b"], draws[3]["b"])


# --------------------------------------------------------------------------- disturbance


def _signal(model: Disturbance, nv: int, seed: int, t: np.ndarray) -> np.ndarray:
    state = model.prepare(nv, np.random.default_rng(seed))
    out = np.zeros((t.size, nv))
    for k, tk in enumerate(t):
        model.torque(state, float(tk), np.zeros(nv), np.zeros(nv), out[k])
    return out


def test_sinusoid_formula() -> None:
    model = Disturbance("sinusoid", amplitude=0.8, frequency=2.5)
    t = np.linspace(0.0, 3.0, 301)
    x = _signal(model, 4, 0, t)
    phases = 2 * math.pi * np.arange(4) / 4
    expected = 0.8 * np.sin(2 * math.pi * 2.5 * t[:, None] + phases[None, :])
    np.testing.assert_allclose(x, expected, atol=FORMULA_ATOL)
    np.testing.assert_array_equal(x, _signal(model, 4, 99, t))  # no randomness in a sinusoid


def test_noise_is_a_deterministic_function_of_time() -> None:
    model = Disturbance("noise", amplitude=1.0, frequency=2.0)
    t = np.linspace(0.0, 20.0, 401)
    x = _signal(model, 3, SEED, t)
    np.testing.assert_array_equal(x, _signal(model, 3, SEED, t))
    # Order of evaluation does not matter (RK4 stages revisit times).
    np.testing.assert_array_equal(x[::-1], _signal(model, 3, SEED, t[::-1]))
    assert not np.allclose(x, _signal(model, 3, SEED + 1, t))
    # Joints get independent signals.
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.5


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_rms_is_the_amplitude(seed: int) -> None:
    model = Disturbance("noise", amplitude=2.5, frequency=1.0)
    t = np.arange(0.0, 2000.0, 0.05)
    x = _signal(model, 2, seed, t)
    rms = np.sqrt(np.mean(x**2, axis=0))
    np.testing.assert_allclose(rms, 2.5, rtol=NOISE_RMS_RTOL)


def test_noise_is_band_limited() -> None:
    cutoff = 1.5  # [Hz]
    model = Disturbance("noise", amplitude=1.0, frequency=cutoff, n_terms=24)
    for seed in range(N_SEEDS):
        state = model.prepare(5, np.random.default_rng(seed))
        freqs = state["w"] / (2 * math.pi)
        assert freqs.shape == (5, 24)
        assert np.all(freqs > 0) and np.all(freqs <= cutoff)
    # And in the signal itself: no power above the cutoff (Hann-windowed spectrum).
    fs, duration = 20.0, 1000.0
    t = np.arange(0.0, duration, 1 / fs)
    x = _signal(model, 1, SEED, t)[:, 0]
    power = np.abs(np.fft.rfft(x * np.hanning(t.size))) ** 2
    f = np.fft.rfftfreq(t.size, 1 / fs)
    assert power[f > 1.05 * cutoff].sum() < NOISE_OUT_OF_BAND_FRACTION * power.sum()


# --------------------------------------------------------------------------- round trips


ROUND_TRIP = [
    InertialScaling(),
    InertialScaling(1.1),
    RandomInertial(0.25),
    TipPayload(),
    TipPayload(mass=0.5, offset=(0.1, 0.0, -0.02), radius=0.0, frame="tool0"),
    JointFriction(),
    JointFriction(viscous=(0.1, 0.2), coulomb=(0.0, 0.3), smoothing=0.2, spread=0.1),
    Disturbance(),
    Disturbance("noise", amplitude=0.1, frequency=7.0, n_terms=3),
]


@pytest.mark.parametrize("model", ROUND_TRIP, ids=lambda u: u.kind)
def test_round_trip_through_dict_and_json(model: Uncertainty) -> None:
    d = model.to_dict()
    assert d["kind"] == model.kind
    assert uncertainty_from_dict(d) == model
    text = json.dumps(d, allow_nan=False)
    again = uncertainty_from_dict(json.loads(text))
    assert again == model and type(again) is type(model)
    assert hash(again) == hash(model)  # frozen and hashable


def test_list_parameters_are_stored_as_tuples() -> None:
    friction = JointFriction(viscous=[0.1, 0.2], coulomb=np.array([0.3, 0.4]))
    assert friction.viscous == (0.1, 0.2) and friction.coulomb == (0.3, 0.4)
    assert TipPayload(offset=[0, 0, 1]).offset == (0.0, 0.0, 1.0)
    assert json.loads(json.dumps(friction.to_dict()))["coulomb"] == [0.3, 0.4]


# --------------------------------------------------------------------------- bad parameters


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: InertialScaling(0.0), r"inertial-scaling\.factor must be a finite number > 0, "
                                       r"got 0\.0"),
        (lambda: InertialScaling(math.nan), r"inertial-scaling\.factor must be a finite number"),
        (lambda: InertialScaling("0.8"), r"inertial-scaling\.factor must be a finite number > 0, "
                                         r"got '0\.8'"),
        (lambda: InertialScaling(True), r"inertial-scaling\.factor must be a finite number"),
        (lambda: RandomInertial(-0.1), r"random-inertial\.scale must be a finite number in \[0, "
                                       r"0\.5\), got -0\.1"),
        (lambda: RandomInertial(0.5), r"random-inertial\.scale must be a finite number in \[0, "
                                      r"0\.5\), got 0\.5"),
        (lambda: TipPayload(mass=0.0), r"tip-payload\.mass must be a finite number > 0"),
        (lambda: TipPayload(radius=-0.1), r"tip-payload\.radius must be a finite number >= 0"),
        (lambda: TipPayload(offset=(0.0, 0.0)), r"tip-payload\.offset must be 3 finite numbers"),
        (lambda: TipPayload(offset=(0.0, math.inf, 0.0)), r"tip-payload\.offset must be 3 finite"),
        (lambda: TipPayload(offset=0.1), r"tip-payload\.offset must be 3 finite numbers \[m\], "
                                         r"got 0\.1"),
        (lambda: TipPayload(offset=("a", 0, 0)), r"tip-payload\.offset must be 3 finite numbers"),
        (lambda: TipPayload(frame=7), r"tip-payload\.frame must be a string, got 7"),
        (lambda: JointFriction(viscous=-1.0), r"joint-friction\.viscous must be a finite number "
                                              r">= 0"),
        (lambda: JointFriction(coulomb=(0.1, math.nan)), r"joint-friction\.coulomb must be "
                                                         r"finite numbers >= 0"),
        (lambda: JointFriction(viscous="abc"), r"joint-friction\.viscous must be a number or a "
                                               r"flat list of numbers, got 'abc'"),
        (lambda: JointFriction(smoothing=0.0), r"joint-friction\.smoothing must be a finite "
                                               r"number > 0"),
        (lambda: JointFriction(spread=1.0), r"joint-friction\.spread must be a finite number in "
                                            r"\[0, 1\), got 1\.0"),
        (lambda: Disturbance("square"), r"disturbance\.signal must be one of \['sinusoid', "
                                        r"'noise'\], got 'square'"),
        (lambda: Disturbance(amplitude=-1.0), r"disturbance\.amplitude must be a finite number "
                                              r">= 0"),
        (lambda: Disturbance(frequency=0.0), r"disturbance\.frequency must be a finite number > 0"),
        (lambda: Disturbance(n_terms=0), r"disturbance\.n_terms must be an integer >= 1, got 0"),
        (lambda: Disturbance(n_terms=2.5), r"disturbance\.n_terms must be an integer >= 1"),
    ],
)
def test_bad_parameters_name_the_key(build, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build()


@pytest.mark.parametrize(
    ("d", "message"),
    [
        ({"factor": 0.8}, r"uncertainty\[3\] must be a table with a 'kind' key; kinds: "
                          r"\['disturbance', 'inertial-scaling'"),
        ("inertial-scaling", r"uncertainty\[3\] must be a table with a 'kind' key"),
        ({"kind": "gravity"}, r"uncertainty\[3\]\.kind must be one of \['disturbance', "
                              r"'inertial-scaling', 'joint-friction', 'random-inertial', "
                              r"'tip-payload'\], got 'gravity'"),
        ({"kind": ["inertial-scaling"]}, r"uncertainty\[3\]\.kind must be one of"),
        ({"kind": "inertial-scaling", "scale": 0.8},
         r"uncertainty\[3\]: unknown key 'scale' for kind 'inertial-scaling'; "
         r"valid keys: \['factor'\]"),
        ({"kind": "inertial-scaling", "factor": -1},
         r"uncertainty\[3\]\.factor must be a finite number > 0, got -1"),
        ({"kind": "tip-payload", "offset": [0, 0]},
         r"uncertainty\[3\]\.offset must be 3 finite numbers"),
        ({"kind": "joint-friction", "viscous": [0.1, "x"]},
         r"uncertainty\[3\]\.viscous must be a number or a flat list of numbers"),
    ],
)
def test_from_dict_errors_name_the_key(d, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        uncertainty_from_dict(d, key="uncertainty[3]")


def test_config_error_is_also_a_value_error() -> None:
    with pytest.raises(ValueError, match=r"^uncertainty\.kind must be one of"):
        uncertainty_from_dict({"kind": "nope"})
