"""Which physical effects a scene calls for: every engine builds only these and reports them."""
from __future__ import annotations

import math

import numpy as np

from tbbm.scene.schema import Scene

EFFECTS = ("bonds", "breakage", "contacts", "rolling_friction", "damping", "gravity", "external_loads", "walls")


def bond_pairs(scene: Scene) -> np.ndarray:
    """The scene's bonds as (nb, 2) index pairs i < j: explicit, or by the radius multiplier eta."""
    if scene.pairs is not None:
        return scene.pairs
    from tbbm.reference.bond import bond_pairs_by_distance

    return bond_pairs_by_distance(scene.pos, scene.radius, scene.bond["contact_radius_multiplier"])


def touching_unbonded(scene: Scene, pairs: np.ndarray) -> bool:
    """True when two particles without a bond between them overlap at the start."""
    from tbbm.reference.contacts import candidate_pairs

    touching = candidate_pairs(scene.pos, scene.radius)
    if len(touching) == 0:
        return False
    n = scene.n_particles
    if scene.member_of is not None:  # particles of one member never touch by contact (bonded neighbours)
        own = scene.member_of[touching[:, 0]]
        touching = touching[(own < 0) | (own != scene.member_of[touching[:, 1]])]
    bonded = set((pairs[:, 0] * n + pairs[:, 1]).tolist())
    return any(k not in bonded for k in (touching[:, 0] * n + touching[:, 1]).tolist())


def active_effects(scene: Scene, pairs: np.ndarray) -> dict[str, bool]:
    """Map effect name -> active, derived from the scene alone (see docs/scene-format.md)."""
    bond = scene.bond
    breakage = len(pairs) > 0 and any(math.isfinite(bond[k]) for k in
                                      ("tensile_strength", "compressive_strength", "shear_strength"))
    mode = scene.simulation["contacts"]
    contacts = mode == "on" or (mode == "auto" and (breakage or touching_unbonded(scene, pairs)))
    return {
        "bonds": len(pairs) > 0,
        "breakage": breakage,
        "contacts": contacts,
        "rolling_friction": contacts and any(m["rolling_friction"] > 0
                                             for m in (scene.contact_materials or [scene.material])),
        "damping": scene.simulation["damping"] > 0,
        "gravity": any(g != 0 for g in scene.simulation["gravity"]),
        "external_loads": bool(np.any(scene.force != 0) or np.any(scene.moment != 0) or scene.loads),
        "walls": len(scene.walls) > 0,
    }
