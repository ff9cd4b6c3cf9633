// Loads on structures: YADE positions in, the core's ramp and follower loads, forces out
// (TbbmStructuralLoad.hpp). No load formula is written here.
#include "TbbmEngineOrder.hpp"
#include "TbbmNumpy.hpp"
#include "TbbmStructuralLoad.hpp"

#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <core/State.hpp>

#include <tbbm/common.hpp>
#include <tbbm/structural_loads.hpp>

#include <boost/python.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace yade {

YADE_PLUGIN((TbbmStructuralLoad));

namespace {
	[[noreturn]] void refuse(const std::string& what) { throw std::invalid_argument("TbbmStructuralLoad." + what); }
} // namespace

void TbbmStructuralLoad::checkEngineOrder() const
{
	tbbm_engine_order::requireBetweenResetterAndIntegrator(*scene, this, "TbbmStructuralLoad");
}

void TbbmStructuralLoad::build()
{
	if (kind != "dead" && kind != "line" && kind != "pressure") refuse("kind = '" + kind + "': must be 'dead', 'line' or 'pressure'");
	if (!std::isfinite(double(intensity))) refuse("intensity = " + tbbm::formatNumber(double(intensity)) + ": must be finite");
	if (!(ramp >= 0) || !std::isfinite(double(ramp))) refuse("ramp = " + tbbm::formatNumber(double(ramp)) + ": must be >= 0 and finite");
	const auto& bodies = *scene->bodies;
	auto        body   = [&](int id, const std::string& name) {
                if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[id]) refuse(name + " = " + std::to_string(id) + ": no such body");
                return Body::id_t(id);
	};
	rt.nodes.clear();
	rt.segments.clear();
	rt.triangles.clear();
	std::unordered_map<Body::id_t, std::int32_t> index;
	auto node = [&](int id, const std::string& name) {
		const Body::id_t b  = body(id, name);
		auto             it = index.find(b);
		if (it != index.end()) return it->second;
		const auto k = std::int32_t(rt.nodes.size());
		index.emplace(b, k);
		rt.nodes.push_back(b);
		return k;
	};
	if (kind == "dead") {
		if (!segments.empty() || !triangles.empty()) refuse("segments, triangles: not used by kind 'dead' (give ids, force, moment)");
		if (!force.empty() && force.size() != ids.size())
			refuse("force has " + std::to_string(force.size()) + " entries for " + std::to_string(ids.size()) + " ids (one per id, or none)");
		if (!moment.empty() && moment.size() != ids.size())
			refuse("moment has " + std::to_string(moment.size()) + " entries for " + std::to_string(ids.size()) + " ids (one per id, or none)");
		for (std::size_t k = 0; k < ids.size(); ++k)
			if (std::size_t(node(ids[k], "ids[" + std::to_string(k) + "]")) != k) refuse("ids[" + std::to_string(k) + "] = " + std::to_string(ids[k]) + ": given twice");
	} else if (kind == "line") {
		if (!ids.empty() || !triangles.empty()) refuse("ids, triangles: not used by kind 'line' (give segments)");
		if (segments.empty() || segments.size() % 2) refuse("segments has " + std::to_string(segments.size()) + " ids: must be pairs, at least one");
		if (!(axis.norm() > 0) || !std::isfinite(double(axis.norm()))) refuse("axis: must be a finite non-zero vector");
		for (std::size_t k = 0; k < segments.size(); ++k)
			rt.segments.push_back(node(segments[k], "segments[" + std::to_string(k) + "]"));
	} else {
		if (!ids.empty() || !segments.empty()) refuse("ids, segments: not used by kind 'pressure' (give triangles)");
		if (triangles.empty() || triangles.size() % 3) refuse("triangles has " + std::to_string(triangles.size()) + " ids: must be triples, at least one");
		for (std::size_t k = 0; k < triangles.size(); ++k)
			rt.triangles.push_back(node(triangles[k], "triangles[" + std::to_string(k) + "]"));
	}
	const std::size_t n = rt.nodes.size();
	rt.x.assign(3 * n, 0.0);
	rt.f.assign(3 * n, 0.0);
	if (!lastForce.empty() && lastForce.size() != 4 * n) refuse("lastForce: inconsistent saved state");
	rt.kind     = kind;
	rt.sizes[0] = ids.size();
	rt.sizes[1] = segments.size();
	rt.sizes[2] = triangles.size();
	rt.sizes[3] = force.size() + moment.size();
	rt.ready    = true;
}

double TbbmStructuralLoad::pendingWork() const
{
	// the last applied step's work with the velocities now (those at its end, after NewtonIntegrator)
	if (lastIter < 0 || lastForce.empty()) return 0.0;
	double      w = 0;
	const auto& bodies = *scene->bodies;
	for (std::size_t k = 0; 4 * k + 3 < lastForce.size(); ++k) {
		const Body::id_t id = rt.ready ? rt.nodes[k] : -1;
		if (id < 0 || !bodies[id]) continue;
		const State& s = *bodies[id]->state;
		w += double(lastForce[4 * k].dot(0.5 * (lastForce[4 * k + 2] + s.vel)) + lastForce[4 * k + 1].dot(0.5 * (lastForce[4 * k + 3] + s.angVel)))
		        * double(lastDt);
	}
	return w;
}

void TbbmStructuralLoad::action()
{
	if (!rt.ready || rt.kind != kind || rt.sizes[0] != ids.size() || rt.sizes[1] != segments.size() || rt.sizes[2] != triangles.size()
	    || rt.sizes[3] != force.size() + moment.size()) {
		checkEngineOrder();
		build();
	}
	if (lastIter >= 0 && lastIter == scene->iter - 1) work += Real(pendingWork()); // its end velocities are those now
	const auto&       bodies = *scene->bodies;
	const std::size_t n      = rt.nodes.size();
	const double      scale  = tbbm::rampFactor(double(scene->iter) * double(scene->dt), double(ramp));
	std::fill(rt.f.begin(), rt.f.end(), 0.0);
	if (kind != "dead") {
		for (std::size_t k = 0; k < n; ++k)
			for (int c = 0; c < 3; ++c)
				rt.x[3 * k + std::size_t(c)] = double(bodies[rt.nodes[k]]->state->pos[c]);
		if (kind == "line") {
			const Vector3r a     = axis.normalized();
			const double   ad[3] = { double(a[0]), double(a[1]), double(a[2]) };
			tbbm::addFollowerLineLoad(rt.x.data(), rt.segments.data(), rt.segments.size() / 2, double(intensity), ad, rt.f.data());
		} else
			tbbm::addFollowerPressure(rt.x.data(), rt.triangles.data(), rt.triangles.size() / 3, double(intensity), rt.f.data());
	}
	lastForce.resize(4 * n);
	for (std::size_t k = 0; k < n; ++k) {
		const Body::id_t id = rt.nodes[k];
		Vector3r         f  = Vector3r::Zero(), m = Vector3r::Zero();
		if (kind == "dead") {
			if (!force.empty()) f = force[k];
			if (!moment.empty()) m = moment[k];
		} else
			f = Vector3r(rt.f[3 * k], rt.f[3 * k + 1], rt.f[3 * k + 2]);
		f *= Real(scale);
		m *= Real(scale);
		if (f != Vector3r::Zero()) scene->forces.addForce(id, f);
		if (m != Vector3r::Zero()) scene->forces.addTorque(id, m);
		const State& s       = *bodies[id]->state;
		lastForce[4 * k]     = f;
		lastForce[4 * k + 1] = m;
		lastForce[4 * k + 2] = s.vel;
		lastForce[4 * k + 3] = s.angVel;
	}
	lastIter = scene->iter;
	lastDt   = scene->dt;
}

boost::python::dict TbbmStructuralLoad::pyLastLoads() const
{
	const std::size_t        n = lastForce.size() / 4;
	std::vector<long>        id(n);
	std::vector<double>      f(3 * n), m(3 * n);
	for (std::size_t k = 0; k < n; ++k) {
		id[k] = rt.ready ? long(rt.nodes[k]) : -1;
		for (int c = 0; c < 3; ++c) {
			f[3 * k + std::size_t(c)] = double(lastForce[4 * k][c]);
			m[3 * k + std::size_t(c)] = double(lastForce[4 * k + 1][c]);
		}
	}
	boost::python::dict d;
	d["ids"]    = tbbm_numpy::array(id.data(), n, 1, "int64");
	d["force"]  = tbbm_numpy::array(f.data(), n, 3, "float64");
	d["moment"] = tbbm_numpy::array(m.data(), n, 3, "float64");
	return d;
}

} // namespace yade
