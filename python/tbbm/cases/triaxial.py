"""The triaxial test's flexible membrane: a TBBM lattice on the specimen's cylindrical surface.

* :func:`membrane_section` -- the bond section of a lattice of spacing s that stretches like a real
  membrane of modulus E_m and thickness t_m (docs/triaxial.md);
* :func:`empty_membrane_data` -- the membrane alone, its ends free, under an internal pressure: the
  check of that equivalence against thin-shell theory, hoop strain p R / (E_m t_m).
"""
from __future__ import annotations

import math

import numpy as np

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


# ----------------------------------------------------------------------------- the triaxial specimen

#: sand grains: a quartz-like density, a Young's modulus reduced from quartz's 70 GPa to 1 GPa (the
#: Hertz stiffness ratio E/sigma_3 stays above 5,000 at 200 kPa, and the critical step grows by 8x),
#: sliding and rolling friction as DEM studies of sand use (Cil & Alshibli 2014: 0.5, 0.1)
SAND = {"young": 1e9, "poisson": 0.25, "density": 2650.0, "friction": 0.5, "rolling_friction": 0.1,
        "restitution": 0.5}
#: sand specimens, D/H = 1/2, radii uniform in [1, 2] mm (a coarse sand): name -> (diameter, height) m;
#: about 2.5k, 7.5k and 30k grains at the dense packing's porosity
SAND_SIZES = {"tiny": (0.035, 0.070), "small": (0.050, 0.100), "medium": (0.080, 0.160)}
SAND_RADII = (1.0e-3, 2.0e-3)
#: the membrane nodes' contact with the grains: a rubber-like soft contact, ten times softer than the
#: grains (the membrane's in-plane stiffness is the lattice's, not this), frictional as the grains
MEMBRANE_CONTACT = {"contact_young": 1e8, "contact_poisson": 0.45, "friction": 0.5, "rolling_friction": 0.0,
                    "restitution": 0.5}


def membrane_geometry(specimen_radius: float, height: float, r_min: float, node_radius_over_spacing: float = 0.5) -> dict:
    """The membrane lattice around a specimen of radius R (m) and height H (m) whose smallest grain has
    radius r_min (m): spacing s = 3 r_min, nodes of radius a = node_radius_over_spacing x s (0.5: they touch
    their neighbours, so the largest hole, 0.155 s/2 = 0.23 r_min across, stops every grain at rest; 1/sqrt 3:
    each node reaches its triangles' centres, no hole at rest), node centres on R_m = R + a (the nodes
    touch the outermost grains' surfaces). Returns spacing, node_radius, radius (R_m)."""
    s = 3.0 * r_min
    a = node_radius_over_spacing * s
    return {"spacing": s, "node_radius": a, "radius": specimen_radius + a}


def triaxial_data(confining: float, packing_file: str, diameter: float, height: float, r_min: float,
                  grains: dict = SAND, membrane: dict = LATEX, isotropic_time: float = 0.03,
                  strain_rate: float = 1.0, max_strain: float = 0.15, dt_safety: float = 0.4,
                  damping: float = 0.7, snapshot_strains=(0.0, 0.05, 0.10, 0.15),
                  node_radius_over_spacing: float = 0.5) -> tuple[dict, dict]:
    """Scene data of a drained triaxial test on an unbonded packing (axis z, base z = 0) inside a TBBM
    membrane, and a dict of what the analysis needs (areas, radii, stage times, the membrane section).

    Stages: isotropic, 0 <= t < isotropic_time: the confining pressure on the membrane (a follower
    pressure, ramped over a third of the stage) and the force sigma_3 A on the top platen (A = pi R^2
    of the specimen), free to move (a force-driven wall), the bottom platen fixed, Cundall damping on;
    shearing, from isotropic_time on: the top platen closes at strain_rate x H, the pressure held,
    no damping beyond the contacts' own. The membrane's end rings are carried by the platens (sealed),
    the platens touch only the grains. The pressure acts on the lattice at radius R_m > R, so it is
    sigma_3 R / R_m there: the radial force per unit height, 2 pi R sigma_3, is the one a pressure
    sigma_3 puts on the specimen's surface."""
    for key, v in (("confining", confining), ("isotropic_time", isotropic_time), ("strain_rate", strain_rate),
                   ("max_strain", max_strain)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"triaxial.{key} = {v!r}: must be > 0 and finite")
    if not 0.5 <= node_radius_over_spacing <= 1.0:
        raise ValueError(f"membrane.node_radius_over_spacing = {node_radius_over_spacing!r}: must be in [0.5, 1] "
                         "(below 0.5 the nodes leave gaps between them)")
    R = 0.5 * diameter
    geo = membrane_geometry(R, height, r_min, node_radius_over_spacing)
    from tbbm.scene.packing import load_packing
    mean_radius = float(np.mean(load_packing(packing_file)[1]))
    s = geo["spacing"]
    sec = membrane_section(membrane["young"], membrane["thickness"], s)
    if sec["radius"] >= 0.5 * geo["node_radius"]:
        raise ValueError(f"membrane.thickness = {membrane['thickness']!r}: its bonds (radius {sec['radius']:.3g} m) "
                         f"must be thinner than half the lattice's node radius ({geo['node_radius']:.3g} m)")
    area = math.pi * R * R
    rate_velocity = strain_rate * height
    shear_time = max_strain / strain_rate
    duration = isotropic_time + 1.02 * shear_time
    data = {
        "simulation": {"duration": duration, "dt": "auto", "dt_safety": dt_safety, "damping": damping,
                       "damping_until": isotropic_time, "contacts": "on"},
        "bond": {"young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": FS, "radius": sec["radius"],
                 "pairs": []},
        "sections": [{"name": "edge", "young": sec["edge_young"]}],
        "particle_material": dict(grains),
        "packing": {"file": packing_file, "seating": "none"},
        "members": [{"name": "membrane", "kind": "lattice", "surface": "cylinder", "surface_radius": geo["radius"],
                     "length": height, "spacing": s, "centre": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
                     "edge_section": "edge", "particle_radius": geo["node_radius"], **MEMBRANE_CONTACT}],
        "walls": [
            {"name": "bottom", "normal": "+z", "touches": "grains", "carries": ["membrane.start"],
             "young": grains["young"], "poisson": grains["poisson"], "friction": grains["friction"],
             "restitution": grains["restitution"]},
            {"name": "top", "normal": "-z", "touches": "grains", "carries": ["membrane.end"],
             "force": confining * area, "force_until": isotropic_time, "velocity": [0.0, 0.0, -rate_velocity],
             "young": grains["young"], "poisson": grains["poisson"], "friction": grains["friction"],
             "restitution": grains["restitution"]},
        ],
        "loads": [{"node_set": "membrane.all", "kind": "pressure", "value": -confining * R / geo["radius"],
                   "ramp": isotropic_time / 3.0}],
        "records": [
            {"name": "stress_bottom", "kind": "wall_stress", "wall": "bottom", "area": area},
            {"name": "stress_top", "kind": "wall_stress", "wall": "top", "area": area},
            {"name": "gap", "kind": "wall_gap", "walls": ["bottom", "top"]},
            {"name": "strain", "kind": "wall_strain", "walls": ["bottom", "top"]},
            {"name": "volume", "kind": "enclosed_volume", "member": "membrane"},
            {"name": "platen_contacts", "kind": "wall_contacts", "walls": ["bottom", "top"]},
            # the force the top platen needs to carry the membrane's end ring: minus the membrane's axial force
            {"name": "membrane_axial", "kind": "reaction", "node_set": "membrane.end", "axis": "z"},
            # the grains' outward push on the membrane: their mean radial stress on it
            {"name": "membrane_radial", "kind": "radial_contact_force", "node_set": "membrane.all", "axis": "z"},
        ],
        "output": {"every": 2000, "record_every_time": isotropic_time / 100.0,
                   "snapshots": [isotropic_time + e / strain_rate for e in snapshot_strains]},
    }
    info = {"confining": confining, "area": area, "density": grains["density"], "mean_diameter": 2.0 * mean_radius, "radius": R, "height": height, "membrane": geo, "section": sec,
            "isotropic_time": isotropic_time, "strain_rate": strain_rate, "membrane_young": membrane["young"],
            "membrane_thickness": membrane["thickness"]}
    return data, info


# ----------------------------------------------------------------------------- the rigid-wall boundary

def box_side(diameter: float) -> float:
    """m: the side B of a square of the cylinder specimen's cross-section area, B = sqrt(pi) D / 2."""
    return math.sqrt(math.pi) * 0.5 * diameter


def box_triaxial_data(confining: float, packing_file: str, side: float, height: float, grains: dict = SAND,
                      isotropic_time: float = 0.03, strain_rate: float = 1.0, max_strain: float = 0.15,
                      dt_safety: float = 0.4, damping: float = 0.7, lateral_force_scale: float = 1.0) -> tuple[dict, dict]:
    """Scene data of the same drained triaxial test between rigid walls: a square prism of side B (m,
    axis z, base z = 0) of the grains in `packing_file`, a fixed bottom platen and a top one as in
    triaxial_data (the force sigma_3 B^2 in the isotropic stage, then closing at strain_rate x H), and
    four frictionless lateral walls, each force-driven through the whole run by sigma_3 B H times
    lateral_force_scale (-): the walls then hold sigma_3 on the faces' initial area, and the analysis reads
    the lateral stress they hold on the current area (tbbm.analysis.triaxial.box_curves). Returns
    (data, info) as triaxial_data does."""
    for key, v in (("confining", confining), ("isotropic_time", isotropic_time), ("strain_rate", strain_rate),
                   ("max_strain", max_strain), ("side", side), ("lateral_force_scale", lateral_force_scale)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"triaxial.{key} = {v!r}: must be > 0 and finite")
    from tbbm.scene.packing import load_packing

    mean_radius = float(np.mean(load_packing(packing_file)[1]))
    area = side * side
    lateral_force = confining * side * height * lateral_force_scale
    platen = {"young": grains["young"], "poisson": grains["poisson"], "friction": grains["friction"],
              "restitution": grains["restitution"]}
    lateral = dict(platen, friction=0.0, force=lateral_force)
    data = {
        "simulation": {"duration": isotropic_time + 1.02 * max_strain / strain_rate, "dt": "auto",
                       "dt_safety": dt_safety, "damping": damping, "damping_until": isotropic_time, "contacts": "on"},
        "bond": {"pairs": []},  # unbonded grains
        "particle_material": dict(grains),
        "packing": {"file": packing_file, "seating": "none"},
        "walls": [
            {"name": "bottom", "normal": "+z", **platen},
            {"name": "top", "normal": "-z", "force": confining * area, "force_until": isotropic_time,
             "velocity": [0.0, 0.0, -strain_rate * height], **platen},
            {"name": "xlo", "normal": "+x", **lateral}, {"name": "xhi", "normal": "-x", **lateral},
            {"name": "ylo", "normal": "+y", **lateral}, {"name": "yhi", "normal": "-y", **lateral},
        ],
        "records": [
            {"name": "stress_bottom", "kind": "wall_stress", "wall": "bottom", "area": area},
            {"name": "stress_top", "kind": "wall_stress", "wall": "top", "area": area},
            {"name": "gap", "kind": "wall_gap", "walls": ["bottom", "top"]},
            {"name": "strain", "kind": "wall_strain", "walls": ["bottom", "top"]},
            {"name": "gap_x", "kind": "wall_gap", "walls": ["xlo", "xhi"]},
            {"name": "gap_y", "kind": "wall_gap", "walls": ["ylo", "yhi"]},
            {"name": "force_x", "kind": "wall_force", "walls": ["xlo", "xhi"]},
            {"name": "force_y", "kind": "wall_force", "walls": ["ylo", "yhi"]},
            {"name": "platen_contacts", "kind": "wall_contacts", "walls": ["bottom", "top"]},
        ],
        "output": {"every": 2000, "record_every_time": isotropic_time / 100.0},
    }
    info = {"confining": confining, "area": area, "side": side, "density": grains["density"],
            "mean_diameter": 2.0 * mean_radius, "height": height, "isotropic_time": isotropic_time,
            "strain_rate": strain_rate, "lateral_force": lateral_force}
    return data, info


# ----------------------------------------------------------------------------- the bonded concrete cylinder

#: the concrete test's stages: a short damped isotropic stage (the bonded specimen is elastic there: its
#: axial oscillation against the force-driven platen has a period of about 0.2 ms at medium size) and
#: shearing at the uniaxial test's strain rate and damping, so fc(0) is the uniaxial test's reading
CONCRETE_STAGES = {"isotropic_time": 2e-3, "strain_rate": 1.0, "damping": 0.5, "xi": 0.8, "max_strain": 0.02}

#: the peak rules act only beyond this platen strain from the start (-): past the isotropic stage's own
#: (sigma_2 / E at most 0.2 fc(0) / Ec, 4e-4 for case 48) and the seating
CONCRETE_MIN_STRAIN = 1e-3


def specimen_indices_between(packing_pos: np.ndarray, packing_radius: np.ndarray, z_bottom: float, z_top: float,
                             between) -> list:
    """Indices of the specimen's particles (centres (n, 3) m) strictly between two fractions of the height
    z_bottom..z_top: a gauge group of grains only (a region group would also take the membrane's nodes)."""
    f = (packing_pos[:, 2] - z_bottom) / (z_top - z_bottom)
    return np.flatnonzero((f > between[0]) & (f < between[1])).tolist()


def concrete_triaxial_data(confining: float, size: str = "medium", case=48, packing_seed: int = 1, seed: int = 1,
                           membrane: dict = LATEX, isotropic_time: float = CONCRETE_STAGES["isotropic_time"],
                           strain_rate: float = CONCRETE_STAGES["strain_rate"],
                           damping: float = CONCRETE_STAGES["damping"], xi: float = CONCRETE_STAGES["xi"],
                           max_strain: float = CONCRETE_STAGES["max_strain"], snapshot_strains=()) -> tuple[dict, dict]:
    """Scene data of the triaxial test of the paper's bonded concrete cylinder (tbbm.cases.uniaxial: Tables
    2-3 of `case`, the `size` cylinder trimmed flat, truncated strengths) inside triaxial_data's membrane,
    platens and records, at a confining pressure sigma_2 >= 0 (Pa; 0: the same specimen unconfined, its
    fc(0)). Differences from the sand's scene: the grains are bonded by eta (the membrane has its own
    [[sections]], unbreakable); the platens are the uniaxial test's (the particles' elastic constants, mu
    1.0); damping acts through the whole run and dt is xi times the critical step, as in the uniaxial test;
    the top platen's force grows with the membrane's pressure (both ramped over a third of the isotropic
    stage: a hydrostatic load path, no step load); the run stops by the uniaxial test's peak rules on the
    bottom platen's stress (beyond CONCRETE_MIN_STRAIN, or at max_strain); broken bonds and the grains'
    gauge strain are recorded. Returns (data, info)."""
    from tbbm.cases import uniaxial as ux
    from tbbm.scene import packing as pk
    from tbbm.scene.specimen import seat_packing

    if not (confining >= 0 and math.isfinite(confining)):
        raise ValueError(f"triaxial.confining = {confining!r}: must be >= 0 Pa and finite")
    if size not in pk.SPECIMEN_SIZES:
        raise ValueError(f"--size {size!r}: unknown concrete size (known: {', '.join(pk.SPECIMEN_SIZES)})")
    d, h = pk.SPECIMEN_SIZES[size]
    pos, rad, meta, path = pk.cached_cylinder_packing(d, h, *pk.PAPER_RADII, porosity=0.37, seed=packing_seed)
    pos, rad, seat = seat_packing(pos, rad, {k: v for k, v in meta.items() if k != "cache_hit"}, "trim")
    # triaxial_data writes the membrane, platens, stages and records; a placeholder pressure when unconfined
    data, info = triaxial_data(confining if confining > 0 else 1.0, str(path), d, h, pk.PAPER_RADII[0],
                               membrane=membrane, isotropic_time=isotropic_time, strain_rate=strain_rate,
                               max_strain=max_strain, dt_safety=xi, damping=damping,
                               snapshot_strains=snapshot_strains)
    info["confining"] = confining
    p = dict(ux.TABLE2, **ux.case_parameters(case))
    sec = info["section"]
    unbreakable = {"tensile_strength": "inf", "compressive_strength": "inf", "shear_strength": "inf",
                   "strength_cov": [0.0, 0.0, 0.0]}
    data["sections"] = [
        {"name": "membrane", "young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": FS,
         "radius": sec["radius"], **unbreakable},
        {"name": "edge", "young": sec["edge_young"], "poisson": sec["poisson"], "shear_form_factor": FS,
         "radius": sec["radius"], **unbreakable}]
    # the membrane's nodes take the concrete's own contact material, so the platens may touch them as well
    # as the grains (walls meet one contact material): the nodes beside the end rings then rest on the
    # platens instead of being pressed past them into the gap at the specimen's trimmed edge
    member = data["members"][0]
    for key in MEMBRANE_CONTACT:
        member.pop(key)
    member["section"] = "membrane"
    tables = ux.specimen_tables(p)
    data["bond"] = tables["bond"]
    data["particle_material"] = tables["particle_material"]
    data["packing"] = {"cylinder": size, "seed": packing_seed, "porosity": 0.37, "seating": "trim"}
    data["simulation"].update(damping=damping, seed=seed)
    del data["simulation"]["damping_until"]
    for wall in data["walls"]:
        wall.update(tables["platen"], touches="all")
    top = data["walls"][1]
    # the platen's force ramped as the pressure is: landing as a step load its stress overshot sigma_2 (twice
    # it undamped) and the peak rules, reading the stress from the start, stopped a run at 0.2 fc(0) in the
    # isotropic stage
    top.update(force=confining * info["area"], force_ramp=isotropic_time / 3.0)
    if confining == 0:  # unconfined: no pressure; the isotropic stage only waits, the platen at rest on the ends
        data["loads"] = []
    # the end rings sealed onto the platens' rims, as a cell's O-rings hold them: fixed radially too (the
    # pressure, 10-30 times the sand's, otherwise pushes them inward under the specimen's trimmed edge)
    data["supports"] = [{"node_set": f"membrane.{end}", "fixed": "xy"} for end in ("start", "end")]
    z_bottom, z_top = seat["z_bottom"], seat["z_top"]
    data["groups"] = [{"name": name, "indices": specimen_indices_between(pos, rad, z_bottom, z_top, between)}
                      for name, between in (("gauge_low", (0.2, 0.3)), ("gauge_high", (0.7, 0.8)))]
    data["records"] += [
        {"name": "strain_gauge", "kind": "group_strain", "groups": ["gauge_low", "gauge_high"]},
        {"name": "broken", "kind": "broken_bonds"},
        {"name": "broken_tensile", "kind": "broken_bonds", "mode": "tensile"},
        {"name": "broken_compressive", "kind": "broken_bonds", "mode": "compressive"},
        {"name": "broken_shear", "kind": "broken_bonds", "mode": "shear"},
    ]
    data["output"]["record_every_time"] = ux.RECORD_STRAIN / strain_rate
    data["stop"] = {"stress": "stress_bottom", "strain": "strain", "drop": ux.STOP["drop"],
                    "strain_factor": ux.STOP["strain_factor"], "min_strain": CONCRETE_MIN_STRAIN,
                    "max_strain": max_strain}
    info.update(grains=int(len(rad)), density=p["rho"], case=case, size=size, packing=str(path),
                bonds_expected=None, table=p)
    return data, info
