"""A curriculum of worlds (`[worlds] ramp_generations`): drawn ranges that grow from the nominal world's."""

from __future__ import annotations

import dataclasses

import pytest

from gaitgen.cli import main
from gaitgen.evolve.run import RunConfig, generation_worlds
from gaitgen.gaits import load_gait
from gaitgen.sim.worlds import Ranges, World


def test_ramped_ranges_move_every_end_toward_the_nominal_world() -> None:
    full = Ranges(bump_height_m=(0.005, 0.02), push_Ns=(1.0, 3.0), delay_ticks=(0, 2))
    half = full.ramped(0.5)
    assert half.friction == pytest.approx((0.8, 1.2)) and half.mass == pytest.approx((0.925, 1.075))
    assert half.bump_height_m == pytest.approx((0.0025, 0.01)) and half.push_Ns == pytest.approx((0.5, 1.5))
    assert half.delay_ticks == (0, 1) and half.slope_deg == pytest.approx((0.0, 1.5))
    assert half.push_time_s == full.push_time_s and half.bump_field == full.bump_field  # not ranges of a world's size
    assert full.ramped(1.0) is full
    with pytest.raises(ValueError, match="share"):
        full.ramped(1.5)


def _is_nominal(world: World) -> bool:
    """Nothing of the world differs from the nominal floor's (a slope of 0 may point anywhere)."""
    return (world.friction_scale, world.mass_scale, world.servo_gain_scale, world.delay_ticks, world.bumps,
            world.slope_deg) == (1.0, 1.0, 1.0, 0, (), 0.0) and (world.push is None or world.push.impulse_Ns == 0.0)


def test_a_ramped_run_starts_in_nominal_worlds_and_draws_the_full_ones_from_its_ramp_s_end(robot) -> None:
    gait = load_gait("frontal-robust", robot)
    ramped = dataclasses.replace(gait, worlds_ramp=10)
    config = RunConfig(gait="frontal-robust", seed=5, worlds=4)
    first = generation_worlds(config, ramped, 0)
    assert len(first) == 4 and all(map(_is_nominal, first))  # generation 0: the nominal world, four times over
    middle, plain = generation_worlds(config, ramped, 5), generation_worlds(config, gait, 5)
    for eased, drawn in zip(middle[1:], plain[1:]):  # the same draws, half as far from the nominal world
        assert eased.friction_scale - 1.0 == pytest.approx(0.5 * (drawn.friction_scale - 1.0))
        assert eased.push.impulse_Ns == pytest.approx(0.5 * drawn.push.impulse_Ns)
        assert eased.slope_deg == pytest.approx(0.5 * drawn.slope_deg)
        assert eased.bumps.max_height_m == pytest.approx(0.5 * drawn.bumps.max_height_m)
        assert eased.bumps.boxes()[0].x == drawn.bumps.boxes()[0].x  # the same field, lower
    for generation in (10, 11, 40):  # from the ramp's end: the run without one, world for world
        assert generation_worlds(config, ramped, generation) == generation_worlds(config, gait, generation)


def test_a_ramp_of_no_generations_is_refused_in_one_line(tmp_path, capsys) -> None:
    source = load_gait("frontal-robust").source
    bad = tmp_path / "ramp.toml"
    bad.write_text(source.replace("[worlds]\n", "[worlds]\nramp_generations = 0\n", 1))
    assert main(["evolve", str(bad), "--generations", "1", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "ramp_generations" in err
    assert not (tmp_path / "out").exists()
