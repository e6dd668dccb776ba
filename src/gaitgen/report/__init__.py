"""Pictures of runs: snapshots, videos, plots and the HTML report."""
