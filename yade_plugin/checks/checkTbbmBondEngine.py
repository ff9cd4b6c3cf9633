# encoding: utf-8
# Check (YADE --check style: raises on failure) of the bond-engine route (TbbmBondEngine) against the
# Law2 route on a breaking cluster, O.save/O.load continuation, the bond arrays, VTK export and bad input.
#
# 1. Same cluster (6 x 6 x 6 jittered spheres pulled apart by an initial velocity field, strengths
#    low enough that about a tenth of the bonds break, Hertz-Mindlin after breakage), once per route,
#    1200 steps: the same bonds break at the same iterations in the same modes and the particles end
#    at the same places to round-off (tolerance 1e-9 r: the routes sum each body's loads in another
#    order, so they differ by a few ulps per step, far below that; a bond whose stress crossed its
#    strength in a different step would move particles by ~1e-6 r and fail the check).
# 2. Engine route: 600 steps, O.save, 600 more steps; O.load of the file, 600 steps: bit for bit the
#    same positions, angular velocities and bond state; bonds broken before the save stay broken.
# 3. Bonded pairs cost the InteractionLoop nothing: no interaction holds an engine bond, intact or broken
#    (the engine computes a broken bond's contact itself).
# 4. Bad input raises ValueError naming the attribute or body before any step.
# Also: the bulk accessors of the bodies' state (bodyPositions, ...Velocities, ...Orientations, ...Loads)
#    give bit for bit what the Python look-ups give.
# Run:  yade_plugin/tbbm-yade [-j2] yade_plugin/checks/checkTbbmBondEngine.py
from __future__ import print_function
import math
import os
import tempfile

import numpy as np
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM bond engine', globals())


R = 1e-3  # m, mean radius
STEPS = 1200


def cluster():
	rng = np.random.default_rng(7)
	pos, rad = [], []
	for i in range(6):
		for j in range(6):
			for k in range(6):
				pos.append(tuple(np.array([i, j, k]) * 2 * R + rng.uniform(-0.05, 0.05, 3) * R))
				rad.append(R * (1 + 0.05 * rng.uniform(-1, 1)))
	vel = [tuple(rng.uniform(-1, 1, 3) * 0.05 + np.array([40.0 * (p[0] - 5 * R), 0, 0])) for p in pos]
	return pos, rad, vel


def material():
	return TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700, frictionAngle=0.5, bondYoung=40e9, bondPoisson=0.2,
	                         contactRadiusMultiplier=1.1, tensileStrength=5e6, compressiveStrength=50e6, shearStrength=5e6,
	                         covTensile=0.5, covShear=0.5, strengthLimit='truncate')


def build(route, dt=None):
	O.reset()
	pos, rad, vel = cluster()
	made = tbbm_yade.bondedAssembly(pos, rad, material(), route=route, safety=0.2)
	for b, v in zip(O.bodies, vel):
		b.state.vel = Vector3(*v)
	if dt is not None:
		O.dt = dt
	return made


def state():
	return np.array([tuple(b.state.pos) + tuple(b.state.angVel) for b in O.bodies])


def broken_law2():
	out = {}
	for I in O.interactions:
		ph = I.phys
		if ph.isBonded and not ph.intact:
			out[(I.id1, I.id2)] = (ph.failureIter, ph.failureModeName)
	return out


def broken_engine(engine):
	a = engine.arrays()
	names = {0: 'none', 1: 'tensile', 2: 'compressive', 3: 'shear'}
	return {(int(i), int(j)): (int(it), names[int(m)]) for i, j, it, m, ok in zip(a['id1'], a['id2'], a['failureIter'], a['failureMode'], a['intact']) if not ok}


# ---------------------------------------------------------------- 1. the two routes
law2 = build('law2')
dt = O.dt
nb_law2 = law2['bonds']
it0 = O.iter  # the Law2 route spent one (1e-12 s) bonding step
O.run(STEPS, True)
x_law2, br_law2 = state(), broken_law2()

eng = build('engine', dt)
engine = eng['engine']
check(eng['bonds'] == nb_law2, 'engine made %d bonds, the Law2 route %d' % (eng['bonds'], nb_law2))
O.run(STEPS, True)
x_eng, br_eng = state(), broken_engine(engine)
# the Law2 route counts iterations from its bonding step
br_law2 = {k: (it - it0, m) for k, (it, m) in br_law2.items()}
check(len(br_eng) > nb_law2 // 20, 'only %d of %d bonds broke: the check would not test breakage' % (len(br_eng), nb_law2))
check(br_eng == br_law2, 'broken bonds differ: %d on the engine route, %d on the Law2 route, %d in common' %
      (len(br_eng), len(br_law2), len(set(br_eng.items()) & set(br_law2.items()))))
dev = float(np.max(np.abs(x_eng[:, :3] - x_law2[:, :3])))
check(dev < 1e-9 * R, 'positions differ by %.3g m (%.3g r) between the routes' % (dev, dev / R))
wdev = float(np.max(np.abs(x_eng[:, 3:] - x_law2[:, 3:])) / max(np.max(np.abs(x_law2[:, 3:])), 1e-300))
check(wdev < 1e-6, 'angular velocities differ by %.3g (relative) between the routes' % wdev)
# 3. no interaction holds an engine bond, intact or broken (the engine computes the contacts of broken ones)
held = [I for I in O.interactions.all(False) if engine.index(I.id1, I.id2) >= 0]  # real and potential ones
check(not held, '%d interactions hold engine bonds (intact or broken: the engine computes both)' % len(held))
print('checkTbbmBondEngine: %d bonds, %d broken in %d steps, routes agree (positions %.2g r, failures identical), %d interactions'
      % (nb_law2, len(br_eng), STEPS, dev / R, len(O.interactions)))

# ---------------------------------------------------------------- arrays, one bond, energy, VTK
a = engine.arrays()
check(a['localForces'].shape == (nb_law2, 12) and a['frame'].shape == (nb_law2, 9), 'array shapes')
k = int(np.flatnonzero(a['intact'])[0])
one = engine.bond(k)
check(one['id1'] == a['id1'][k] and one['intact'] and abs(one['energy'] - a['energy'][k]) <= 1e-15 * abs(a['energy'][k]), 'bond(k) against arrays()')
check(abs(engine.bondEnergy() - float(np.sum(a['energy']))) <= 1e-9 * engine.bondEnergy(), 'bondEnergy against the per-bond energies')
kb = int(np.flatnonzero(~a['intact'])[0])
check(np.all(np.isfinite(a['failurePosition'][kb])) and abs(a['failureTime'][kb] - a['failureIter'][kb] * O.dt) <= 1e-9 * a['failureTime'][kb], 'failure record of bond %d' % kb)
vtk = os.path.join(tempfile.mkdtemp(), 'bonds.vtk')
check(tbbm_yade.exportBondsVtk(engine, vtk) == nb_law2, 'VTK export line count')
check(open(vtk).read().count('\n2 ') == nb_law2, 'VTK file lines')

# ---------------------------------------------------------------- the bodies' state in one call
# bodyPositions/Velocities/Orientations/Loads give what the Python look-ups give, bit for bit
ids = list(range(len(O.bodies)))
p, vw = TbbmBondEngine.bodyPositions(ids), TbbmBondEngine.bodyVelocities(ids)
q, ft = TbbmBondEngine.bodyOrientations(ids), TbbmBondEngine.bodyLoads(ids)
check(q.shape == (len(ids), 4) and ft.shape == (len(ids), 6), 'bulk accessor shapes')
for k in ids:
	s_ = O.bodies[k].state
	check(tuple(p[k]) == tuple(s_.pos) and tuple(vw[k]) == tuple(s_.vel) + tuple(s_.angVel), 'body %d: position or velocity' % k)
	check(tuple(q[k]) == (s_.ori[3], s_.ori[0], s_.ori[1], s_.ori[2]), 'body %d: orientation %r against %r' % (k, tuple(q[k]), s_.ori))
	check(tuple(ft[k]) == tuple(O.forces.f(k, sync=True)) + tuple(O.forces.t(k, sync=True)), 'body %d: loads' % k)
check(np.any(ft != 0) and np.any(q[:, 1:] != 0), 'the bulk accessors read a state at rest')
for fn in (TbbmBondEngine.bodyOrientations, TbbmBondEngine.bodyLoads):
	try:
		fn([len(O.bodies) + 3])
		check(False, 'a missing body was read')
	except ValueError as err:
		check('body %d' % (len(O.bodies) + 3) in str(err), 'message %r names no body' % str(err))

# ---------------------------------------------------------------- 2. save / load


def save_load(contacts):
	build('engine', dt)
	engine = [e for e in O.engines if isinstance(e, TbbmBondEngine)][0]
	engine.contacts = contacts
	[e for e in O.engines if isinstance(e, InteractionLoop)][0].lawDispatcher.functors[0].contacts = contacts
	O.run(600, True)
	broken_before = set(broken_engine(engine).keys())
	check(broken_before, 'no bond broke before the save')
	saved = os.path.join(tempfile.mkdtemp(), 'engine.yade.gz')
	O.save(saved)
	O.run(600, True)
	x_cont, s_cont = state(), engine.arrays()['localForces']
	O.load(saved)
	engine = [e for e in O.engines if isinstance(e, TbbmBondEngine)][0]
	check(set(broken_engine(engine).keys()) == broken_before, 'broken bonds changed across O.save/O.load')
	O.run(600, True)
	x_load, s_load = state(), engine.arrays()['localForces']
	check(np.array_equal(x_cont, x_load), 'O.load did not continue bit for bit (contacts %s): max difference %.3g' %
	      (contacts, float(np.max(np.abs(x_cont - x_load)))))
	check(np.array_equal(s_cont, s_load), 'bond forces differ after O.load')
	print('checkTbbmBondEngine: O.save/O.load continues bit for bit, contacts %s (%d bonds broken before the save)' %
	      (contacts, len(broken_before)))


# bonds alone are bit for bit on any thread count; YADE's InteractionLoop sums contact forces in
# a thread-dependent order, so with contacts only one thread is bit for bit
save_load(contacts=False)
if O.numThreads == 1:
	save_load(contacts=True)

# ---------------------------------------------------------------- 4. bad input, before any step


def raises(what, fn, *words):
	try:
		fn()
	except (ValueError, RuntimeError) as err:
		msg = str(err)
		check(all(w in msg for w in words), '%s: message %r does not name %s' % (what, msg, words))
		return msg
	check(False, '%s was accepted' % what)




def bad_material(**kw):
	"""bondInRange on two touching spheres of a material with these attributes."""
	O.reset()
	args = dict(young=70e9, poisson=0.25, density=2700)
	args.update(kw)
	m = O.materials.append(TimoshenkoBondMat(**args))
	O.bodies.append([utils.sphere((0, 0, 0), R, material=m), utils.sphere((2 * R, 0, 0), R, material=m)])
	e = TbbmBondEngine()
	O.engines = [ForceResetter(), e, NewtonIntegrator()]
	e.bondInRange()


raises('negative modulus', lambda: bad_material(young=-5e9), 'young', '-5')
raises('Poisson ratio 0.7', lambda: bad_material(bondPoisson=0.7), 'bondPoisson', '0.7')
O.reset()
m = O.materials.append(TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700, contactRadiusMultiplier=0.9))
O.bodies.append([utils.sphere((0, 0, 0), R, material=m), utils.sphere((2 * R, 0, 0), R, material=m), utils.box((5 * R, 0, 0), (R, R, R), material=m)])
bad = TbbmBondEngine()
O.engines = [ForceResetter(), bad, NewtonIntegrator()]
raises('eta < 1', bad.bondInRange, 'contactRadiusMultiplier', '0.9')
raises('a box in a bond', lambda: bad.createBonds([(1, 2)]), 'body 2', 'Sphere')
raises('a missing body', lambda: bad.createBonds([(0, 7)]), 'body 7')
raises('a repeated pair', lambda: bad.createBonds([(0, 1), (1, 0)]), 'pair (0, 1)')
check(bad.nBonds == 0 and O.iter == 0, 'bad input created bonds or ran steps')
# the placement of the plugin's load engines (after ForceResetter, before NewtonIntegrator), refused at the first step
bad.createBonds([(0, 1)])
O.engines = [ForceResetter(), NewtonIntegrator(), bad]
raises('the bond engine after NewtonIntegrator', O.step, 'TbbmBondEngine (O.engines[2])', 'after NewtonIntegrator', 'engine order')
O.engines = [bad, ForceResetter(), NewtonIntegrator()]
raises('the bond engine before ForceResetter', O.step, 'TbbmBondEngine (O.engines[0])', 'before a ForceResetter', 'engine order')
print('checkTbbmBondEngine: OK')
