# encoding: utf-8
# Check (YADE --check style: raises on failure) of what TbbmBondEngine keeps out of YADE's
# interaction container, and of its two ways of adding loads.
#
# Two bonded 3 x 3 x 3 clusters (eta 1.1, unbreakable) fly at each other, collide through Hertz-
# Mindlin contacts between never-bonded spheres (YADE's InteractionLoop) and bounce back.
# 1. Bonded pairs: after the first step no interaction of the container, real or potential, joins a
#    bonded pair (YADE's Python iterator lists only real interactions: all(False) lists both).
# 2. Far pairs held out (holdFarPairs): the diagonal neighbours inside the clusters and the far pairs
#    between them are held; the pairs that approach are put back before they touch, so the run with
#    holding and the run without it give the same trajectory. Tolerance 1e-12 r: the container
#    order differs between the runs, so a body touching several others sums its contact forces in
#    another order (a few ulps); a contact detected one step late would move bodies by ~1e-6 r.
# 3. Bodies too fast for the margin (4 v_max dt >= g r_min / 2): nothing is held.
# 4. Loads: right before NewtonIntegrator the engine writes into the summed forces from every thread
#    (timing()['directForces'] counts those steps); with a PyRunner in between it falls back to
#    addForce. On one thread both sum in the same order: bit for bit the same run.
# 5. farPairGap <= 0 is refused, naming the attribute, before any step.
# Run:  yade_plugin/tbbm-yade [-j2] yade_plugin/checks/checkTbbmFarPairs.py
from __future__ import print_function

import numpy as np
import tbbm_yade

check = tbbm_yade.checker('TBBM far pairs', globals())


R = 1e-3  # m
STEPS = 2600


def build(speed=10.0, hold=True, runner_between=False):
	"""Two clusters 0.6 r apart (surface to surface: boxes overlap, spheres far) closing at 2 x speed [m/s]."""
	O.reset()
	pos, rad = [], []
	for side in (0, 1):
		for i in range(3):
			for j in range(3):
				for k in range(3):
					pos.append((side * (2 * 2.02 * R + 2.6 * R) + i * 2.02 * R, j * 2.02 * R, k * 2.02 * R))
					rad.append(R)
	mat = TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700, frictionAngle=0.5, contactRadiusMultiplier=1.1)
	made = tbbm_yade.bondedAssembly(pos, rad, mat, safety=0.2)
	engine = made['engine']
	engine.holdFarPairs = hold
	# bounds grown by the whole verletDist (0.5 r): the collider makes the pairs between the clusters
	# well before they touch, so they are held first and put back as they close in
	[e for e in O.engines if isinstance(e, InsertionSortCollider)][0].targetInterv = 0
	for b in O.bodies:
		b.state.vel = Vector3(speed if b.id < 27 else -speed, 0, 0)
	if runner_between:
		k = O.engines.index([e for e in O.engines if isinstance(e, TbbmBondEngine)][0])
		O.engines = O.engines[:k + 1] + [PyRunner(command='pass', iterPeriod=1)] + O.engines[k + 1:]
	return engine


def bonded_in_container(engine):
	return sum(1 for I in O.interactions.all(False) if engine.index(I.id1, I.id2) >= 0)


def run(engine, steps):
	"""Run, returning (positions, largest number held, largest number of real contacts between the clusters)."""
	held = between = 0
	for s in range(steps):
		O.step()
		if s == 0:
			check(bonded_in_container(engine) == 0, '%d interactions of bonded pairs after the first step' % bonded_in_container(engine))
		held = max(held, engine.nHeldPairs)
		if s % 20 == 0:
			between = max(between, sum(1 for I in O.interactions if (I.id1 < 27) != (I.id2 < 27)))
	x = np.array([tuple(b.state.pos) + tuple(b.state.vel) for b in O.bodies])
	return x, held, between


# ---------------------------------------------------------------- 1 and 2
eng = build(hold=True)
x_hold, held, between = run(eng, STEPS)
t = eng.timing()
check(held > 50, 'only %d pairs were ever held' % held)
check(t['released'] > 0, 'no held pair was put back, the clusters never came near: the check tests nothing')
check(between > 0, 'the clusters never touched')
check(np.all(x_hold[:27, 3] < 0) and np.all(x_hold[27:, 3] > 0), 'the clusters did not bounce back')
check(bonded_in_container(eng) == 0, 'interactions of bonded pairs at the end')
released = t['released']

eng = build(hold=False)
x_free, held_free, between_free = run(eng, STEPS)
check(held_free == 0, 'holdFarPairs=False held %d pairs' % held_free)
dev = float(np.max(np.abs(x_hold[:, :3] - x_free[:, :3])))
check(dev <= 1e-12 * R, 'holding far pairs changed the run: positions differ by %.3g r' % (dev / R))
print('checkTbbmFarPairs: up to %d far pairs held, %d put back before touching, %d contacts between the clusters; '
      'same run as without holding (positions %.2g r)' % (held, released, between, dev / R))

# ---------------------------------------------------------------- 3. too fast: nothing held
eng = build(speed=2000.0)
for s in range(3):
	O.step()
check(4 * 2000.0 * O.dt >= 0.5 * eng.farPairGap * R, 'the fast case is not fast enough to test the margin')
check(eng.nHeldPairs == 0, '%d pairs held although a body moves %.3g r per step' % (eng.nHeldPairs, 2000.0 * O.dt / R))

# ---------------------------------------------------------------- 4. the two ways of adding loads
if O.numThreads == 1:
	eng = build()
	x_direct, _, _ = run(eng, 600)
	check(eng.timing()['directForces'] == 600, 'loads written straight in %d of 600 steps' % eng.timing()['directForces'])
	eng = build(runner_between=True)
	x_add, _, _ = run(eng, 600)
	check(eng.timing()['directForces'] == 0, 'loads written straight with a PyRunner before the integrator')
	check(np.array_equal(x_direct, x_add), 'direct and addForce loads differ on one thread: %.3g m' % float(np.max(np.abs(x_direct - x_add))))
	print('checkTbbmFarPairs: loads straight into the summed forces = addForce, bit for bit (1 thread)')

# ---------------------------------------------------------------- 5. bad input
for bad in (0.0, -0.1):
	O.reset()
	m = O.materials.append(TimoshenkoBondMat(young=70e9, poisson=0.25, density=2700))
	O.bodies.append([utils.sphere((0, 0, 0), R, material=m), utils.sphere((2 * R, 0, 0), R, material=m)])
	e = TbbmBondEngine(farPairGap=bad)
	O.engines = [ForceResetter(), e, NewtonIntegrator()]
	try:
		e.bondInRange()
	except ValueError as err:
		check('farPairGap' in str(err), 'message %r does not name farPairGap' % str(err))
	else:
		check(False, 'farPairGap = %g was accepted' % bad)
print('checkTbbmFarPairs: passed')
