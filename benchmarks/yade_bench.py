# encoding: utf-8
"""YADE benchmark: the TBBM Law2 against YADE's Law2_ScGeom6D_CohFrictPhys_CohesionMoment.

Run by benchmarks/run.sh through the plugin's wrapper (one yade process per packing and thread
count; the laws live in separate scenes of the same process and their timed segments alternate,
so that a change of machine load hits all alike). Laws: tbbm (the plugin's law through
tbbm_yade.bondedAssembly, Ig2_Sphere_Sphere_ScGeom6D as for CohFrict), tbbm_scgeom (the same law
with Ig2_Sphere_Sphere_ScGeom), tbbm_lean (with the plugin's Ig2_Sphere_Sphere_TbbmGeom), cohfrict.

    yade_plugin/tbbm-yade -jN benchmarks/yade_bench.py PACKING OUT.jsonl [--reps R] [--seconds S]
                          [--timing-steps M] [--laws tbbm,tbbm_scgeom,tbbm_lean,cohfrict]

Setup, the same for all laws: the spheres of PACKING (benchmarks/packings.py), bonded in one
bonding step (every pair within eta = 1.1 (r1 + r2)), then the collider is removed from
O.engines (no new interactions: the bonded set is fixed), NewtonIntegrator(damping=0), no
gravity, small random initial velocities (|v| <= V0, |w| <= V0 / r, same seed for both laws),
nothing breaks (TBBM strengths inf; CohFrict cohesion 1e30 Pa), the same dt (XI x the plugin's
critical step). Engines per step: ForceResetter, InteractionLoop(Ig2, Ip2, Law2), NewtonIntegrator.

CohFrict stiffness matched to the TBBM beam between equal spheres (radius r, L0 = 2r, E_b,
nu_b = 0.2 so Phi = 2): kn = E_c r = K1 = E_b pi r / 2 -> E_c = E_b pi / 2; ks/kn = K2/K1 = 0.25
-> CohFrictMat.poisson = 0.25; kr = alphaKr ks r^2 = K5 = E_b pi r^3 / 4 -> alphaKr = 2;
ktw = alphaKtw ks r^2 = K4 = G_b pi r^3 / 4 -> alphaKtw = 2 / (2 (1 + nu_b)) = 0.8333.

Each timed segment runs the same fixed number of steps for every law, chosen after a warm-up so
that the fastest law needs >= 1.1 S seconds (so every segment takes >= S s unless the load drops). Writes one JSON line per segment to OUT.jsonl; with
--timing-steps M, then O.timingEnabled for M more steps of each law and the per-engine times.
"""
import json
import math
import os
import random
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import packings  # noqa: E402
import tbbm_yade  # noqa: E402
from yade import utils  # noqa: E402

V0 = 0.01          # m/s, largest initial velocity component
XI = 0.1           # dt = XI x dtCrit (the plugin's critical step of the bonded packing)
E_P, NU_P, RHO = 70e9, 0.25, 2700.0   # particles (uniaxial case): Pa, -, kg/m^3
E_B, NU_B = 40e9, 0.2                 # bond (case 48): Pa, -


def parse(argv):
    opts = {'reps': 3, 'seconds': 10.0, 'timing_steps': 0, 'laws': 'tbbm,tbbm_scgeom,tbbm_lean,tbbm_engine,cohfrict'}
    pos = []
    it = iter(argv)
    for a in it:
        if a.startswith('--'):
            opts[a[2:].replace('-', '_')] = next(it)
        else:
            pos.append(a)
    opts['packing'], opts['out'] = pos
    opts['reps'], opts['seconds'], opts['timing_steps'] = int(opts['reps']), float(opts['seconds']), int(opts['timing_steps'])
    opts['laws'] = opts['laws'].split(',')
    return opts


def set_velocities(ids, radii, seed=12345):
    rng = random.Random(seed)
    for i, r in zip(ids, radii):
        b = O.bodies[i]
        b.state.vel = Vector3(*[V0 * rng.uniform(-1, 1) for _ in range(3)])
        b.state.angVel = Vector3(*[V0 / r * rng.uniform(-1, 1) for _ in range(3)])


def drop_collider():
    O.engines = [e for e in O.engines if not isinstance(e, Collider)]


def bond_in_one_step(bo1, ig2, ip2, law, dt):
    """Engines for one bonded packing; bond in a 1e-12 s step at the enlarged range, then drop the
    range and the collider (no new contacts in the benchmark) and set dt."""
    O.engines = [ForceResetter(), InsertionSortCollider([bo1]), InteractionLoop([ig2], [ip2], [law]),
                 NewtonIntegrator(damping=0.0)]
    O.dt = 1e-12
    O.step()
    bo1.aabbEnlargeFactor = ig2.interactionDetectionFactor = -1
    drop_collider()
    O.dt = dt


def tbbm_material():
    return O.materials.append(TimoshenkoBondMat(young=E_P, poisson=NU_P, density=RHO, frictionAngle=math.atan(0.5),
                                                bondYoung=E_B, bondPoisson=NU_B, contactRadiusMultiplier=packings.ETA,
                                                label='tbbm'))


def build_tbbm(pos, rad):
    """tbbm_yade.bondedAssembly (Ig2_Sphere_Sphere_ScGeom6D, as for CohFrict), collider removed."""
    made = tbbm_yade.bondedAssembly(pos, rad, tbbm_material(), damping=0.0, safety=XI, route='law2')
    drop_collider()
    return made


def build_tbbm_scgeom(pos, rad, dt, lean=False):
    """The same bonded assembly with Ig2_Sphere_Sphere_ScGeom (all the TBBM law reads; the
    CohFrict law needs ScGeom6D's relative rotations), or with the plugin's lean
    Ig2_Sphere_Sphere_TbbmGeom (lean=True: no ScGeom::precompute on existing interactions),
    collider removed."""
    mat = tbbm_material()
    ids = [O.bodies.append(utils.sphere(tuple(p), float(r), material=mat)) for p, r in zip(pos, rad)]
    bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=packings.ETA)
    ig2 = (Ig2_Sphere_Sphere_TbbmGeom if lean else Ig2_Sphere_Sphere_ScGeom)(interactionDetectionFactor=packings.ETA)
    ip2 = Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(setBonds=True)
    law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
    bond_in_one_step(bo1, ig2, ip2, law, dt)
    return {'ids': ids, 'law': law, 'bonds': ip2.nBondsCreated}


def build_tbbm_engine(pos, rad, dt):
    """The bond-engine route: TbbmBondEngine over the flat bond array (bondInRange, the same pairs),
    no collider and no InteractionLoop (nothing breaks, no contacts): ForceResetter, engine, Newton."""
    made = tbbm_yade.bondedAssembly(pos, rad, tbbm_material(), damping=0.0, safety=XI, route='engine', contacts=False)
    O.dt = dt
    return {'ids': made['ids'], 'engine': made['engine'], 'bonds': made['bonds']}


def build_cohfrict(pos, rad, dt):
    mat = O.materials.append(CohFrictMat(young=E_B * math.pi / 2, poisson=0.25, density=RHO, frictionAngle=math.atan(0.5),
                                         isCohesive=True, momentRotationLaw=True, normalCohesion=1e30, shearCohesion=1e30,
                                         alphaKr=2.0, alphaKtw=1.0 / (1.0 + NU_B), etaRoll=-1, etaTwist=-1, fragile=False,
                                         label='cohfrict'))
    ids = [O.bodies.append(utils.sphere(tuple(p), float(r), material=mat)) for p, r in zip(pos, rad)]
    bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=packings.ETA)
    ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=packings.ETA)
    ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)
    law = Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True)
    bond_in_one_step(bo1, ig2, ip2, law, dt)
    return {'ids': ids, 'law': law}


def n_real():
    return sum(1 for I in O.interactions if I.isReal)


def main():
    opts = parse(sys.argv[1:])
    pos, rad, meta = packings.get(opts['packing'])
    pos = [tuple(p) for p in pos.tolist()]
    rad = rad.tolist()
    scenes = {}
    home = O.thisScene
    t0 = time.time()
    # TBBM first (its critical step fixes dt for both)
    made = build_tbbm(pos, rad)
    dt = O.dt
    set_velocities(made['ids'], rad)
    scenes['tbbm'] = {'scene': home, 'bodies': len(O.bodies), 'interactions': n_real(), 'bonds': made['bonds'],
                      'timeSteps': dict(made['timeSteps'])}
    for law in opts['laws']:
        if law == 'tbbm':
            continue
        sid = O.addScene()
        O.switchToScene(sid)
        if law in ('tbbm_scgeom', 'tbbm_lean'):
            made = build_tbbm_scgeom(pos, rad, dt, lean=(law == 'tbbm_lean'))
            nb = made['bonds']
        elif law == 'tbbm_engine':
            made = build_tbbm_engine(pos, rad, dt)
            nb = made['bonds']
        elif law == 'cohfrict':
            made = build_cohfrict(pos, rad, dt)
            nb = sum(1 for I in O.interactions if I.isReal and I.phys.cohesionBroken is False)
        else:
            raise ValueError('law %r: tbbm, tbbm_scgeom, tbbm_lean, tbbm_engine or cohfrict' % law)
        set_velocities(made['ids'], rad)
        scenes[law] = {'scene': sid, 'bodies': len(O.bodies), 'interactions': n_real(), 'bonds': nb}
        O.switchToScene(home)
    laws = [l for l in opts['laws'] if l in scenes]
    setup_s = time.time() - t0
    print('setup %.1f s: %s' % (setup_s, {l: (scenes[l]['bodies'], scenes[l]['interactions']) for l in laws}), flush=True)

    def timed(law, n):
        O.switchToScene(scenes[law]['scene'])
        t = time.perf_counter()
        O.run(n, True)
        return time.perf_counter() - t

    # warm-up: 20 steps each, then the step count for >= seconds of the slower law
    rate = {}
    for law in laws:
        timed(law, 5)
        rate[law] = 20 / timed(law, 20)
    # the fastest law must take >= seconds too (10 % margin for load changes): every segment >= seconds
    nsteps = int(math.ceil(1.1 * opts['seconds'] * max(rate.values()) / 10.0) * 10)
    print('warm-up steps/s %s -> %d steps per segment' % ({l: round(r, 2) for l, r in rate.items()}, nsteps), flush=True)
    with open(opts['out'], 'a') as out:
        for rep in range(opts['reps']):
            order = laws if rep % 2 == 0 else laws[::-1]
            for law in order:
                load0 = os.getloadavg()[0]
                wall = timed(law, nsteps)
                s = scenes[law]
                rec = {'kind': 'yade', 'packing': opts['packing'], 'threads': O.numThreads, 'law': law,
                       'rep': rep, 'steps': nsteps, 'seconds': wall, 'bodies': s['bodies'], 'interactions': s['interactions'],
                       'bonds': s['bonds'], 'dt': dt, 'loadavg_before': load0, 'loadavg_after': os.getloadavg()[0],
                       'steps_per_s': nsteps / wall, 'interaction_steps_per_s': nsteps * s['interactions'] / wall,
                       'bond_steps_per_s': nsteps * s['bonds'] / wall,
                       'iter': O.iter, 'setup_s': setup_s}
                if law == 'tbbm_engine':
                    rec['timeSteps'] = scenes['tbbm']['timeSteps']
                    eng = [e for e in O.engines if isinstance(e, TbbmBondEngine)][0]
                    rec['intact'] = eng.nIntact
                    rec['memory'] = dict(eng.memory())
                elif law.startswith('tbbm'):
                    rec['timeSteps'] = scenes['tbbm']['timeSteps']
                    rec['intact'] = sum(1 for I in O.interactions if I.isReal and I.phys.intact)
                else:
                    rec['intact'] = sum(1 for I in O.interactions if I.isReal and not I.phys.cohesionBroken)
                print(json.dumps(rec), flush=True)
                out.write(json.dumps(rec) + '\n')
        # the TBBM variants differ only in the Ig2 (the law takes the motion from the bodies' states):
        # after the same steps from the same start their particles must be at the same places
        tb = [l for l in laws if l.startswith('tbbm')]
        if len(tb) > 1:
            ref = None
            for law in tb:
                O.switchToScene(scenes[law]['scene'])
                p = [tuple(b.state.pos) + tuple(b.state.angVel) for b in O.bodies]
                if ref is None:
                    ref, it0 = p, O.iter
                    continue
                dev = max(abs(a - b) for u, v in zip(ref, p) for a, b in zip(u, v))
                rec = {'kind': 'variant_check', 'packing': opts['packing'], 'threads': O.numThreads, 'law': law,
                       'against': tb[0], 'iter': O.iter, 'iter_ref': it0, 'max_abs_diff_pos_angvel': dev}
                print(json.dumps(rec), flush=True)
                out.write(json.dumps(rec) + '\n')
        if opts['timing_steps'] > 0:
            for law in laws:
                O.switchToScene(scenes[law]['scene'])
                O.timingEnabled = True
                for e in O.engines:
                    e.execTime = 0
                    e.execCount = 0
                t = time.perf_counter()
                O.run(opts['timing_steps'], True)
                wall = time.perf_counter() - t
                eng = [{'engine': type(e).__name__, 'ns': e.execTime, 'count': e.execCount} for e in O.engines]
                O.timingEnabled = False
                rec = {'kind': 'yade_timing', 'packing': opts['packing'], 'threads': O.numThreads, 'law': law,
                       'steps': opts['timing_steps'], 'seconds': wall,
                       'interactions': scenes[law]['interactions'], 'engines': eng}
                print(json.dumps(rec), flush=True)
                out.write(json.dumps(rec) + '\n')


main()
