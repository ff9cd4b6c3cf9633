// Loads on structures of bonded spheres in YADE (docs/structures.md): dead point forces and moments,
// follower line loads on chains and rings, follower pressures on lattice surfaces, each ramped in
// time. An adapter only: the ramp and the follower loads are the core's (tbbm/structural_loads.hpp);
// this engine gathers the nodes' positions, adds the loads to the force container and books their work.
#pragma once

#include <core/Body.hpp>
#include <core/GlobalEngine.hpp>
#include <lib/base/Math.hpp>

#include <boost/python/dict.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace yade {

class TbbmStructuralLoad : public GlobalEngine {
	// Not saved: rebuilt on the first step after creation or O.load, or when an attribute changed.
	struct Runtime {
		std::vector<Body::id_t>   nodes;     // distinct body ids the load acts on
		std::vector<std::int32_t> segments;  // line: node indices, 2 per segment
		std::vector<std::int32_t> triangles; // pressure: node indices, 3 per triangle
		std::vector<double>       x, f;      // per node, 3: positions and forces of this step
		std::string               kind;
		std::size_t               sizes[4] = { 0, 0, 0, 0 }; // ids, segments, triangles, force: what it was built for
		bool                      ready    = false;
	};
	Runtime rt;
	void    build();
	void    checkEngineOrder() const;
	double  pendingWork() const; // work of the last applied step up to the current velocities [J]

public:
	void action() override;
	void postLoad(TbbmStructuralLoad&) { rt.ready = false; }

	Real                pyWork() const { return Real(work + pendingWork()); }
	boost::python::dict pyLastLoads() const;
	virtual ~TbbmStructuralLoad() {};

	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(TbbmStructuralLoad, GlobalEngine,
		"A load on a structure of bonded spheres, scaled by the ramp factor $\\min(1, t/t_r)$ ($t$ = O.iter O.dt at the start of the step, "
		"$t_r$ = :yref:`ramp<TbbmStructuralLoad.ramp>`; 1 at once for $t_r = 0$), recomputed every step: "
		"``kind='dead'``: the force :yref:`force<TbbmStructuralLoad.force>` [i] and moment :yref:`moment<TbbmStructuralLoad.moment>` [i] on body "
		":yref:`ids<TbbmStructuralLoad.ids>` [i], in a fixed direction; "
		"``kind='line'``: a follower line load $q$ = :yref:`intensity<TbbmStructuralLoad.intensity>` [N/m] on the chain or ring of "
		":yref:`segments<TbbmStructuralLoad.segments>`, on each segment $d = x_j - x_i$ the force $q\\,(a\\times d)$ ($a$ = "
		":yref:`axis<TbbmStructuralLoad.axis>`, the unit normal of the member's plane: the left of the direction of travel seen from $+a$, inwards on "
		"a ring run anticlockwise), half on each end; "
		"``kind='pressure'``: a follower pressure $p$ = intensity [Pa] on the surface of :yref:`triangles<TbbmStructuralLoad.triangles>`, each "
		"triangle $(a, b, c)$ carrying $p\\,(x_b-x_a)\\times(x_c-x_a)/2$, a third on each node. Follower loads use the positions at the start of the "
		"step, so they turn with the deformed structure (hydrostatic pressure). The formulas are the TBBM core's (tbbm/structural_loads.hpp), as "
		"in the NumPy reference and LIGGGHTS. Place after :yref:`ForceResetter` and before :yref:`NewtonIntegrator` (refused otherwise): the load "
		"is then damped like any applied force. :yref:`work<TbbmStructuralLoad.work>` books the load's work by the leap-frog's mid-step velocities. "
		"Bad input raises ValueError naming the attribute, at the first step.",
		((string, kind, "dead", , "'dead' (point forces and moments), 'line' (follower line load on segments) or 'pressure' (follower pressure on triangles)."))
		((vector<int>, ids, , , "Bodies of a dead load [-], one per entry of force and moment."))
		((vector<Vector3r>, force, , , "Dead force on each body of ids at full load [N] (empty: none)."))
		((vector<Vector3r>, moment, , , "Dead moment on each body of ids at full load [N m] (empty: none)."))
		((vector<int>, segments, , , "Line load: body ids, two per segment, in the order along the member [-]."))
		((vector<int>, triangles, , , "Pressure: body ids, three per triangle, right-handed towards the side the pressure pushes [-]."))
		((Real, intensity, 0, , "Line load q [N/m] or pressure p [Pa] at full load (finite)."))
		((Vector3r, axis, Vector3r(0, 0, 1), , "Unit normal of a line-loaded member's plane [-] (normalised at the first step)."))
		((Real, ramp, 0, , "Ramp time $t_r$ [s]: the load grows linearly from 0 at t = 0 to its value at $t_r$; 0: at once; >= 0."))
		((Real, work, 0, Attr::hidden, "Work of the load up to the last step whose end velocities this engine saw [J] (read with externalWork())."))
		((long, lastIter, -1, Attr::hidden, "Iteration of the last applied step."))
		((Real, lastDt, 0, Attr::hidden, "Time step of the last applied step [s]."))
		((vector<Vector3r>, lastForce, , Attr::hidden, "Force and moment on each node in the last applied step, then the nodes' velocities and angular velocities at its start (4 per node)."))
		,
		/*ctor*/,
		/*py*/
		.def("externalWork", &TbbmStructuralLoad::pyWork,
		     "Work done by the load since the start [J]: the sum over steps of $F\\cdot\\frac12(v^{n-1/2}+v^{n+1/2})\\Delta t$ plus the same for the moments, the "
		     "last step's with the current velocities (call after NewtonIntegrator).")
		.def("lastLoads", &TbbmStructuralLoad::pyLastLoads,
		     "The loads of the last applied step: ids (bodies), force (n,3) [N], moment (n,3) [N m] as numpy arrays.")
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(TbbmStructuralLoad);

} // namespace yade
