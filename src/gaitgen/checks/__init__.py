"""Checks of a result: the standard robustness suite (pushes, bumps, slopes, model errors, perturbed starts) and the sim-to-sim transfer to PyBullet."""
