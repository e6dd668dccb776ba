import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from gaitgen.robots import DEFAULT_ROBOT, load  # noqa: E402


@pytest.fixture(scope="session")
def robot():
    return load(DEFAULT_ROBOT)
