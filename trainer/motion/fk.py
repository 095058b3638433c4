"""Forward kinematics on flat skeleton arrays.

G[j] = G[parent] @ R[j];  P[j] = P[parent] + G[parent] @ t[j], with t the local translation
(offset, or the position channels where the joint has them). End Sites hang off their joint:
P_end = P[j] + G[j] @ end_offset.
"""
from __future__ import annotations

import numpy as np

from .motion import Motion, Skeleton, local_transforms


def fk(parents: np.ndarray, trans: np.ndarray, rots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global joint positions (F, J, 3) and rotations (F, J, 3, 3).

    parents: (J,) with parents[j] < j; trans: (F, J, 3) local translations; rots: (F, J, 3, 3).
    """
    F, J = trans.shape[:2]
    pos = np.empty((F, J, 3))
    glob = np.empty((F, J, 3, 3))
    for j in range(J):
        p = int(parents[j])
        if p < 0:
            glob[:, j] = rots[:, j]
            pos[:, j] = trans[:, j]
        else:
            glob[:, j] = glob[:, p] @ rots[:, j]
            pos[:, j] = pos[:, p] + np.einsum("fab,fb->fa", glob[:, p], trans[:, j])
    return pos, glob


def end_site_positions(skel: Skeleton, pos: np.ndarray, glob: np.ndarray) -> np.ndarray:
    """(F, E, 3) End Site positions, in the order of skel.end_site_list()."""
    ep, eo = skel.end_site_list()
    if len(ep) == 0:
        return np.zeros((pos.shape[0], 0, 3))
    return pos[:, ep] + np.einsum("feab,eb->fea", glob[:, ep], eo)


def motion_positions(motion: Motion, end_sites: bool = True) -> np.ndarray:
    """FK of a whole motion: (F, J, 3), or (F, J + E, 3) with the End Sites appended."""
    trans, rots = local_transforms(motion)
    pos, glob = fk(motion.skeleton.parents, trans, rots)
    if end_sites:
        pos = np.concatenate([pos, end_site_positions(motion.skeleton, pos, glob)], axis=1)
    return pos
