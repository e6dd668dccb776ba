"""gaitgen.cpg: the oscillators' cycle, phase locking, vectorisation, smooth changes, checks, accuracy."""

from __future__ import annotations

import numpy as np
import pytest

from gaitgen.cpg import (
    Connection,
    Fourier,
    JointParams,
    LimitCycle,
    NetworkSpec,
    Sine,
    amplitude,
    mean_period,
    mirror,
    mirror_names,
    phase_difference,
    trajectory,
    wrap,
)

DT = 0.01


def _pair(a12=0.0, a21=0.0, b12=0.0, b21=0.0, energy=(0.25, 0.25), tau=0.1) -> LimitCycle:
    return LimitCycle(
        tau, [list(energy)], a=[[0, a12], [a21, 0]], b=[[0, b12], [b21, 0]], phase=[[0.0, 2.0]]
    )


def _locked_lag(osc: LimitCycle, seconds: float = 40.0) -> float:
    """phase_2 - phase_1 over the last 10 s."""
    x = trajectory(osc, int(seconds / DT), DT)[0, -1000:]
    return phase_difference(x[:, 1], x[:, 0], DT)


# --- the cycle ----------------------------------------------------------------------------


@pytest.mark.parametrize("tau, energy", [(0.05, 0.04), (0.2, 0.25), (0.5, 0.9)])
def test_amplitude_and_period_after_convergence(tau: float, energy: float) -> None:
    osc = LimitCycle(tau, [[energy, energy]])
    osc.set_state([[0.05 * np.sqrt(energy), 2.0 * np.sqrt(energy)]], 0.0)  # inside and outside
    n_steps = int(40 * 2 * np.pi * tau / DT)
    x = trajectory(osc, n_steps, DT)[0, n_steps // 2 :]
    for k in range(2):
        assert amplitude(x[:, k]) == pytest.approx(np.sqrt(energy), rel=0.01)
        assert mean_period(x[:, k], DT) == pytest.approx(2 * np.pi * tau, rel=0.01)


def test_returns_to_cycle_after_a_push() -> None:
    energy, tau = 0.25, 0.2
    osc = LimitCycle(tau, [[energy]], alpha=2.0)
    trajectory(osc, 200, DT)
    x, v = osc.state()
    osc.set_state(x + 0.4, v - 0.3)
    pushed = np.hypot(*osc.state())
    assert abs(pushed[0, 0] / np.sqrt(energy) - 1) > 0.2
    trajectory(osc, 500, DT)
    assert np.hypot(*osc.state())[0, 0] == pytest.approx(np.sqrt(energy), rel=0.01)


def test_phase_convention_starts_on_the_cycle() -> None:
    osc = LimitCycle(0.2, [[0.25, 0.25, 0.25]], offset=0.1, phase=[[0.0, np.pi / 2, np.pi]])
    np.testing.assert_allclose(osc.targets(), [[0.1, 0.6, 0.1]], atol=1e-12)
    np.testing.assert_allclose(np.abs(wrap(osc.phases() - [[0.0, np.pi / 2, np.pi]])), 0.0, atol=1e-12)
    trajectory(osc, 10, DT)  # phase grows by dt / tau: 0.5 rad
    np.testing.assert_allclose(np.abs(wrap(osc.phases() - [[0.5, np.pi / 2 + 0.5, np.pi + 0.5]])), 0.0, atol=1e-3)


# --- phase locking ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "weights, expected",
    [
        (dict(b12=0.5, b21=0.5), 0.0),
        (dict(b12=-0.5, b21=-0.5), np.pi),
        (dict(a12=0.5, a21=-0.5), np.pi / 2),
        (dict(a12=-0.5, a21=0.5), -np.pi / 2),
    ],
    ids=["in-phase b>0", "anti-phase b<0", "quarter a12=-a21>0", "quarter a12=-a21<0"],
)
def test_phase_lock(weights: dict[str, float], expected: float) -> None:
    assert abs(wrap(_locked_lag(_pair(**weights)) - expected)) < 0.05


@pytest.mark.parametrize(
    "a12, a21, b12, b21",
    [(0, 0, 0.5, 0.5), (0, 0, -0.5, -0.5), (0.5, -0.5, 0, 0), (0.4, 0, 0.3, 0.3), (0.3, -0.3, 0.5, 0.1)],
)
def test_locked_phase_does_not_depend_on_the_amplitudes(a12: float, a21: float, b12: float, b21: float) -> None:
    """The last two cases differ per direction: without the sqrt(E_i/E_j) factor they lock elsewhere."""
    equal = _locked_lag(_pair(a12, a21, b12, b21, energy=(0.25, 0.25)))
    unequal = _locked_lag(_pair(a12, a21, b12, b21, energy=(0.04, 0.64)))
    assert abs(wrap(unequal - equal)) < 0.05
    first_order = np.arctan2((a12 - a21) / 2, (b12 + b21) / 2)
    assert abs(wrap(equal - first_order)) < 0.05


# --- vectorisation ---------------------------------------------------------------------------


def _random_network(rng: np.random.Generator, population: int) -> dict[str, np.ndarray]:
    n = 4
    a = rng.uniform(-0.5, 0.5, (population, n, n)) * (1 - np.eye(n))
    b = rng.uniform(-0.5, 0.5, (population, n, n)) * (1 - np.eye(n))
    return dict(
        tau=rng.uniform(0.05, 0.5, population),
        energy=rng.uniform(0.01, 0.5, (population, n)),
        offset=rng.uniform(-1, 1, (population, n)),
        a=a,
        b=b,
        alpha=rng.uniform(0.5, 3, population),
        phase=rng.uniform(-np.pi, np.pi, (population, n)),
    )


def test_population_equals_one_candidate_at_a_time() -> None:
    params = _random_network(np.random.default_rng(1), population=5)
    together = trajectory(LimitCycle(**params), 300, DT)
    for p in range(5):
        alone = trajectory(LimitCycle(**{k: v[p : p + 1] for k, v in params.items()}), 300, DT)
        assert np.allclose(together[p : p + 1], alone, rtol=1e-12, atol=1e-12)


def test_a_state_far_off_the_cycle_stays_finite_and_leaves_its_neighbours_alone() -> None:
    """Far outside the cycle the cubic damping is stiff: that candidate takes RK4 substeps."""
    params = dict(tau=[0.05, 0.2], energy=[[0.25, 0.25], [0.1, 0.3]], alpha=2.0)
    x0, v0 = np.array([[3.5, 0.0], [0.1, 0.2]]), np.array([[3.5, -4.0], [0.0, 0.3]])

    def run(rows: slice) -> np.ndarray:
        osc = LimitCycle(**{k: np.asarray(v)[rows] if k in ("tau", "energy") else v for k, v in params.items()})
        osc.set_state(x0[rows], v0[rows])
        return trajectory(osc, 1000, DT)

    together = run(slice(None))
    assert np.isfinite(together).all()
    assert amplitude(together[0, -200:, 0]) == pytest.approx(0.5, rel=0.01)
    for p in range(2):
        assert np.allclose(together[p : p + 1], run(slice(p, p + 1)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model", ["sine", "fourier"])
def test_baseline_population_equals_one_candidate_at_a_time(model: str) -> None:
    rng = np.random.default_rng(2)
    shape = (5, 3) if model == "sine" else (5, 3, 2)
    params = dict(
        tau=rng.uniform(0.05, 0.5, 5),
        amplitude=rng.uniform(0, 0.5, shape),
        offset=rng.uniform(-1, 1, (5, 3)),
        phase=rng.uniform(-np.pi, np.pi, shape),
    )
    cls = Sine if model == "sine" else Fourier
    together = trajectory(cls(**params), 200, DT)
    for p in range(5):
        alone = trajectory(cls(**{k: v[p : p + 1] for k, v in params.items()}), 200, DT)
        assert np.allclose(together[p : p + 1], alone, rtol=1e-12, atol=1e-12)


def test_trajectory_is_what_a_closed_loop_with_zero_feedback_sees() -> None:
    params = _random_network(np.random.default_rng(3), population=3)
    open_loop = trajectory(LimitCycle(**params), 100, DT)
    osc = LimitCycle(**params)
    closed_loop = []
    for _ in range(100):
        closed_loop.append(osc.targets())
        osc.step(DT, feedback=np.zeros(osc.shape))
    np.testing.assert_array_equal(open_loop, np.stack(closed_loop, axis=1))
    np.testing.assert_array_equal(open_loop[:, 0], LimitCycle(**params).targets())


def test_feedback_enters_the_velocity_equation_divided_by_tau() -> None:
    tau, s = 0.2, 0.01
    # at the top of the swing v = 0, so the damping term does not react to the push at first order
    free, pushed = (LimitCycle(tau, [[0.25]], phase=np.pi / 2) for _ in range(2))
    free.step(DT)
    pushed.step(DT, feedback=np.full((1, 1), s))
    assert pushed.state()[1][0, 0] - free.state()[1][0, 0] == pytest.approx(s * DT / tau, rel=0.02)


# --- running changes -------------------------------------------------------------------------


def _steps(osc, first: int, change: dict, then: int) -> np.ndarray:
    """|step-to-step change| of oscillator 0's target, the parameter change after `first` steps."""
    before = trajectory(osc, first, DT)
    osc.set_params(**change)
    after = trajectory(osc, then, DT)
    return np.abs(np.diff(np.concatenate([before, after], axis=1)[0, :, 0]))


def test_tau_change_keeps_the_limit_cycle_output_continuous() -> None:
    sqrt_e, tau_new = 0.5, 0.1
    steps = _steps(LimitCycle(0.2, [[sqrt_e**2]]), 150, dict(tau=tau_new), 150)
    bound = sqrt_e * DT / tau_new  # the fastest a swing of that amplitude moves in one step
    assert steps[145:155].max() <= bound
    assert steps[145:155].max() <= steps[160:].max()


def test_tau_change_keeps_the_sine_output_continuous() -> None:
    """The running phase makes the sinusoid as continuous as the limit cycle; t / tau would jump."""
    amplitude_, tau_new = 0.5, 0.1
    steps = _steps(Sine(0.2, [[amplitude_]], ramp_s=0.0), 150, dict(tau=tau_new), 150)
    bound = amplitude_ * DT / tau_new
    assert steps[145:155].max() <= bound
    jump_with_t_over_tau = abs(np.sin(1.5 / 0.1) - np.sin(1.5 / 0.2)) * amplitude_
    assert jump_with_t_over_tau > 2 * bound


@pytest.mark.parametrize(
    "make, change",
    [
        (lambda: LimitCycle(0.2, [[0.25]]), dict(energy=[[0.9]])),
        (lambda: LimitCycle(0.2, [[0.25]]), dict(offset=[[0.6]])),
        (lambda: Sine(0.2, [[0.5]], ramp_s=0.0), dict(amplitude=[[0.9]])),
        (lambda: Fourier(0.2, [[[0.4, 0.1]]], ramp_s=0.0), dict(offset=[[-0.6]])),
    ],
    ids=["limit-cycle energy", "limit-cycle offset", "sine amplitude", "fourier offset"],
)
def test_level_changes_bend_the_output_without_a_jump(make, change: dict) -> None:
    steps = _steps(make(), 150, change, 300)
    normal = steps[:150].max()
    assert steps[150:].max() < 2.5 * normal  # a jump of 0.35 rad or more would be 14x


def test_coupling_change_while_running_relocks_as_a_network_built_with_it() -> None:
    """set_params(a=, b=) from any state runs exactly as a fresh network with those weights
    started in that state, the output stays continuous, and the new lock is reached."""
    running = _pair(b12=-0.5, b21=-0.5)  # velocity coupling b < 0: anti-phase
    trajectory(running, 300, DT)
    x, v = running.state()
    running.set_params(a=[[0, 0.0], [0.0, 0]], b=[[0, 0.5], [0.5, 0]])  # b > 0: in phase
    fresh = _pair(b12=0.5, b21=0.5)
    fresh.set_state(x, v)
    after = trajectory(running, 3000, DT)
    np.testing.assert_array_equal(after, trajectory(fresh, 3000, DT))
    assert np.abs(np.diff(after[0, :50], axis=0)).max() <= 0.5 * DT / 0.1 * 1.5  # no jump at the switch
    assert abs(wrap(phase_difference(after[0, -1000:, 1], after[0, -1000:, 0], DT))) < 0.1
    with pytest.raises(ValueError, match="^a must have shape"):
        running.set_params(a=np.zeros((3, 3)))


def test_energy_drop_to_a_tiny_value_stays_finite_and_converges() -> None:
    osc = LimitCycle(0.05, [[0.5, 0.5]], a=[[0, 0.5], [-0.5, 0]], alpha=3.0)
    trajectory(osc, 100, DT)
    osc.set_params(energy=[[1e-9, 0.5]])  # floored to MIN_ENERGY
    x = trajectory(osc, 400, DT)
    assert np.isfinite(x).all()
    ratio = amplitude(x[0, -100:, 0]) / amplitude(x[0, -100:, 1])
    assert ratio == pytest.approx(np.sqrt(LimitCycle.MIN_ENERGY / 0.5), rel=0.02)


# --- accuracy --------------------------------------------------------------------------------


def test_rk4_at_the_control_period_matches_a_fine_step_reference(monkeypatch) -> None:
    monkeypatch.setattr(LimitCycle, "STABLE_STEP", np.inf)  # plain RK4 at dt, never substeps
    taus = np.array([0.05, 0.1, 0.2, 0.5])
    population = len(taus)

    def run(dt: float) -> np.ndarray:
        osc = LimitCycle(
            taus,
            np.tile([0.2, 0.3], (population, 1)),
            a=[[0, 0.3], [-0.3, 0]],
            b=[[0, 0.2], [0.2, 0]],
            alpha=2.0,
        )
        osc.set_state([[0.05, 0.7]], [[0.0, -0.3]])  # off the cycle: inside and outside
        return trajectory(osc, int(round(2.0 / dt)), dt)

    coarse, fine = run(DT), run(DT / 100)[:, ::100]
    assert np.abs(coarse - fine).max() < 1e-3  # rad, on swings of 0.45-0.6 rad


# --- bad parameters --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(tau=0.0), "tau"),
        (dict(tau=[-0.1]), "tau"),
        (dict(energy=[[0.2, 0.0]]), "energy"),
        (dict(energy=[[0.2, -1.0]]), "energy"),
        (dict(alpha=0.0), "alpha"),
        (dict(energy=[0.2, 0.2]), "energy"),
        (dict(a=np.zeros((3, 3))), "a"),
    ],
)
def test_bad_limit_cycle_parameters_raise(kwargs: dict, name: str) -> None:
    params = dict(tau=0.2, energy=[[0.2, 0.2]]) | kwargs
    with pytest.raises(ValueError, match=rf"^{name} must"):
        LimitCycle(**params)


def test_bad_values_in_set_params_raise() -> None:
    osc = LimitCycle(0.2, [[0.2]])
    with pytest.raises(ValueError, match="^tau must be > 0"):
        osc.set_params(tau=-1)
    with pytest.raises(ValueError, match="^energy must be > 0"):
        osc.set_params(energy=[[0.0]])
    with pytest.raises(ValueError, match="^tau must be > 0"):
        Sine(0.0, [[0.2]])
    with pytest.raises(ValueError, match="^amplitude must be >= 0"):
        Fourier(0.2, [[[0.2, -0.1]]])


@pytest.mark.parametrize(
    "connection, message",
    [
        (Connection("LHip", "LFoot"), "unknown joint LFoot"),
        (Connection("LHip", "LHip"), "self-connection of joint LHip"),
    ],
)
def test_bad_connections_raise(connection: Connection, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        NetworkSpec(("LHip", "LKnee"), (connection,))


def test_duplicate_connection_raises() -> None:
    with pytest.raises(ValueError, match="^joints LKnee and LHip connected twice$"):
        NetworkSpec(("LHip", "LKnee"), (Connection("LHip", "LKnee"), Connection("LKnee", "LHip")))


# --- networks --------------------------------------------------------------------------------


def test_weight_matrices_follow_the_reverse_rule() -> None:
    spec = NetworkSpec(
        ("LHip", "LKnee", "LAnkle"),
        (Connection("LHip", "LKnee", 0.3, 0.2), Connection("LKnee", "LAnkle", 0.1, -0.4, a_back=0.5, b_back=0.0)),
    )
    a, b = spec.weights(population=2)
    assert a.shape == b.shape == (2, 3, 3)
    np.testing.assert_allclose(a[1], a[0])
    np.testing.assert_allclose(a[0], [[0, 0.3, 0], [-0.3, 0, 0.1], [0, 0.5, 0]])
    np.testing.assert_allclose(b[0], [[0, 0.2, 0], [0.2, 0, -0.4], [0, 0.0, 0]])

    genes_a, genes_b = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[5.0, 6.0], [7.0, 8.0]])
    a, b = spec.weights_for(genes_a, genes_b)
    np.testing.assert_allclose(a[1], [[0, 3, 0], [-3, 0, 4], [0, -4, 0]])
    np.testing.assert_allclose(b[1], [[0, 7, 0], [7, 0, 8], [0, 8, 0]])
    with pytest.raises(ValueError, match=r"^a must have shape \(population, 2\)"):
        spec.weights_for(genes_a[:, :1], genes_b)


def test_mirror_names_and_parameters() -> None:
    assert mirror_names(("LHipPitch", "LHipRoll")) == ("RHipPitch", "RHipRoll")
    with pytest.raises(ValueError, match="HeadYaw"):
        mirror_names(("HeadYaw",))
    side = JointParams(("LHipPitch", "LHipRoll"), np.array([[0.1, 0.2]]), np.array([[-0.4, 0.1]]), np.array([[0.3, 1.0]]))
    both = mirror(side, flip={"LHipRoll"})
    assert both.joints == ("LHipPitch", "LHipRoll", "RHipPitch", "RHipRoll")
    np.testing.assert_allclose(both.level, [[0.1, 0.2, 0.1, 0.2]])
    np.testing.assert_allclose(both.offset, [[-0.4, 0.1, -0.4, -0.1]])
    np.testing.assert_allclose(both.phase, [[0.3, 1.0, 0.3 + np.pi, 1.0 + 2 * np.pi]])
    with pytest.raises(ValueError, match="flip names unknown joint LKnee"):
        mirror(side, flip={"LKnee"})


def test_mirrored_fourier_runs_half_a_period_later() -> None:
    side = JointParams(("LHip",), np.array([[[0.3, 0.1]]]), np.array([[0.2]]), np.array([[[0.4, -1.0]]]))
    both = mirror(side)
    osc = Fourier(0.3 / np.pi, both.level, both.offset, phase=both.phase, ramp_s=0.0)
    half_period = 30  # steps: pi * tau = 0.3 s
    x = trajectory(osc, 2 * half_period, DT)[0]
    np.testing.assert_allclose(x[half_period:, 1], x[:half_period, 0], atol=1e-9)


def test_mirrored_connections_change_sign_between_flipped_and_unflipped_joints() -> None:
    spec = NetworkSpec(
        ("LHipPitch", "LHipRoll", "LAnkleRoll"),
        (Connection("LHipPitch", "LHipRoll", 0.2, 0.3), Connection("LHipRoll", "LAnkleRoll", 0.1, 0.4)),
    ).mirrored(flip={"LHipRoll", "LAnkleRoll"})
    assert spec.joints[3:] == ("RHipPitch", "RHipRoll", "RAnkleRoll")
    assert spec.connections[2:] == (
        Connection("RHipPitch", "RHipRoll", -0.2, -0.3),
        Connection("RHipRoll", "RAnkleRoll", 0.1, 0.4),
    )


def test_mirrored_legs_with_anti_phase_cross_coupling_walk_half_a_period_apart() -> None:
    leg = NetworkSpec(("LHip", "LKnee"), (Connection("LHip", "LKnee", 0.3, 0.2),)).mirrored()
    spec = NetworkSpec(leg.joints, leg.connections + (Connection("LHip", "RHip", 0.0, -0.5),))
    a, b = spec.weights()
    side = JointParams(("LHip", "LKnee"), np.array([[0.2, 0.3]]), np.array([[0.0, 0.8]]), np.array([[0.0, 0.5]]))
    both = mirror(side)
    osc = LimitCycle(0.1, both.level, both.offset, a=a, b=b, phase=both.phase)
    x = trajectory(osc, 3000, DT)[0, -1000:]
    assert abs(wrap(phase_difference(x[:, 2], x[:, 0], DT) - np.pi)) < 0.05
    assert abs(wrap(phase_difference(x[:, 3], x[:, 1], DT) - np.pi)) < 0.05


# --- baselines -------------------------------------------------------------------------------


def test_sine_ramps_in_from_the_offset_then_follows_the_formula() -> None:
    tau, amp, offset, phi = 0.15, 0.4, 0.3, 0.7
    x = trajectory(Sine(tau, [[amp]], [[offset]], phase=[[phi]]), 300, DT)[0, :, 0]
    t = np.arange(300) * DT
    assert x[0] == pytest.approx(offset)
    assert np.abs(np.diff(x[:100])).max() <= amp * DT / tau
    np.testing.assert_allclose(x[100:], offset + amp * np.sin(t[100:] / tau + phi), atol=1e-12)


def test_fourier_follows_its_formula_after_the_ramp() -> None:
    tau, amps, phis = 0.2, np.array([0.3, 0.1]), np.array([0.2, -1.1])
    x = trajectory(Fourier(tau, amps[None, None], 0.1, phase=phis[None, None]), 300, DT)[0, :, 0]
    t = np.arange(300)[100:] * DT
    expected = 0.1 + amps[0] * np.sin(t / tau + phis[0]) + amps[1] * np.sin(2 * t / tau + phis[1])
    np.testing.assert_allclose(x[100:], expected, atol=1e-12)
    with pytest.raises(ValueError, match="feedback"):
        Fourier(tau, amps[None, None]).step(DT, feedback=np.zeros((1, 1)))
