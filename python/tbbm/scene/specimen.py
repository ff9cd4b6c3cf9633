"""Seating of a packing between two platens (the compression test's specimen): NumPy only; the scene
loader applies it to a packing's particles before any engine sees them, so every engine loads the same
particles.
"""
from __future__ import annotations

import numpy as np


def seat_packing(pos, rad, meta, seating="trim", trim_min=0.5):
    """Platen seating of a packing (m): returns pos, rad, info (z_bottom, z_top, trimmed, removed, max_trim).

    "trim": the platens are the packing's end planes (meta "z0", "height"; without them the 1st and
    99th percentiles of z -/+ r); a sphere crossing a plane is trimmed to touch it (r <- distance of
    its centre to the plane), one left smaller than trim_min x r_min is dropped: flat ends, every
    end particle in contact, no initial overlap (the paper's "particle-geometry overlaps set to zero").
    "touch": the platens touch the lowest and highest sphere surface; no sphere changes.
    """
    pos = np.asarray(pos, float)
    rad = np.asarray(rad, float)
    info = {"platen_seating": seating, "trimmed": 0, "removed": 0, "max_trim": 0.0}
    if seating == "trim":
        if "height" in meta:
            zb = float(meta.get("z0", 0.0))
            zt = zb + float(meta["height"])
        else:
            zb = float(np.percentile(pos[:, 2] - rad, 1.0))
            zt = float(np.percentile(pos[:, 2] + rad, 99.0))
        r_new = np.minimum(rad, np.minimum(pos[:, 2] - zb, zt - pos[:, 2]))
        keep = r_new >= trim_min * float(np.min(rad))
        info.update({"trimmed": int(np.count_nonzero(keep & (r_new < rad))), "removed": int(np.count_nonzero(~keep)),
                     "max_trim": float(np.max(rad - np.where(keep, r_new, rad))), "z_bottom": zb, "z_top": zt})
        pos, rad = pos[keep], r_new[keep]
    elif seating == "touch":
        info.update({"z_bottom": float(np.min(pos[:, 2] - rad)), "z_top": float(np.max(pos[:, 2] + rad))})
    else:
        raise ValueError(f"platen_seating = {seating!r}: 'trim' or 'touch'")
    return pos, rad, info
