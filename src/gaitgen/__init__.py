"""gaitgen: a genetic algorithm tunes a central pattern generator; MuJoCo scores the walk."""

__version__ = "0.1.0"
