# encoding: utf-8
# A bonded cube of 6x6x6 spheres dropped on a wall: bonds form at the first step (eta = 1.1),
# break on impact, broken and unbonded pairs then interact by Hertz-Mindlin.
# Run:  yade_plugin/tbbm-yade -j2 yade_plugin/examples/bondedCluster.py [nSteps]
import sys
from yade import utils

nSteps = int(sys.argv[1]) if len(sys.argv) > 1 else 40000
R, gap, eta = 0.005, 1.04, 1.1  # radius [m]; centre spacing 2.08 R; bonding range 1.1 (r1 + r2)
concrete = O.materials.append(
        TimoshenkoBondMat(young=5e9, poisson=0.2, density=2600, frictionAngle=0.5, bondYoung=10e9, bondPoisson=0.2,
                          radiusMultiplier=1.0, contactRadiusMultiplier=eta, tensileStrength=2e6, compressiveStrength=10e6,
                          shearStrength=2e6, covTensile=0.8, covShear=0.8, seed=7, restitution=0.5, label='concrete'))
steel = O.materials.append(FrictMat(young=200e9, poisson=0.3, density=7800, frictionAngle=0.5))
for i in range(6):
	for j in range(6):
		for k in range(6):
			O.bodies.append(utils.sphere((2 * gap * R * i, 2 * gap * R * j, 0.02 + 2 * gap * R * k), R, material=concrete))
O.bodies.append(utils.wall((0, 0, 0), axis=2, sense=1, material=steel))
for b in O.bodies:
	if isinstance(b.shape, Sphere):
		b.state.vel = (0, 0, -3.0)

law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=eta, label='bo1'), Bo1_Wall_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=eta, label='ig2'), Ig2_Wall_Sphere_ScGeom()],
                        [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(label='ip2'), Ip2_FrictMat_FrictMat_FrictPhys()],
                        [law, Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(damping=0.0, gravity=(0, 0, -9.81)),
]
O.dt = 1e-8
O.step()  # bonding step
bo1.aabbEnlargeFactor = ig2.interactionDetectionFactor = -1  # back to touching spheres only
ts = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(contacts=True)
O.dt = 0.1 * ts['dtCrit']
print('bonds: %d (%.2f per particle); critical time step %s' % (ip2.nBondsCreated, 2.0 * ip2.nBondsCreated / 216, ts))
O.run(nSteps, True)
broken = [i for i in O.interactions if isinstance(i.phys, TimoshenkoBondPhys) and i.phys.isBonded and not i.phys.intact]
modes = {}
for i in broken:
	modes[i.phys.failureModeName] = modes.get(i.phys.failureModeName, 0) + 1
print('after %d steps (t = %.3e s): %d bonds broken %s, bond energy %.4e J, lowest sphere z = %.4f m' %
      (O.iter, O.time, law.nBroken, modes, law.bondEnergy, min(b.state.pos[2] for b in O.bodies if isinstance(b.shape, Sphere))))
if broken:
	print('first failure: iter %d, t = %.3e s at %s (%s)' % min((i.phys.failureIter, i.phys.failureTime, tuple(i.phys.failurePosition), i.phys.failureModeName) for i in broken))
