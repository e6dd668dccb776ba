"""Optimisers (ask/tell) and the evolution run: generations, checkpoints, validation, best.json."""
