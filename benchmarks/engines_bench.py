"""Reference engine (NumPy) and LIGGGHTS (liggghts_style/build/liggghts-tbbm) on the benchmark packings.

    .venv/bin/python benchmarks/engines_bench.py PACKING OUT.jsonl [--engines reference,liggghts]
                     [--seconds S] [--ranks 1,2] [--dt DT]

Same physical setup as benchmarks/yade_bench.py: the packing's spheres, bonds = every pair within
eta = 1.1 (r1 + r2) (explicit pairs), E_b 40 GPa, nu_b 0.2, particles 2700 kg/m^3, strengths inf,
contacts off, damping 0, no gravity, the same kind of small random initial velocities, dt (from
the YADE run when given, else 0.1 x the reference's critical step).

Reference: direct calls of tbbm.reference.bond.bond_step on all bonds plus a plain leap-frog
update of the particles (docs/bond-algorithm.md section 4 without damping), for a fixed number
of steps chosen after a warm-up so that a segment takes >= S s. LIGGGHTS: the deck of
tbbm.hosts.liggghts (fix bond/timoshenko with the explicit pairs, fix tbbm/leapfrog, pair_style
none), `mpirun -np N`; the time is LIGGGHTS's own "Loop time" (bond creation excluded).
"""
import math
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "python"))
import packings  # noqa: E402
from tbbm.harness.output import json_text  # noqa: E402
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.reference import bond as rbond  # noqa: E402
from tbbm.reference import engine as rengine  # noqa: E402
from tbbm.scene import scene_from_dict  # noqa: E402

V0 = 0.01
RHO, E_P, NU_P = 2700.0, 70e9, 0.25
E_B, NU_B = 40e9, 0.2


def parse(argv):
    opts = {"engines": "reference,liggghts", "seconds": "10", "ranks": "1,2", "dt": None}
    pos = []
    it = iter(argv)
    for a in it:
        if a.startswith("--"):
            opts[a[2:]] = next(it)
        else:
            pos.append(a)
    opts["packing"], opts["out"] = pos
    opts["engines"] = opts["engines"].split(",")
    opts["seconds"] = float(opts["seconds"])
    opts["ranks"] = [int(x) for x in opts["ranks"].split(",")]
    return opts


def make_scene(pos, rad, pairs, steps, dt):
    rng = np.random.default_rng(12345)
    vel = V0 * rng.uniform(-1, 1, (len(pos), 3))
    w = V0 / rad[:, None] * rng.uniform(-1, 1, (len(pos), 3))
    data = {
        "simulation": {"steps": int(steps), "dt": float(dt) if dt else "auto", "dt_safety": 0.1, "damping": 0.0,
                       "contacts": "off"},
        "bond": {"young": E_B, "poisson": NU_B, "contact_radius_multiplier": packings.ETA, "pairs": pairs.tolist()},
        "particle_material": {"density": RHO, "young": E_P, "poisson": NU_P},
        "particles": [{"pos": p.tolist(), "radius": float(r), "velocity": v.tolist(), "angular_velocity": o.tolist()}
                      for p, r, v, o in zip(pos, rad, vel, w)],
        "output": {"every": int(steps)},
    }
    return scene_from_dict(data, name="bench")


def write_deck(sc, lp, work, max_bonds):
    """tbbm.hosts.liggghts's deck, with max_bonds raised to the packing's largest bond count
    (the engine leaves the fix's default 16; the random paper packing has atoms with 18 bonds)."""
    deck = liggghts_engine.write_inputs(sc, lp, work)[0]  # the written paths, the deck first
    lines = deck.read_text().splitlines()
    lines = [l + " max_bonds %d" % max_bonds if l.startswith("fix b all bond/timoshenko") and max_bonds > 16 else l
             for l in lines]
    deck.write_text("\n".join(lines) + "\n")
    return deck


def reference_segment(prep, state, n):
    """n steps of bond_step + leap-frog; returns wall seconds."""
    sc, bonds, dt = prep.scene, prep.bonds, prep.dt
    pos, vel, w = state
    inv_m = 1.0 / sc.mass[:, None]
    inv_i = 1.0 / sc.inertia[:, None]
    t = time.perf_counter()
    for _ in range(n):
        f, m, _, _, _ = rbond.bond_step(bonds, pos, vel, w, dt, 0.0)
        vel += f * inv_m * dt
        pos += vel * dt
        w += m * inv_i * dt
    return time.perf_counter() - t


def main():
    o = parse(sys.argv[1:])
    pos, rad, _ = packings.get(o["packing"])
    pairs = packings.bond_pairs(pos, rad)
    out = open(o["out"], "a")
    base = {"packing": o["packing"], "bodies": len(pos), "interactions": len(pairs), "loadavg_before": os.getloadavg()[0]}
    t0 = time.perf_counter()
    scene = make_scene(pos, rad, pairs, 10, float(o["dt"]) if o["dt"] else None)
    prep = rengine.prepare(scene)
    print("scene + bonds: %.1f s, %d bonds, dt %.4g s" % (time.perf_counter() - t0, len(prep.bonds.a), prep.dt), flush=True)

    if "reference" in o["engines"]:
        state = (scene.pos.copy(), scene.velocity.copy(), scene.angular_velocity.copy())
        warm = reference_segment(prep, state, 3) / 3
        n = max(5, int(math.ceil(o["seconds"] / warm)))
        for rep in range(2):
            wall = reference_segment(prep, state, n)
            rec = dict(base, kind="reference", law="reference (NumPy)", threads=1, rep=rep, steps=n, seconds=wall,
                       dt=prep.dt, steps_per_s=n / wall, interaction_steps_per_s=n * len(pairs) / wall,
                       loadavg_after=os.getloadavg()[0])
            print(json_text(rec), flush=True)
            out.write(json_text(rec) + "\n")

    if "liggghts" in o["engines"]:
        ok, why = liggghts_engine.launcher_available()
        if not ok:
            rec = dict(base, kind="liggghts", law="liggghts", skipped=why)
            print(json_text(rec), flush=True)
            out.write(json_text(rec) + "\n")
            return
        steps = None
        max_bonds = int(np.bincount(pairs.ravel()).max())

        def timed_run(n_steps, np_):
            """(loop seconds from LIGGGHTS's log, process seconds) of one deck of n_steps."""
            sc = make_scene(pos, rad, pairs, n_steps, prep.dt)
            lp = liggghts_engine.prepare(sc)
            with tempfile.TemporaryDirectory(prefix="tbbm-bench-lig-") as tmp:
                deck = write_deck(sc, lp, Path(tmp), max_bonds)
                t = time.perf_counter()
                liggghts_engine.run_deck(deck, np_=np_)
                total = time.perf_counter() - t
                log = (Path(tmp) / "log.liggghts").read_text()
            loops = [float(x) for x in re.findall(r"Loop time of ([0-9.eE+-]+) on", log)]
            return (sum(loops) if loops else total), total

        for np_ in o["ranks"]:
            for rep in range(2):
                # a warm-up run fixes the step count (>= seconds) on the first rank count
                n_try = steps or 50
                wall, total = timed_run(n_try, np_)
                if steps is None:
                    steps = max(50, int(math.ceil(o["seconds"] * n_try / wall / 10.0) * 10))
                    print("liggghts warm-up: %d steps in %.2f s (process %.1f s) -> %d steps" % (n_try, wall, total, steps),
                          flush=True)
                    wall, total = timed_run(steps, np_)
                rec = dict(base, kind="liggghts", law="liggghts (MPI ranks)", threads=np_, rep=rep, steps=steps,
                           seconds=wall, process_seconds=total, dt=prep.dt, steps_per_s=steps / wall,
                           interaction_steps_per_s=steps * len(pairs) / wall, loadavg_after=os.getloadavg()[0])
                print(json_text(rec), flush=True)
                out.write(json_text(rec) + "\n")


main()
