"""The triaxial test's flexible membrane: a TBBM lattice on the specimen's cylindrical surface.

* :func:`membrane_section` -- the bond section of a lattice of spacing s that stretches like a real
  membrane of modulus E_m and thickness t_m (docs/triaxial.md);
* :func:`empty_membrane_data` -- the membrane alone, its ends free, under an internal pressure: the
  check of that equivalence against thin-shell theory, hoop strain p R / (E_m t_m).
"""
from __future__ import annotations

import math

from tbbm.cases.structures import FS, lattice_in_plane, lattice_section

#: a latex membrane of the laboratory's triaxial cell: about 1.4 MPa and 0.3 mm
LATEX = {"young": 1.4e6, "thickness": 3e-4, "density": 1000.0}
#: the bonds' Poisson's ratio (the lattice's own in-plane ratio is about 1/3 whatever it is)
BOND_POISSON = 0.3


def membrane_section(young: float, thickness: float, spacing: float, nu_bond: float = BOND_POISSON) -> dict:
    """Bond section (radius, young, poisson) of a triangular lattice of spacing s (m) whose membrane stiffness
    E t (N/m) is the membrane's E_m t_m, with the lattice's own in-plane Poisson's ratio (about 1/3).

    The radius is lattice_section's (its bending stiffness is a plate's of thickness t_m, D/C = t^2/12,
    negligible in a membrane); the bond modulus is then scaled so that C (1 - nu^2), with K2 and nu of the
    lattice (lattice_in_plane), equals E_m t_m exactly: lattice_section neglects K2 (about 1 % here).
    Also returns the lattice's E t, nu, and the edge bonds' section (half the modulus: half a strip)."""
    for key, v in (("membrane.young", young), ("membrane.thickness", thickness), ("membrane.spacing", spacing)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"{key} = {v!r}: must be > 0 and finite")
    sec = lattice_section(young, 1.0 / 3.0, thickness, spacing, nu_bond)
    lat = lattice_in_plane(sec["young"], nu_bond, sec["radius"], spacing)
    E_b = sec["young"] * young * thickness / lat["Et"]  # E t is linear in E_b; nu does not depend on it
    lat = lattice_in_plane(E_b, nu_bond, sec["radius"], spacing)
    return {"radius": sec["radius"], "young": E_b, "poisson": nu_bond, "Et": lat["Et"], "nu": lat["nu"],
            "edge_young": 0.5 * E_b}


def empty_membrane_data(pressure: float, radius: float = 0.025, length: float = 0.1, spacing: float = 0.0025,
                        membrane: dict = LATEX, tolerance: float = 1e-9) -> tuple[dict, dict]:
    """Scene data of the membrane alone on a cylinder (axis z, from z = 0 to length), its ends free, under
    an internal follower pressure (Pa, > 0 pushes outward), run to rest; records: the hoop strain of its
    middle rings (lateral_strain of the nodes between 40 and 60 % of the length) and the enclosed volume.
    Returns (data, section). The nodes carry the membrane's own mass (rho t_m per area); the static stop
    ends the run, so the mass only sets the time step and the damped approach."""
    if not pressure > 0:
        raise ValueError(f"membrane.pressure = {pressure!r}: must be > 0 (an internal pressure)")
    sec = membrane_section(membrane["young"], membrane["thickness"], spacing)
    area_per_node = math.sqrt(3.0) / 2.0 * spacing ** 2
    mass = membrane["density"] * membrane["thickness"] * area_per_node
    data = {
        "simulation": {"duration": 1e6, "damping": 0.8, "dt_safety": 0.9, "static_tolerance": tolerance},
        "bond": {"young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": FS, "radius": sec["radius"]},
        "sections": [{"name": "edge", "young": sec["edge_young"]}],
        "members": [{"name": "membrane", "kind": "lattice", "surface": "cylinder", "surface_radius": radius,
                     "length": length, "spacing": spacing, "centre": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                     "edge_section": "edge", "node_mass": mass, "node_inertia": mass * sec["radius"] ** 2}],
        "groups": [{"name": "middle", "axis": "z", "between": [0.4, 0.6]}],
        "loads": [{"node_set": "membrane.all", "kind": "pressure", "value": pressure}],
        "records": [{"name": "hoop_strain", "kind": "lateral_strain", "group": "middle", "axis": "z"},
                    {"name": "volume", "kind": "enclosed_volume", "member": "membrane"}],
        "output": {"every": 200},
    }
    return data, sec


def hoop_strain(pressure: float, radius: float, young_thickness: float) -> float:
    """Thin cylinder, ends free (no axial stress): eps_hoop = p R / (E t) [-]."""
    return pressure * radius / young_thickness
