"""The gait file's [sprint] table: the CPG's frequency stepped while the robot walks (thesis Fig. 3.11).

    [sprint]
    tau_factors = [1.5, 1.0]   # tau goes from 1.5 x the gene to 1 x the gene ...
    segments = 3               # ... in 3 equal held segments of every episode after the settle

The factors step geometrically (1.5, 1.22, 1.0: the frequency rises by the same ratio at each
change). What the factors mean in time is `gaitgen.control.timeline.EpisodeConfig.tau_factors`; the
schema (`gaits.schema`) checks the types and bounds, this the rest.
"""

from __future__ import annotations

from typing import Any

from gaitgen.errors import UsageError


def sprint_factors(table: dict[str, Any] | None, where: str) -> tuple[float, ...]:
    """The tau factor of each segment, first to last; () without a [sprint] table."""
    if table is None:
        return ()
    first, last = (float(v) for v in table["tau_factors"])
    segments = int(table["segments"])
    if first == last:
        raise UsageError(f"{where}sprint.tau_factors: first and last are both {first:g}, so tau never changes "
                         "(drop the [sprint] table for a walk at one frequency)")
    return tuple(first * (last / first) ** (k / (segments - 1)) for k in range(segments))
