# encoding: utf-8
# Check (YADE --check style: raises on failure) of the TBBM plugin against the paper's Table 1:
# simply supported steel beam, 3 particles (2 bonds), W = 100 kN at mid-span.
#   E = 200 GPa, nu = 0.3, bond radius 0.1 m, L = 6 m, f_s = 10/9.
#   Linear theory: W L^3/(48 E I) + W L f_s/(4 G A) = 28.7169 mm.
#   Paper's DEM (Table 1, 3 particles): 28.7151 mm -- lower because the bond frame follows the
#   particle centres (geometrically non-linear); required here within 1e-4 mm.
# Run:  yade_plugin/tbbm-yade yade_plugin/checks/checkTbbmBeam.py   (or make -C yade_plugin check)
from __future__ import print_function
import math
import tbbm_yade
from yade import utils

check = tbbm_yade.checker('TBBM beam', globals())
E, nu, rb, L, W = 200e9, 0.3, 0.1, 6.0, 1.0e5
expected_mm, tol_mm = 28.7151, 1e-4
I = math.pi * rb**4 / 4
G = E / (2 * (1 + nu))
A = math.pi * rb**2
linear_mm = 1e3 * (W * L**3 / (48 * E * I) + W * L * (10.0 / 9.0) / (4 * G * A))

O.reset()
r = L / 4  # particle radius: neighbours touch (spacing L/2); the statics do not depend on it
mat = O.materials.append(
        TimoshenkoBondMat(young=E, poisson=nu, bondRadius=rb, density=7850, contactRadiusMultiplier=1.1, frictionAngle=0.5, label='steel'))
ids = O.bodies.append([utils.sphere((i * L / 2, 0, 0), r, material=mat, fixed=False) for i in range(3)])
# beam in the x-y plane, load along -y: z translation and rotations about x and y blocked (out of plane)
O.bodies[ids[0]].state.blockedDOFs = 'xyzXY'  # pin
O.bodies[ids[1]].state.blockedDOFs = 'zXY'
O.bodies[ids[2]].state.blockedDOFs = 'yzXY'  # roller
ip2 = Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys()
law = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam()
O.engines = [
        ForceResetter(),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.1)], [ip2], [law]),
        NewtonIntegrator(damping=0.5, gravity=(0, 0, 0)),
]
# no collider: the two bonds are created explicitly (before the first step, setBonds is on)
for a, b in ((0, 1), (1, 2)):
	utils.createInteraction(ids[a], ids[b])
bonds = [i for i in O.interactions if i.phys.isBonded]
if len(bonds) != 2:
	check(False, 'expected 2 bonds, got %d' % len(bonds))
O.forces.setPermF(ids[1], (0, -W, 0))
ts = Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(contacts=False)
O.dt = 0.5 * ts['dtCrit']
print('critical time step: %s' % ts)

# static equilibrium: run until the mid-span deflection no longer changes
prev, d = None, None
for chunk in range(400):
	O.run(2000, True)
	d = -O.bodies[ids[1]].state.pos[1]
	residual = O.forces.f(ids[1]).norm()  # bond forces + load on the free particle
	if prev is not None and abs(d - prev) < 1e-12 and residual < 1e-6 * W:
		break
	prev = d
d_mm = 1e3 * d
print('mid-span deflection %.6f mm after %d steps (paper 28.7151, linear theory %.4f); residual force %.3g N' %
      (d_mm, O.iter, linear_mm, residual))
print('support slopes: %s rad' % [round(O.bodies[i].state.rot()[2], 6) for i in (ids[0], ids[2])])
if not abs(d_mm - expected_mm) <= tol_mm:
	check(False, 'mid-span deflection %.6f mm, expected %.4f +- %g mm' % (d_mm, expected_mm, tol_mm))
if not residual < 1e-6 * W:
	check(False, 'no static equilibrium after %d steps (residual force %g N)' % (O.iter, residual))
if any(not i.phys.intact for i in O.interactions):
	check(False, 'a bond failed although strengths are infinite')
print('checkTbbmBeam: OK')
