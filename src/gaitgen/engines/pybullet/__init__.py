"""PyBullet: the Nao from the same table (`robots.urdf`), its servo and sensors, and a run that drives a `Controller` in it."""
