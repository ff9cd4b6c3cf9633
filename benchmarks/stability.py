# encoding: utf-8
"""Largest stable time-step factor xi of the plugin's critical step (undamped leap-frog).

    yade_plugin/tbbm-yade -j2 benchmarks/stability.py OUT.jsonl [packing file|-] [xi ...]
    (environment DAMPING=alpha: NewtonIntegrator damping, default 0; dt = xi x dtCrit, dtCrit undamped)

The small random packing of the compression test (same radii, D 32 mm; ~1,000 spheres) bonded
with the case-48 bond (E_b 40 GPa, nu_b 0.2), small random velocities, damping 0, no collider after
bonding. For each xi: dt = xi x dtCrit, run 3000 steps and compare the total energy
(kinetic + bond) with its value after the first 100 steps; unstable when it grew by more than 10x.
"""
import json
import math
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import packings  # noqa: E402
import tbbm_yade  # noqa: E402
from yade import utils  # noqa: E402

out = sys.argv[1]
damping = float(os.environ.get('DAMPING', '0'))
SMALL_FILE = os.path.join(os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "tbbm", "packings",
                          "cyl_D32000um_H64000um_r1150-2710um_n0.3700_s1_fire-growth-1.csv")  # the generator's cache
path = sys.argv[2] if len(sys.argv) > 2 and sys.argv[2] != '-' else SMALL_FILE
xis = [float(x) for x in sys.argv[3:]] or [0.5, 0.8, 1.0, 1.2, 1.5, 2.0, 3.0]
pos, rad, meta = packings.load_random(path)
with open(out, 'a') as f:
    for xi in xis:
        O.resetThisScene()
        mat = O.materials.append(TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700, bondYoung=40e9, bondPoisson=0.2,
                                                   contactRadiusMultiplier=packings.ETA))
        made = tbbm_yade.bondedAssembly([tuple(p) for p in pos.tolist()], rad.tolist(), mat, damping=damping, safety=1.0)
        O.engines = [e for e in O.engines if not isinstance(e, Collider)]
        dtc = made['timeSteps']['dtCrit']
        O.dt = xi * dtc  # dtCrit without the damping factor (as a scene's dt_safety x critical step)
        rng = random.Random(7)
        for i, r in zip(made['ids'], rad):
            O.bodies[i].state.vel = Vector3(*[0.01 * rng.uniform(-1, 1) for _ in range(3)])
            O.bodies[i].state.angVel = Vector3(*[0.01 / r * rng.uniform(-1, 1) for _ in range(3)])
        O.run(100, True)
        e0 = utils.kineticEnergy() + tbbm_yade.bondEnergy(made)
        O.run(2900, True)
        e1 = utils.kineticEnergy() + tbbm_yade.bondEnergy(made)
        ok = bool(math.isfinite(e1) and e1 < 10 * e0)
        rec = {'kind': 'stability', 'xi': xi, 'damping': damping, 'dtCrit': dtc, 'dt': O.dt, 'dtBond': made['timeSteps']['dtBond'],
               'dtNetwork': made['timeSteps']['dtNetwork'], 'dtRayleigh': made['timeSteps']['dtRayleigh'],
               'bodies': len(O.bodies), 'bonds': made['bonds'], 'energy_100': e0, 'energy_3000': e1, 'stable': ok}
        print(json.dumps(rec), flush=True)
        f.write(json.dumps(rec) + '\n')
