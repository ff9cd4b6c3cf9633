# encoding: utf-8
"""Python helpers of the TBBM plugin for Debian's yade (run through ``yade_plugin/tbbm-yade``).

* :func:`selfcheck` -- layout self-check: values read in C++ by ``TbbmLayoutProbe`` against yade's
  Python API. Run once per process (the wrapper runs it before the user's script); raises
  :class:`LayoutMismatch` naming every value that differs.
* :func:`criticalTimeStep` -- critical time step of the current scene (bonds and contacts), from
  the core's functions (``Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep``).
* :func:`bondedAssembly` -- spheres from a packing, bonded by eta at one bonding step, with the
  engines a bonded DEM run needs (collider, bond law, Hertz-Mindlin after breakage).
* :func:`planeEngine` -- platens (Wall bodies) and their ``TbbmPlaneEngine`` from plain
  descriptions (point, normal along an axis, velocity, material).
* :func:`checker` -- the ``check(cond, msg)`` of a shipped check script (yade_plugin/checks/).
"""
from __future__ import print_function
import math


import yade
from yade import O  # noqa: F401  (the Omega instance)
import yade.wrapper as _w

__all__ = ['LayoutMismatch', 'selfcheck', 'selfcheckPassed', 'criticalTimeStep', 'bondedAssembly', 'nBroken', 'bondEnergy',
           'exportBondsVtk', 'planeEngine', 'checker', 'TbbmCheckFailed']

_state = {'passed': False, 'report': None}
_py_records = []


class TbbmCheckFailed(Exception):
	"""A check of a shipped check script failed (run outside ``yade --check``, which has its own YadeCheckError)."""


def checker(name, script_globals):
	"""check(cond, msg) for a check script: raises the script's YadeCheckError when ``yade --check``
	defined one in its globals, else TbbmCheckFailed; the message starts with the check's name."""
	error = script_globals.get('YadeCheckError', TbbmCheckFailed)

	def check(cond, msg):
		if not cond:
			raise error(name + ': ' + msg)
	return check


class LayoutMismatch(RuntimeError):
	"""The plugin reads yade's objects with a class layout that differs from the running yade."""


def _bits(blocked):
	b = 0
	for k, ch in enumerate('xyzXYZ'):
		if ch in blocked:
			b |= 1 << k
	return b


def _python_side():
	"""The values TbbmLayoutProbe records, as yade's Python API reports them."""
	d = {'dt': O.dt, 'iter': O.iter, 'time': O.time, 'nBodies': len(O.bodies), 'nThreads': O.numThreads}
	for b in O.bodies:
		if b is None:
			continue
		p = 'b%d.' % b.id
		s = b.state
		f, t = O.forces.f(b.id), O.forces.t(b.id)
		for k, c in enumerate('xyz'):
			d[p + 'pos.' + c] = s.pos[k]
			d[p + 'vel.' + c] = s.vel[k]
			d[p + 'angVel.' + c] = s.angVel[k]
			d[p + 'inertia.' + c] = s.inertia[k]
			d[p + 'force.' + c] = f[k]
			d[p + 'torque.' + c] = t[k]
		d[p + 'mass'] = s.mass
		d[p + 'blockedDOFs'] = _bits(s.blockedDOFs)
		d[p + 'materialId'] = b.material.id if b.material else -999
		d[p + 'radius'] = b.shape.radius if hasattr(b.shape, 'radius') else -1
	pairs = {}
	for i in O.interactions:
		if i.isReal:
			pairs[(i.id1, i.id2)] = i
	d['_pairs'] = pairs
	d['nRealInteractions'] = len(pairs)
	return d


def _record():
	_py_records.append(_python_side())


def _expected_at(key, level):
	if key.startswith('_'):
		return False
	if key in ('dt', 'iter', 'time', 'nThreads'):
		return True
	if level < 1:
		return False
	if key.endswith(('.force.x', '.force.y', '.force.z', '.torque.x', '.torque.y', '.torque.z')) or key == 'nRealInteractions':
		return level >= 2
	return True


def _compare(cpp, py, where, level=2, rtol=1e-12):
	bad = []

	def close(a, b):
		return a == b or abs(a - b) <= rtol * max(abs(a), abs(b))

	for k, v in sorted(py.items()):
		if not _expected_at(k, level):
			continue
		if k not in cpp:
			bad.append('%s: %s missing on the C++ side' % (where, k))
		elif not close(cpp[k], v):
			bad.append('%s: %s C++=%r Python=%r' % (where, k, cpp[k], v))
	if level < 2:
		return bad
	pairs = py['_pairs']
	n = int(cpp.get('nRealInteractions', -1))
	seen = set()
	for j in range(max(n, 0)):
		p = 'i%d.' % j
		key = (int(cpp.get(p + 'id1', -1)), int(cpp.get(p + 'id2', -1)))
		if key not in pairs:
			bad.append('%s: interaction %d read in C++ as ids %s, not a real interaction in Python (%s)' % (where, j, key, sorted(pairs)))
			continue
		seen.add(key)
		i = pairs[key]
		checks = [('iterMadeReal', i.iterMadeReal), ('penetrationDepth', i.geom.penetrationDepth)]
		checks += [('normal.' + c, i.geom.normal[k]) for k, c in enumerate('xyz')]
		for name, v in checks:
			if not close(cpp[p + name], v):
				bad.append('%s: interaction %s %s C++=%r Python=%r' % (where, key, name, cpp[p + name], v))
	if seen != set(pairs):
		bad.append('%s: C++ sees interactions %s, Python %s' % (where, sorted(seen), sorted(pairs)))
	return bad


_LEVELS = {0: 'scene scalars (Scene::dt, iter, time)', 1: 'bodies (Body, State, Material, Sphere)',
           2: 'forces and interactions (ForceContainer, Interaction, ScGeom)'}


def _fail(bad):
	msg = ('TBBM plugin layout self-check FAILED: the plugin (compiled against the YADE 2025.2.0 headers) reads '
	       'values that differ from what yade %s reports, so its class layouts do not match this yade; '
	       'rebuild with the flags of yade_plugin/Makefile. Refusing to run.\n  ' % yade.config.version) + '\n  '.join(bad)
	raise LayoutMismatch(msg)


def selfcheck(verbose=True, force=False, progress=None):
	"""Compare values read in C++ (through the headers the plugin was compiled with) with yade's
	Python API, in a scratch scene (the current scene is left alone). Goes level by level (scene
	scalars, then bodies, then forces and interactions) so that a wrong layout is reported before a
	wrong pointer is followed. Raises LayoutMismatch naming each differing value. Runs once per
	process unless force=True. Returns a short report. ``progress(stage)``, if given, is called with
	a description of each stage before it runs (the wrapper's separate probe process records them,
	so that a crash, e.g. a null pointer read at a wrong offset, can be reported with its stage)."""
	if _state['passed'] and not force:
		return _state['report']
	if progress is None:
		progress = lambda stage: None  # noqa: E731
	if 'TbbmLayoutProbe' not in O.plugins():
		raise LayoutMismatch('TbbmLayoutProbe is not loaded: run through yade_plugin/tbbm-yade (YADE_PREFIX=<prefix>)')
	home = O.thisScene
	scratch = O.addScene()
	O.switchToScene(scratch)
	ncompared = 0
	try:
		progress('setting up the scratch scene (no plugin code yet)')
		O.resetThisScene()
		mat = O.materials.append(_w.FrictMat(young=3.1e7, poisson=0.27, density=2345.6, frictionAngle=0.41))
		from yade import utils
		b0 = utils.sphere((0.01, -0.02, 0.03), 0.05, material=mat)
		b1 = utils.sphere((0.105, -0.015, 0.035), 0.047, material=mat)
		b2 = utils.sphere((0.19, 0.0, 0.02), 0.041, material=mat)
		O.bodies.append([b0, b1, b2])
		b0.state.blockedDOFs = 'xZ'
		b1.state.vel = (-0.013, 0.021, 0.0037)
		b1.state.angVel = (0.3, -0.2, 0.11)
		b2.state.vel = (-0.031, -0.004, 0.012)
		probe = _w.TbbmLayoutProbe(level=0)
		del _py_records[:]
		O.engines = [
		        _w.ForceResetter(),
		        _w.InsertionSortCollider([_w.Bo1_Sphere_Aabb()]),
		        _w.InteractionLoop([_w.Ig2_Sphere_Sphere_ScGeom6D()], [_w.Ip2_FrictMat_FrictMat_FrictPhys()],
		                           [_w.Law2_ScGeom_FrictPhys_CundallStrack()]),
		        probe,
		        _w.PyRunner(iterPeriod=1, initRun=True, command='import tbbm_yade; tbbm_yade._record()'),
		        _w.NewtonIntegrator(damping=0.1, gravity=(0.3, -9.81, 0.2)),
		]
		O.dt = 1.2345678e-5
		nsteps = 0
		for level in (0, 1, 2):
			progress('level %d, %s' % (level, _LEVELS[level]))
			probe.level = level
			O.run(2, True)
			nsteps += 2
			bad = []
			if probe.nCaptured != nsteps or len(_py_records) != nsteps:
				bad.append('engine ran %d times in C++, %d in Python, expected %d' % (probe.nCaptured, len(_py_records), nsteps))
			cpp = probe.captured()
			bad += _compare(cpp, _py_records[-1], 'level %d, %s' % (level, _LEVELS[level]), level)
			ncompared += len(cpp)
			if bad:
				_fail(bad)
		if cpp.get('nRealInteractions', 0) < 2:
			_fail(['the self-check scene has %r real interactions in C++, expected 2' % cpp.get('nRealInteractions')])
		progress('after the run, through Omega::getScene')
		now = probe.probeNow()
		ncompared += len(now)
		bad = _compare(now, _python_side(), 'after the run, through Omega::getScene')
		if bad:
			_fail(bad)
	finally:
		O.resetThisScene()
		O.switchToScene(home)
	rep = 'TBBM layout self-check passed (%d values compared, yade %s, %d thread(s))' % (ncompared, yade.config.version, O.numThreads)
	_state['passed'], _state['report'] = True, rep
	if verbose:
		print(rep)
	return rep


def selfcheckPassed():
	return _state['passed']


def criticalTimeStep(contacts=True, safety=None, damping=None):
	"""Critical time step of the current scene (dict, see
	Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep), divided by sqrt(1 + damping);
	damping None: the NewtonIntegrator's. With safety=xi, sets O.dt = xi*dtCrit."""
	selfcheck(verbose=False)
	ts = _w.Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.criticalTimeStep(contacts, -1.0 if damping is None else float(damping))
	if safety is not None:
		if not (0 < safety <= 1):
			raise ValueError('criticalTimeStep: safety = %r must be in (0, 1]' % safety)
		if not math.isfinite(ts['dtCrit']):
			raise ValueError('criticalTimeStep: no bonds and no contacts: dtCrit is %r' % ts['dtCrit'])
		O.dt = safety * ts['dtCrit']
	return ts


def bondedAssembly(positions, radii, material, damping=0.0, gravity=(0, 0, 0), safety=0.1, extraEngines=(), route='engine',
                   contacts=True):
	"""Add spheres at `positions` (m) with `radii` (m) made of `material` (a TimoshenkoBondMat or
	its id), set O.engines for a bonded run, make the bonds and set
	O.dt = safety x critical step (which divides by sqrt(1 + damping), docs/bond-algorithm.md section 3). Returns a dict with the body ids,
	the engine (route 'engine': ``TbbmBondEngine``, read ``nBroken``, ``bondEnergy()``, ``arrays()``), the Ip2, the Law2,
	``bonds`` (number made) and the critical time steps.

	Bonds join every pair with |x_j - x_i| <= eta (r_i + r_j), eta = the material's
	contactRadiusMultiplier, stress-free (the incremental law starts from zero force).

	route='engine' (default): the bonds live in one TbbmBondEngine (flat array, one OpenMP loop),
	made by ``bondInRange()`` before the first step; the collider (only with `contacts`) and the
	InteractionLoop see only pairs without an intact bond (broken bonds and new contacts, Hertz-Mindlin).
	route='law2': every bond is an interaction computed by Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam,
	made in one bonding step with enlarged detection factors, after which the detection range is set
	back to touching spheres. `extraEngines` (e.g. a PyRunner) are appended after the integrator.

	Example (inside a script run by ``tbbm-yade``)::

		import tbbm_yade
		mat = O.materials.append(TimoshenkoBondMat(young=70e9, density=2700, bondYoung=40e9,
		                                           bondPoisson=0.2, contactRadiusMultiplier=1.1,
		                                           tensileStrength=105e6, compressiveStrength=525e6,
		                                           shearStrength=105e6, covTensile=0.8, covShear=0.8))
		made = tbbm_yade.bondedAssembly(pos, rad, mat, damping=0.5)
		O.run(10000, True)
		print(made['engine'].nBroken)
	"""
	from yade import utils
	if len(positions) != len(radii):
		raise ValueError('bondedAssembly: %d positions but %d radii' % (len(positions), len(radii)))
	if not (0 < safety <= 1):
		raise ValueError('bondedAssembly: safety = %r must be in (0, 1]' % safety)
	if route not in ('engine', 'law2'):
		raise ValueError("bondedAssembly: route = %r must be 'engine' or 'law2'" % (route,))
	mat = O.materials[material] if isinstance(material, int) else material
	if not isinstance(mat, _w.TimoshenkoBondMat):
		raise ValueError('bondedAssembly: material must be a TimoshenkoBondMat, not %s' % type(mat).__name__)
	if isinstance(material, int):
		matId = material
	else:
		matId = mat.id if mat.id >= 0 else O.materials.append(mat)
	ids = [O.bodies.append(utils.sphere(tuple(p), float(r), material=matId)) for p, r in zip(positions, radii)]
	ip2 = _w.Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys(setBonds=(route == 'law2'))
	law = _w.Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(contacts=bool(contacts))
	newton = _w.NewtonIntegrator(damping=damping, gravity=tuple(gravity))
	engine = None
	if route == 'engine':
		engine = _w.TbbmBondEngine(contacts=bool(contacts))
		# only what the run calls for: without contacts no collider and no InteractionLoop at all
		if contacts:
			# the engine right before the integrator: its loads go straight into the summed forces
			engines = [_w.ForceResetter(), _w.InsertionSortCollider([_w.Bo1_Sphere_Aabb()]),
			           _w.InteractionLoop([_w.Ig2_Sphere_Sphere_TbbmGeom()], [ip2], [law]), engine, newton]
		else:
			engines = [_w.ForceResetter(), engine, newton]
		O.engines = engines + list(extraEngines)
		nbonds = engine.bondInRange()
	else:
		eta = float(mat.contactRadiusMultiplier)
		bo1 = _w.Bo1_Sphere_Aabb(aabbEnlargeFactor=eta)
		ig2 = _w.Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=eta)
		O.engines = [_w.ForceResetter(), _w.InsertionSortCollider([bo1]), _w.InteractionLoop([ig2], [ip2], [law]), newton] + list(extraEngines)
		O.dt = 1e-12  # the bonding step moves nothing measurable; the real step follows from the bonds
		O.step()
		bo1.aabbEnlargeFactor = ig2.interactionDetectionFactor = -1  # touching spheres only from now on
		nbonds = ip2.nBondsCreated
	steps = criticalTimeStep(contacts=True, damping=damping)
	O.dt = safety * steps['dtCrit']
	return {'ids': ids, 'engine': engine, 'ip2': ip2, 'law': law, 'timeSteps': steps, 'bonds': nbonds, 'route': route}


_PLANE_KEYS = ('point', 'normal', 'velocity', 'young', 'poisson', 'friction', 'restitution')


def planeEngine(walls, ids=None):
	"""Platens on the core's particle-platen law: one yade ``Wall`` body per entry of `walls` and a
	``TbbmPlaneEngine`` for them. Each wall is a dict with ``point`` (m, a point of the plane),
	``normal`` (towards the particles, an axis direction: +-x, +-y or +-z as a 3-vector),
	``velocity`` (m/s, default 0; prescribed: the body gets blockedDOFs 'xyzXYZ' and NewtonIntegrator
	moves it), ``young`` (Pa), ``poisson`` (-), ``friction`` (mu, -) and ``restitution`` (e in (0, 1],
	default 1). `ids`: the spheres (default: every sphere). Returns ``(engine, wallIds)``; put the
	engine into O.engines after ForceResetter and before NewtonIntegrator. ``engine.wallForce(k)`` is
	the force on wall k [N]. Raises ValueError naming the wall and key for a missing or unknown key
	or a normal that is not an axis direction (the core's checks of the values follow on
	construction).

	Example::

		engine, (bottom, top) = tbbm_yade.planeEngine([
		        dict(point=(0, 0, 0), normal=(0, 0, 1), young=200e9, poisson=0.3, friction=0.5, restitution=1e-4),
		        dict(point=(0, 0, 0.2), normal=(0, 0, -1), velocity=(0, 0, -0.05), young=200e9, poisson=0.3,
		             friction=0.5, restitution=1e-4)])
		O.engines = [ForceResetter(), engine, NewtonIntegrator(damping=0)]
	"""
	from yade import utils
	bodies, mats = [], {k: [] for k in ('young', 'poisson', 'friction', 'restitution')}
	walls = list(walls)
	for k, w in enumerate(walls):
		name = 'planeEngine: walls[%d]' % k
		unknown = sorted(set(w) - set(_PLANE_KEYS))
		if unknown:
			raise ValueError('%s: unknown key(s) %s (known: %s)' % (name, ', '.join(unknown), ', '.join(_PLANE_KEYS)))
		for key in ('point', 'normal', 'young', 'poisson', 'friction'):
			if key not in w:
				raise ValueError('%s: %s is missing' % (name, key))
		n = [float(c) for c in w['normal']]
		axes = [c for c in range(3) if n[c] != 0]
		if len(n) != 3 or len(axes) != 1 or abs(n[axes[0]]) != 1:
			raise ValueError('%s.normal = %r: must be an axis direction (+-x, +-y or +-z, a unit vector)' % (name, tuple(w['normal'])))
		axis = axes[0]
		mu = float(w['friction'])
		# the wall body's own material is not read by the engine (its lists are); it records the values
		mat = _w.FrictMat(young=float(w['young']), poisson=float(w['poisson']), frictionAngle=math.atan(mu) if mu >= 0 else 0.0)
		b = utils.wall(tuple(float(c) for c in w['point']), axis=axis, sense=int(n[axis]), material=mat)
		b.state.blockedDOFs = 'xyzXYZ'
		b.state.vel = yade.Vector3(*[float(c) for c in w.get('velocity', (0, 0, 0))])
		bodies.append(b)
		for key in ('young', 'poisson', 'friction'):
			mats[key].append(float(w[key]))
		mats['restitution'].append(float(w.get('restitution', 1.0)))
	# the values are checked (ValueError naming e.g. restitution[1]) before any body is added
	engine = _w.TbbmPlaneEngine(walls=list(range(len(bodies))), ids=list(ids) if ids is not None else [], **mats)
	engine.walls = [O.bodies.append(b) for b in bodies]
	return engine, list(engine.walls)


def nBroken(made):
	"""Broken bonds of a bondedAssembly, whichever the route."""
	return made['engine'].nBroken if made['engine'] is not None else int(made['law'].nBroken)


def bondEnergy(made):
	"""Elastic energy of the intact bonds of a bondedAssembly [J], whichever the route."""
	return made['engine'].bondEnergy() if made['engine'] is not None else made['law'].bondEnergy


def exportBondsVtk(engine, path, which='all'):
	"""Write the bonds of a TbbmBondEngine as a legacy VTK polydata file (ParaView reads it): one
	line per bond between the current centres of its two bodies, with cell data intact (0/1),
	failureMode (0 none, 1 tensile, 2 compressive, 3 shear), sigmaT, sigmaC, tau [Pa], axialForce
	[N, tension > 0] and energy [J]. which: 'all', 'intact' or 'broken'. Returns the number of lines."""
	import numpy as np
	if which not in ('all', 'intact', 'broken'):
		raise ValueError("exportBondsVtk: which = %r must be 'all', 'intact' or 'broken'" % (which,))
	a = engine.arrays()
	keep = np.ones(len(a['id1']), dtype=bool) if which == 'all' else (a['intact'] if which == 'intact' else ~a['intact'])
	i1, i2 = a['id1'][keep], a['id2'][keep]
	used = np.unique(np.concatenate([i1, i2]))
	index = {int(b): k for k, b in enumerate(used)}
	pos = np.array([tuple(O.bodies[int(b)].state.pos) for b in used], dtype=float).reshape(-1, 3)
	lines = ['# vtk DataFile Version 3.0', 'TBBM bonds (TbbmBondEngine, %s) at iteration %d' % (which, O.iter), 'ASCII',
	         'DATASET POLYDATA', 'POINTS %d double' % len(used)]
	lines += ['%.17g %.17g %.17g' % tuple(p) for p in pos]
	lines.append('LINES %d %d' % (len(i1), 3 * len(i1)))
	lines += ['2 %d %d' % (index[int(p)], index[int(q)]) for p, q in zip(i1, i2)]
	lines.append('CELL_DATA %d' % len(i1))
	cells = [('intact', a['intact'][keep].astype(int)), ('failureMode', a['failureMode'][keep]),
	         ('sigmaT', a['stresses'][keep, 0]), ('sigmaC', a['stresses'][keep, 1]), ('tau', a['stresses'][keep, 2]),
	         ('axialForce', a['localForces'][keep, 6]), ('energy', a['energy'][keep])]
	for name, values in cells:
		kind = 'int' if values.dtype.kind in 'iub' else 'double'
		lines += ['SCALARS %s %s 1' % (name, kind), 'LOOKUP_TABLE default']
		lines += [('%d' % v) if kind == 'int' else ('%.17g' % v) for v in values]
	with open(path, 'w') as f:
		f.write('\n'.join(lines) + '\n')
	return int(len(i1))
