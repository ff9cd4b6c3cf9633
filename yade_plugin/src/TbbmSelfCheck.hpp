// Layout self-check of the TBBM YADE plugin.
//
// The plugin is compiled against the YADE 2025.2.0 headers but loaded into Debian's yade
// 2023.02a. The class layouts it relies on were measured to match; a mismatch would not crash
// but read garbage. TbbmLayoutProbe reads, from C++, the values the bond law relies on
// (scene dt/iter/time, body state, shape radius, interaction ids and geometry, forces) so that
// the Python side (tbbm_yade.selfcheck()) can compare them with what yade's Python API reports.
#pragma once

#include <core/GlobalEngine.hpp>
#include <core/Scene.hpp>

#include <string>
#include <vector>

namespace yade {

class TbbmLayoutProbe : public GlobalEngine {
	std::vector<std::string> keys;
	std::vector<Real>        values;
	void                     put(const std::string& key, Real value);
	void                     capture(const Scene* sc);

public:
	void                 action() override;
	boost::python::dict  capturedPy() const;
	boost::python::dict  probeNowPy();
	static boost::python::dict sizesPy();
	// clang-format off
	YADE_CLASS_BASE_DOC_ATTRS_CTOR_PY(TbbmLayoutProbe, GlobalEngine,
		"Layout self-check of the TBBM plugin (an engine). Each time it runs it records, as read from C++ "
		"through the plugin's headers, ``dt``, ``iter``, ``time``, the number of bodies, every body's id, "
		"position, velocity, angular velocity, mass, inertia, blockedDOFs and sphere radius, every real "
		"interaction's ids, iterMadeReal, ScGeom normal and penetrationDepth, and the synced force and torque "
		"on every body. :yref:`TbbmLayoutProbe.captured` returns them as a dict; "
		"``tbbm_yade.selfcheck()`` compares them with yade's Python API and refuses to run on a mismatch.",
		((long, nCaptured, 0, Attr::readonly, "How many times :yref:`TbbmLayoutProbe::action` ran [-]."))
		((int, maxBodies, 16, , "Record at most this many bodies and interactions [-]."))
		((int, level, 2, , "What to record: 0 scene scalars (dt, iter, time; no pointer followed), 1 also bodies (state, material id, sphere radius), 2 also forces, torques and interactions [-]. The self-check goes up level by level so that a wrong layout is named before a wrong pointer is followed.")),
		/*ctor*/,
		/*py*/
		.def("captured", &TbbmLayoutProbe::capturedPy, "Values recorded at the last run, as {key: float}.")
		.def("probeNow", &TbbmLayoutProbe::probeNowPy, "Record now from Omega's current scene and return the values.")
		.def("sizes", &TbbmLayoutProbe::sizesPy, "sizeof() of the YADE classes as the plugin sees them (information only).").staticmethod("sizes")
	);
	// clang-format on
};
REGISTER_SERIALIZABLE(TbbmLayoutProbe);

} // namespace yade
