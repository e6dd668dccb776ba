"""The genes of a command gait (a gait with a `[command]` table) and the `CommandedCPG` they build.

Layout: tau, tau's command terms, then per side joint its base offset and base sin amplitude (the
gait's `[genes.offset]` / `[genes.amplitude]`, offset_follows as in any gait) and its
`[command.genes]` terms, then the feedback genes. A right-leg joint takes its left twin's genes,
negated for a `flip` joint, and reads the mirrored command (`cpg.commanded`); an unmirrored joint
(the Nao's one HipYawPitch motor) runs on the left leg's clock.
"""

from __future__ import annotations

import numpy as np

from gaitgen.cpg.commanded import FEATURES, CommandedCPG
from gaitgen.cpg.network import mirror_names
from gaitgen.gaits.file import Gait

PART_INDEX = {"offset": 0, "sin": 1, "cos": 2, "lift": 3}


def command_gene_names(gait: Gait) -> list[tuple[str, tuple[float, float]]]:
    """(name, range) of every gene a command gait adds to tau and each joint's base offset and amplitude."""
    return [(f"{joint}.{part}.{term}" if joint != "tau" else f"tau.{term}", span)
            for joint, part, term, span in gait.command.terms]


def command_cpg(gait: Gait, params: dict[str, np.ndarray], offset_gene) -> CommandedCPG:
    """The population's commanded CPG from decoded parameters (columns (population,))."""
    population = np.asarray(params["tau"]).shape[0]
    side, joints = gait.side_joints, gait.joints
    twin = dict(zip(mirror_names(gait.paired), gait.paired))  # right joint -> its left one
    own = {j: j for j in side} | twin
    coefficients = np.zeros((len(PART_INDEX), population, len(joints), len(FEATURES)))
    tau = np.zeros((population, len(FEATURES)))
    tau[:, 0] = params["tau"]
    for j, joint in enumerate(joints):
        left = own[joint]
        sign = -1.0 if joint in twin and left in gait.flip else 1.0
        coefficients[0, :, j, 0] = sign * np.asarray(params[offset_gene(gait, left)], dtype=float)
        coefficients[1, :, j, 0] = sign * np.asarray(params[f"{left}.amplitude"], dtype=float)
        for name, part, term, _ in gait.command.terms:
            if name == left:
                coefficients[PART_INDEX[part], :, j, FEATURES.index(term)] = sign * np.asarray(
                    params[f"{left}.{part}.{term}"], dtype=float)
    for name, _, term, _ in gait.command.terms:
        if name == "tau":
            tau[:, FEATURES.index(term)] = params[f"tau.{term}"]
    follows = np.zeros((len(joints), len(joints)))
    names = list(joints)
    for follower, (leader, factor) in gait.offset_follows.items():
        follows[names.index(follower), names.index(leader)] = factor
        if gait.mirror and follower in gait.paired and leader in gait.paired:
            right = dict(zip(gait.paired, mirror_names(gait.paired)))
            follows[names.index(right[follower]), names.index(right[leader])] = factor
    leg = np.array([1 if joint in twin else 0 for joint in joints])
    return CommandedCPG(tau, coefficients[0], coefficients[1], coefficients[2], leg, leg == 1, follows,
                        alpha=gait.alpha, lift=coefficients[3])
