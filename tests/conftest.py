import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from gaitgen.robots import DEFAULT_ROBOT, load  # noqa: E402


@pytest.fixture(scope="session")
def robot():
    return load(DEFAULT_ROBOT)


@pytest.fixture
def interrupted():
    """`interrupted(config, out, generations)`: an evolution into `out` stopped by Ctrl-C once that many
    generations are done (its checkpoint and files as a killed run leaves them)."""
    from gaitgen.evolve.run import evolve

    def run(config, out, generations: int) -> None:
        def stop(progress) -> None:
            if progress.generation == generations:
                raise KeyboardInterrupt

        try:
            evolve(config, out, report=stop)
        except KeyboardInterrupt:
            pass

    return run
