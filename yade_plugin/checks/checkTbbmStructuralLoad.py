# encoding: utf-8
# Check (YADE --check style: raises on failure) of TbbmStructuralLoad and of bonds of several sections.
# a) a follower line load q on a regular 12-gon of radius R (free spheres, anticlockwise about +z):
#    every node pushed inwards by q R sin(2 pi/N), the resultant zero; after the ring is turned by
#    30 degrees about x the forces turn with it (a follower load); b) a pressure p on a unit square of
#    two triangles: p A along the normal, a third per triangle node; c) the ramp: at step k the load is
#    k dt / ramp of its value; d) the work of a dead force on a free sphere equals the leap-frog identity
#    F . ((x_N - x_0) - dt (v_N - v_0) / 2); O.save / O.load in the middle of a ramp continues bit for
#    bit; e) TbbmBondEngine.createBonds(pairs, materials): each bond's stiffness from its own section
#    (K1 = E pi r_b^2 / L0); f) bad input raises ValueError naming the attribute.
# Tolerance 1e-12 relative: a handful of operations on doubles per node.
# Run:  yade_plugin/tbbm-yade yade_plugin/checks/checkTbbmStructuralLoad.py
from __future__ import print_function
import math
import os
import tempfile
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM structural load', globals())


def close(a, b, rel=1e-12, absolute=1e-15):
	return abs(a - b) <= max(absolute, rel * max(abs(a), abs(b)))


def spheres(points, radius=0.01):
	mat = O.materials.append(TimoshenkoBondMat(young=1e9, poisson=0.3, density=1000))
	return [O.bodies.append(utils.sphere(p, radius, material=mat)) for p in points]


# a) follower line load on a ring, and its turn with the ring
N, R, q = 12, 0.7, 3.0
O.reset()
ring = [(R * math.cos(2 * math.pi * k / N), R * math.sin(2 * math.pi * k / N), 0.25) for k in range(N)]
ids = spheres(ring)
segments = [x for k in range(N) for x in (ids[k], ids[(k + 1) % N])]
load = TbbmStructuralLoad(kind='line', segments=segments, intensity=q, axis=(0, 0, 1))
O.engines = [ForceResetter(), load, NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = 1e-9
O.step()
inward = q * R * math.sin(2 * math.pi / N)
total = Vector3(0, 0, 0)
for k, b in enumerate(ids):
	f = O.forces.f(b)
	a = 2 * math.pi * k / N
	check(close(f[0], -inward * math.cos(a), absolute=1e-13) and close(f[1], -inward * math.sin(a), absolute=1e-13) and f[2] == 0,
	      'line load on node %d: %s, expected %g inwards' % (k, f, inward))
	total += f
check(total.norm() < 1e-13 * q * R, 'line load resultant %s is not zero' % total)
# the ring turned by 30 degrees about x (axis turned with it): the same radial loads in the turned plane
c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
O.reset()
ids = spheres([(x, c * y - s * z, s * y + c * z) for (x, y, z) in ring])
load = TbbmStructuralLoad(kind='line', segments=segments, intensity=q, axis=(0, -s, c))
O.engines = [ForceResetter(), load, NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = 1e-9
O.step()
for k, b in enumerate(ids):
	f = O.forces.f(b)
	a = 2 * math.pi * k / N
	expect = Vector3(-inward * math.cos(a), -inward * math.sin(a) * c, -inward * math.sin(a) * s)
	check((f - expect).norm() < 1e-12 * inward, 'turned ring, node %d: %s, expected %s' % (k, f, expect))

# b) pressure on a unit square of two triangles, normal +z
O.reset()
ids = spheres([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
p = 6.0
O.engines = [ForceResetter(), TbbmStructuralLoad(kind='pressure', triangles=[ids[0], ids[1], ids[2], ids[0], ids[2], ids[3]], intensity=p),
             NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = 1e-9
O.step()
shares = [2 * p / 6, p / 6, 2 * p / 6, p / 6]  # nodes 0 and 2 are in both triangles
for b, share in zip(ids, shares):
	f = O.forces.f(b)
	check(close(f[2], share) and f[0] == 0 and f[1] == 0, 'pressure on node %d: %s, expected %g along z' % (b, f, share))

# c) the ramp, d) the work of a dead force and O.save / O.load in the middle of the ramp
F = Vector3(0.3, -0.2, 0.5)
M = Vector3(0.0, 0.0, 1e-3)


def ramped(steps):
	O.reset()
	ids = spheres([(0, 0, 0)])
	O.engines = [ForceResetter(), TbbmStructuralLoad(kind='dead', ids=ids, force=[F], moment=[M], ramp=40e-4, label='dead'),
	             NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
	O.dt = 1e-4
	return ids[0]


b = ramped(0)
O.run(10, True)
check(close(O.forces.f(b)[0], F[0] * 9 * O.dt / 40e-4), 'ramp at step 9: %s' % O.forces.f(b))
O.run(50, True)
check(close(O.forces.f(b)[0], F[0]), 'after the ramp: %s, expected %s' % (O.forces.f(b), F))
check(dead.externalWork() > 0, 'no work booked')
# a constant load alone: the leap-frog identity exactly
O.reset()
ids = spheres([(0, 0, 0)])
O.engines = [ForceResetter(), TbbmStructuralLoad(kind='dead', ids=ids, force=[F], label='dead'), NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
O.dt = 1e-4
O.run(200, True)
st = O.bodies[ids[0]].state
identity = F.dot(st.pos - (st.vel * O.dt) * 0.5)
check(close(dead.externalWork(), identity, rel=1e-11), 'work %r, leap-frog identity %r' % (dead.externalWork(), identity))
# save in the middle of the ramp, load, go on: the same bits as without
b = ramped(0)
O.run(60, True)
ref = (tuple(O.bodies[b].state.pos), tuple(O.bodies[b].state.angVel), dead.externalWork())
b = ramped(0)
O.run(25, True)
path = os.path.join(tempfile.mkdtemp(), 'ramp.yade.gz')
O.save(path)
O.load(path)
O.run(35, True)
got = (tuple(O.bodies[b].state.pos), tuple(O.bodies[b].state.angVel), O.engines[1].externalWork())
check(got == ref, 'O.save/O.load mid-ramp: %s against %s' % (got, ref))

# e) bonds of two sections: K1 = E pi r_b^2 / L0 from each bond's own material
O.reset()
node = O.materials.append(TimoshenkoBondMat(young=1e9, poisson=0.3, density=1000, bondYoung=200e9, bondRadius=0.01, label='column'))
beam = TimoshenkoBondMat(young=1e9, poisson=0.3, density=1000, bondYoung=70e9, bondRadius=0.02, label='beam')
O.materials.append(beam)
ids = [O.bodies.append(utils.sphere((0.1 * k, 0, 0), 0.05, material=node)) for k in range(3)]
bonds = TbbmBondEngine(contacts=False)
O.engines = [ForceResetter(), bonds, NewtonIntegrator(damping=0.0)]
bonds.createBonds([(ids[0], ids[1]), (ids[1], ids[2])], materials=[node, beam])  # an index in O.materials and an instance
K1 = bonds.arrays()['stiffness'][:, 0]
check(close(K1[0], 200e9 * math.pi * 0.01 ** 2 / 0.1) and close(K1[1], 70e9 * math.pi * 0.02 ** 2 / 0.1),
      'section stiffness K1 %s' % list(K1))
# f) bad input, named
bad = TbbmBondEngine(contacts=False)
O.engines = [ForceResetter(), bad, NewtonIntegrator(damping=0.0)]
for materials, word in (([beam], 'materials has 1 entries'), ([node, 99], 'no such index'),
                        ([node, TimoshenkoBondMat()], 'is not in O.materials'), ([node, FrictMat()], 'not a TimoshenkoBondMat')):
	try:
		bad.createBonds([(ids[0], ids[1]), (ids[1], ids[2])], materials=materials)
		check(False, 'createBonds accepted materials %s' % (materials, ))
	except (ValueError, RuntimeError) as e:
		check(word in str(e) and bad.nBonds == 0, 'createBonds(materials=%s) said: %s' % (materials, e))
for kw, word in ((dict(kind='follower'), "TbbmStructuralLoad.kind = 'follower'"), (dict(kind='line', segments=[0, 1, 2]), 'must be pairs'),
                 (dict(kind='dead', ids=[0, 1], force=[Vector3(1, 0, 0)]), 'force has 1 entries for 2 ids'),
                 (dict(kind='pressure', triangles=[0, 1, 77]), 'triangles[2] = 77: no such body'),
                 (dict(kind='line', segments=[0, 1], ramp=-1.0), 'ramp = -1')):
	O.engines = [ForceResetter(), TbbmStructuralLoad(**kw), NewtonIntegrator(damping=0.0)]
	try:
		O.step()
		check(False, 'TbbmStructuralLoad(%s) ran' % kw)
	except (ValueError, RuntimeError) as e:
		check(word in str(e), 'TbbmStructuralLoad(%s) said: %s' % (kw, e))
O.engines = [ForceResetter(), NewtonIntegrator(damping=0.0), TbbmStructuralLoad(kind='dead', ids=[0], force=[Vector3(1, 0, 0)])]
try:
	O.step()
	check(False, 'a load after NewtonIntegrator ran')
except (ValueError, RuntimeError) as e:
	check('engine order' in str(e), 'engine order: %s' % e)
print('TBBM structural load: all checks passed')
