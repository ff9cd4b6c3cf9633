# encoding: utf-8
"""case48-tiny: a TBBM scene in YADE, exported from scenes/uniaxial/case48-tiny.toml by `tbbm export yade`.

Run:  yade_plugin/tbbm-yade -j1 yade_uniaxial.py [RESULTS]    (RESULTS: default ./yade_uniaxial-out)
Writes RESULTS/summary.json, timeseries.csv, records.csv (with records), snapshots/ and progress.log
(docs/results.md). The script is the run: a value edited here changes it.
"""
import math
import os
import sys

from yade import plot, utils
import tbbm_recorder

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else 'yade_uniaxial-out')

# ---------------------------------------------------------------- materials ([bond], [particle_material])
# bonds are Timoshenko beams between particle centres (Brown, Chen & Ooi 2014); broken bonds and
# unbonded pairs touch by Hertz-Mindlin with the particles' young, poisson and friction
bondMat = TimoshenkoBondMat(
    young=70000000000.0,
    poisson=0.25,
    density=2700.0,
    frictionAngle=math.atan(0.5),
    rollingFriction=0.5,
    restitution=0.5,
    bondYoung=40000000000.0,
    bondPoisson=0.2,
    shearFormFactor=1.1111111111111112,
    bondRadius=0.0,
    radiusMultiplier=1.0,
    contactRadiusMultiplier=1.1,
    tensileStrength=105000000.0,
    compressiveStrength=525000000.0,
    shearStrength=105000000.0,
    covTensile=0.8,
    covCompressive=0.0,
    covShear=0.8,
    seed=1,
    frameRule='carried',
    strengthLimit='truncate',
    label='tbbm')
O.materials.append(bondMat)

# ---------------------------------------------------------------- particles (bodies 0 .. n-1)


def particle(center, radius, mass, inertia, vel=(0, 0, 0), angVel=(0, 0, 0), blocked=''):
    """A sphere of bondMat with the scene's mass (kg) and inertia (kg m^2), velocities and blocked DOFs."""
    b = utils.sphere(center, radius, material=bondMat)
    b.state.mass = mass
    b.state.inertia = (inertia, inertia, inertia)
    O.bodies.append(b)
    b.state.blockedDOFs = blocked
    b.state.vel = vel
    b.state.angVel = angVel
    return b.id


for (center, radius, mass, inertia, vel, angVel, blocked) in tbbm_recorder.readParticles(
        os.path.join(HERE, 'yade_uniaxial.particles.txt')):
    particle(center, radius, mass, inertia, vel, angVel, blocked)
nParticles = 280

# ---------------------------------------------------------------- walls ([[walls]]: bodies n, n+1, ...)
# planes moving at a prescribed velocity (every DOF blocked: NewtonIntegrator moves them); their
# sphere contacts are TbbmPlaneEngine's (the core's PlaneContact), so they get no bound
wallMat = O.materials.append(FrictMat(label='walls'))  # read by nothing: TbbmPlaneEngine has their constants
walls = []
walls.append(O.bodies.append(utils.wall((0.0, 0.0, 0.0), axis=2, sense=1, material=wallMat)))  # bottom
O.bodies[walls[-1]].state.blockedDOFs = 'xyzXYZ'
O.bodies[walls[-1]].state.vel = (0.0, 0.0, 0.022)
walls.append(O.bodies.append(utils.wall((0.0, 0.0, 0.044), axis=2, sense=-1, material=wallMat)))  # top
O.bodies[walls[-1]].state.blockedDOFs = 'xyzXYZ'
O.bodies[walls[-1]].state.vel = (0.0, 0.0, -0.022)

# ---------------------------------------------------------------- engines
# active effects (what the scene calls for): bonds, breakage, contacts, rolling_friction, damping, walls
activeEffects = {'bonds': True, 'breakage': True, 'contacts': True, 'rolling_friction': True, 'damping': True, 'gravity': False, 'external_loads': False, 'walls': True}
O.engines = [
    PyRunner(command='recorder.beforeIntegrator()', iterPeriod=100000, firstIterRun=99999, label='halfStep'),  # v(n-1/2) every 100000 steps, for the kinetic energy at the whole step
    PyRunner(command='recorder.beforeIntegrator()', iterPeriod=131, firstIterRun=130),  # v(n-1/2) every 131 steps, for the kinetic energy at the whole step
    PyRunner(command='recorder.beforeIntegrator()', iterPeriod=1, firstIterRun=262031, nDo=1),  # and in the last step
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_TbbmGeom()], [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(setBonds=False, label='ip2')], [Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(contacts=True, label='law')]),  # pairs without an intact bond
    TbbmPlaneEngine(walls=walls, ids=list(range(nParticles)), young=[70000000000.0, 70000000000.0], poisson=[0.25, 0.25], friction=[1.0, 1.0], restitution=[0.0001, 0.0001], label='planes'),
    TbbmBondEngine(contacts=True, label='bonds'),  # every bond, one pass; right before the integrator
    NewtonIntegrator(damping=0.5, gravity=(0.0, 0.0, 0.0), dampGravity=False, label='newton'),
    # after the integrator: the results of the step just done (tbbm_recorder counts it as O.iter + 1)
    PyRunner(command='addRecords()', iterPeriod=131, firstIterRun=130, label='records'),
    PyRunner(command='recorder.row(staticTolerance=0.0)', iterPeriod=100000, firstIterRun=99999, label='rows'),  # timeseries.csv
    PyRunner(command='recorder.progress()', realPeriod=tbbm_recorder.progressPeriod()),  # a progress line every 10 s (TBBM_PROGRESS_PERIOD)
]
O.dt = 7.632656356079487e-08  # s; the harness's choice: 0.3 of the critical step 2.544218785359829e-07 s

# ---------------------------------------------------------------- bonds
pairs = tbbm_recorder.readPairs(os.path.join(HERE, 'yade_uniaxial.bonds.txt'))
made = bonds.createBonds(pairs)
if made != len(pairs):
    raise RuntimeError('%d of %d bonds were created' % (made, len(pairs)))

# ---------------------------------------------------------------- external loads
# (particle, force N, moment N m, until s): O.forces.setPermF / setPermT while t < until
loads = []

# ---------------------------------------------------------------- results
# yade_uniaxial.records.json: the scene's [[records]] and [stop] as the harness samples them (tbbm.harness.records)
recorder = tbbm_recorder.SceneRecorder(RESULTS, scene='scenes/uniaxial/case48-tiny.toml', nParticles=nParticles, pairs=pairs,
    steps=262032, tracked=[], loads=loads, wallIds=walls, wallNames=['bottom', 'top'],
    recordPlan=tbbm_recorder.loadPlan(os.path.join(HERE, 'yade_uniaxial.records.json')), activeEffects=activeEffects,
    criticalTimeSteps={'rayleigh': 1.232598505042234e-06, 'paper_bond': 8.929612500754584e-07, 'network_bond': 3.1160189090675887e-07, 'damping_factor': 0.8164965809277261, 'critical': 2.544218785359829e-07}, damping=0.5, rowEvery=100000)
recorder.applyLoads()


def addRecords():
    """A records.csv row, also in yade.plot; the [stop] rule pauses the run."""
    plot.addData(**recorder.record())
    if recorder.pastPeak(0.95):  # the state just past the peak, for a look with O.load
        O.save(os.path.join(RESULTS, 'past_peak.yade.gz'))


plot.plots = {'strain': ('stress',)}  # plot.plot() shows the curve
recorder.row(first=True)
addRecords()

# ---------------------------------------------------------------- run
O.run(262032, True)
recorder.finish(route='engine', geometry='lean')
