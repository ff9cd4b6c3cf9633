// Sphere-platen contacts on the core's tbbm::PlaneContact: YADE state in, one core call per (wall,
// sphere) pair, loads out in a fixed order. Formulas live in core/ (plane_contact.cpp); this file
// only translates and books.
#include "TbbmEngineOrder.hpp"
#include "TbbmNumpy.hpp"
#include "TbbmPlaneEngine.hpp"

#include <tbbm/structural_loads.hpp>

#include <core/Body.hpp>
#include <core/InteractionLoop.hpp>
#include <core/Omega.hpp>
#include <core/Scene.hpp>
#include <core/State.hpp>
#include <pkg/common/ElastMat.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/common/Wall.hpp>

#include <boost/python.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace yade {

YADE_PLUGIN((TbbmPlaneEngine));

namespace {
	constexpr std::size_t S = std::size_t(tbbm::PlaneContact::kPropertySize); // 3: F_s
	constexpr std::size_t kParallelPairs = 512; // (wall, sphere) pairs from which the core calls run on all threads
	constexpr std::size_t kParallelScan = 2048; // spheres from which the rebuild criterion's pass runs on all threads

	[[noreturn]] void refuse(const std::string& what) { throw std::invalid_argument("TbbmPlaneEngine." + what); }

	std::string item(const char* name, std::size_t k) { return std::string(name) + "[" + std::to_string(k) + "]"; }


	// The requirement part of a ParameterError's message ("<key> = <value>: <requirement>").
	std::string requirement(const tbbm::ParameterError& e)
	{
		const std::string w = e.what(), head = e.key() + " = " + e.value() + ": ";
		return w.compare(0, head.size(), head) == 0 ? w.substr(head.size()) : w;
	}
} // namespace

// ================================================================ checks

void TbbmPlaneEngine::refuseParameter(const tbbm::ParameterError& e, std::size_t wall, Body::id_t body) const
{
	const std::string& key = e.key();
	std::string        name;
	if (key == "plane.plane_young") name = item("young", wall);
	else if (key == "plane.plane_poisson")
		name = item("poisson", wall);
	else if (key == "plane.friction")
		name = item("friction", wall);
	else if (key == "plane.restitution")
		name = item("restitution", wall);
	if (!name.empty()) refuse(name + " = " + e.value() + ": " + requirement(e) + " (wall " + std::to_string(wall) + ")");
	// the particle side: the sphere's material
	const std::string attr = key == "plane.particle_young" ? "young" : key == "plane.particle_poisson" ? "poisson" : key;
	refuse("ids: body " + std::to_string(body) + ": its material's ElastMat." + attr + " = " + e.value() + ": " + requirement(e) + " (against wall "
	       + std::to_string(wall) + ")");
}

void TbbmPlaneEngine::checkMaterials() const
{
	const std::size_t n = walls.size();
	auto              size = [&](const char* name, std::size_t m, bool emptyOk) {
                if (m != n && !(emptyOk && m == 0))
                        refuse(std::string(name) + " has " + std::to_string(m) + " entries for " + std::to_string(n) + " walls (one per wall"
                               + (emptyOk ? "; empty: 1 for every wall)" : ")"));
	};
	size("young", young.size(), false);
	size("poisson", poisson.size(), false);
	size("friction", friction.size(), false);
	size("restitution", restitution.size(), true);
	if (!std::isfinite(double(skin))) refuse("skin = " + std::to_string(double(skin)) + ": must be finite (< 0: 0.5 times the smallest radius; 0: no list)");
	checkMotion();
	for (std::size_t k = 0; k < n; ++k) {
		tbbm::PlaneMaterial m { 1.0, 0.0, double(young[k]), double(poisson[k]), double(friction[k]), restitution.empty() ? 1.0 : double(restitution[k]) };
		tbbm::PlaneContact  law;
		try {
			law.setup(m); // the particle side here is a valid placeholder: only the wall's values are checked
		} catch (const tbbm::ParameterError& e) {
			refuseParameter(e, k, -1);
		}
	}
}

void TbbmPlaneEngine::checkMotion() const
{
	const std::size_t n = walls.size();
	auto              size = [&](const char* name, std::size_t m, const char* empty) {
                if (m != n && !(empty && m == 0))
                        refuse(std::string(name) + " has " + std::to_string(m) + " entries for " + std::to_string(n) + " walls (one per wall"
                               + (empty ? std::string("; empty: ") + empty + ")" : std::string(")")));
	};
	size("force", force.size(), "every wall prescribed");
	size("forceUntil", forceUntil.size(), "inf for every wall");
	size("forceRamp", forceRamp.size(), "0 for every wall");
	size("thenVel", thenVel.size(), "0 for every wall");
	size("speed", speed.size(), "0 for every wall");
	bool driven = false;
	for (std::size_t k = 0; k < force.size(); ++k)
		driven = driven || forceDriven(k);
	size("wallMass", wallMass.size(), driven ? nullptr : "no force-driven wall");
	const auto bad = [](const char* name, std::size_t k, double x, const char* rule) {
		refuse(item(name, k) + " = " + std::to_string(x) + ": " + rule + " (wall " + std::to_string(k) + ")");
	};
	for (std::size_t k = 0; k < force.size(); ++k) {
		const double f = double(force[k]);
		if (std::isnan(f)) continue;
		if (!(f >= 0) || !std::isfinite(f)) bad("force", k, f, "must be >= 0 and finite, or NaN for a wall on its prescribed vel");
		const double m = double(wallMass[k]);
		if (!(m > 0) || !std::isfinite(m)) bad("wallMass", k, m, "must be > 0 and finite (the mass of a force-driven wall)");
	}
	for (std::size_t k = 0; k < forceUntil.size(); ++k)
		if (!(double(forceUntil[k]) >= 0)) bad("forceUntil", k, double(forceUntil[k]), "must be >= 0 (inf: the whole run)");
	for (std::size_t k = 0; k < forceRamp.size(); ++k)
		if (!(double(forceRamp[k]) >= 0) || !std::isfinite(double(forceRamp[k])))
			bad("forceRamp", k, double(forceRamp[k]), "must be >= 0 and finite (0: the whole force at once)");
	for (std::size_t k = 0; k < thenVel.size(); ++k)
		for (int c = 0; c < 3; ++c)
			if (!std::isfinite(double(thenVel[k][c]))) bad("thenVel", k, double(thenVel[k][c]), "must be finite");
	for (std::size_t k = 0; k < speed.size(); ++k)
		if (!std::isfinite(double(speed[k]))) bad("speed", k, double(speed[k]), "must be finite");
	if (!(double(damping) >= 0 && double(damping) < 1)) refuse("damping = " + std::to_string(double(damping)) + ": must be in [0, 1)");
	if (std::isnan(double(dampingUntil))) refuse("dampingUntil = nan: must be a time (inf: always)");
	if (carriedBy.size() != carried.size())
		refuse("carriedBy has " + std::to_string(carriedBy.size()) + " entries for " + std::to_string(carried.size())
		       + " carried bodies (one wall index per carried body)");
	for (std::size_t j = 0; j < carriedBy.size(); ++j)
		if (carriedBy[j] < 0 || std::size_t(carriedBy[j]) >= n)
			refuse(item("carriedBy", j) + " = " + std::to_string(carriedBy[j]) + ": no such wall (" + std::to_string(n) + " walls)");
}

void TbbmPlaneEngine::checkCarried() const
{
	// every step (a body may be erased or freed between steps); repeats are refused when the runtime is built
	const auto& bodies = *scene->bodies;
	for (std::size_t j = 0; j < carried.size(); ++j) {
		const int         id   = carried[j];
		const std::string name = item("carried", j) + " (body " + std::to_string(id) + ")";
		if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[id]) refuse(name + ": no such body");
		if (std::find(walls.begin(), walls.end(), id) != walls.end()) refuse(name + " is one of the walls");
		const std::size_t k    = std::size_t(carriedBy[j]);
		const auto*       w    = static_cast<const Wall*>(bodies[walls[k]]->shape.get()); // checkWalls made sure
		const char        axis = "xyz"[w->axis];
		if (!(bodies[id]->state->blockedDOFs & State::axisDOF(w->axis)))
			refuse(name + ": its DOF along the axis of its wall " + std::to_string(k) + " is free: block '" + axis
			       + "' (blockedDOFs), so that NewtonIntegrator moves it with the velocity this engine gives it");
	}
}

void TbbmPlaneEngine::checkWalls()
{
	checkMaterials();
	const auto& bodies = *scene->bodies;
	rt.planes.assign(walls.size(), tbbm::Plane {});
	std::unordered_set<int> seen;
	for (std::size_t k = 0; k < walls.size(); ++k) {
		const int         id   = walls[k];
		const std::string name = item("walls", k) + " (body " + std::to_string(id) + ")";
		if (!seen.insert(id).second) refuse(name + ": this wall is given twice");
		if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[id]) refuse(name + ": no such body");
		const Body& b = *bodies[id];
		const auto* w = dynamic_cast<const Wall*>(b.shape.get());
		if (!w) refuse(name + " is a " + (b.shape ? b.shape->getClassName() : std::string("body without shape")) + ", not a Wall");
		if (w->axis < 0 || w->axis > 2) refuse(name + ": Wall.axis = " + std::to_string(w->axis) + ": must be 0, 1 or 2");
		if (w->sense != 1 && w->sense != -1)
			refuse(name + ": Wall.sense = " + std::to_string(w->sense)
			       + ": must be +1 or -1 (the side the particles are on; 0, both sides, is not a platen)");
		if (forceDriven(k) && !(b.state->blockedDOFs & State::axisDOF(w->axis)))
			refuse(item("force", k) + ": " + name + " has its DOF along its axis free: block it (blockedDOFs 'xyzXYZ'), this engine sets its velocity");
		tbbm::Plane& p = rt.planes[k];
		for (int c = 0; c < 3; ++c) {
			p.point[c]    = double(b.state->pos[c]);
			p.velocity[c] = double(b.state->vel[c]);
			p.normal[c]   = c == w->axis ? double(w->sense) : 0.0;
		}
	}
	checkCarried();
}

void TbbmPlaneEngine::checkEngineOrder() const
{
	tbbm_engine_order::requireBetweenResetterAndIntegrator(*scene, this, "TbbmPlaneEngine");
}

void TbbmPlaneEngine::buildRuntime()
{
	const auto& bodies = *scene->bodies;
	rt.ready           = false; // until built (a refusal below leaves it unbuilt)
	// the spheres, increasing id
	std::vector<Body::id_t> list;
	if (ids.empty()) {
		for (std::size_t i = 0; i < bodies.size(); ++i)
			if (bodies[i] && dynamic_cast<const Sphere*>(bodies[i]->shape.get())) list.push_back(Body::id_t(i));
	} else {
		list.assign(ids.begin(), ids.end());
		std::sort(list.begin(), list.end());
		for (std::size_t r = 0; r < list.size(); ++r) {
			const Body::id_t id = list[r];
			if (r > 0 && list[r - 1] == id) refuse("ids: body " + std::to_string(id) + " is given twice");
			if (id < 0 || std::size_t(id) >= bodies.size() || !bodies[id]) refuse("ids: body " + std::to_string(id) + " does not exist");
			const Body& b = *bodies[id];
			if (!dynamic_cast<const Sphere*>(b.shape.get()))
				refuse("ids: body " + std::to_string(id) + " is a " + (b.shape ? b.shape->getClassName() : std::string("body without shape")) + ", not a Sphere");
		}
	}
	const std::size_t       n = list.size();
	rt.radius.assign(n, 0.0);
	rt.material.assign(n, nullptr);
	rt.kind.assign(n, 0);
	rt.particleMats.clear();
	for (std::size_t s = 0; s < n; ++s) {
		const Body& b = *bodies[list[s]];
		const auto* m = dynamic_cast<const ElastMat*>(b.material.get());
		if (!m)
			refuse("ids: body " + std::to_string(list[s]) + " has material " + (b.material ? b.material->getClassName() : std::string("none"))
			       + ", not an ElastMat (the particle side needs young and poisson: ElastMat, FrictMat, TimoshenkoBondMat)");
		rt.radius[s]   = double(static_cast<const Sphere*>(b.shape.get())->radius);
		rt.material[s] = b.material.get();
		auto it        = std::find(rt.particleMats.begin(), rt.particleMats.end(), m);
		rt.kind[s]     = int(it - rt.particleMats.begin());
		if (it == rt.particleMats.end()) rt.particleMats.push_back(m);
	}
	// the tangential state, carried over by (wall id, sphere id) when either list changed
	const std::size_t W = walls.size();
	const bool same = stateWalls == walls && stateSpheres.size() == n && std::equal(list.begin(), list.end(), stateSpheres.begin())
	        && shearForce.size() == W * n * S;
	if (!same) {
		std::vector<Real>                 next(W * n * S, Real(0));
		std::unordered_map<int, std::size_t> oldWall, oldSphere;
		for (std::size_t k = 0; k < stateWalls.size(); ++k)
			oldWall[stateWalls[k]] = k;
		for (std::size_t s = 0; s < stateSpheres.size(); ++s)
			oldSphere[stateSpheres[s]] = s;
		const std::size_t m = stateSpheres.size();
		if (shearForce.size() == stateWalls.size() * m * S)
			for (std::size_t k = 0; k < W; ++k) {
				auto wk = oldWall.find(walls[k]);
				if (wk == oldWall.end()) continue;
				for (std::size_t s = 0; s < n; ++s) {
					auto ss = oldSphere.find(int(list[s]));
					if (ss == oldSphere.end()) continue;
					for (std::size_t c = 0; c < S; ++c)
						next[(k * n + s) * S + c] = shearForce[(wk->second * m + ss->second) * S + c];
				}
			}
		shearForce.swap(next);
		stateWalls = walls;
		stateSpheres.assign(list.begin(), list.end());
	}
	rt.spheres.swap(list);
	rt.rmin = n ? *std::min_element(rt.radius.begin(), rt.radius.end()) : 0.0;
	rt.listed  = false; // indices changed: the candidate lists are rebuilt before use
	rt.pairs.clear();
	rt.results.clear();
	rt.touching.clear();
	std::vector<int> carriedSorted(carried.begin(), carried.end());
	std::sort(carriedSorted.begin(), carriedSorted.end());
	const auto twice = std::adjacent_find(carriedSorted.begin(), carriedSorted.end());
	if (twice != carriedSorted.end()) refuse("carried: body " + std::to_string(*twice) + " is given twice (a body moves with one wall)");
	rt.walls   = walls;
	rt.ids     = ids;
	rt.carried = carried;
	rt.nBodies = bodies.size();
	rt.ready   = true;
	// the bond engine reads the velocities the step starts with: a carried body's new one, set here, would reach it a step early
	if (!carried.empty()) {
		const std::size_t self = tbbm_engine_order::indexOf(*scene, this);
		for (std::size_t i = self + 1; i < scene->engines.size(); ++i) {
			const Engine* e = scene->engines[i].get();
			if (!e || e->dead) continue;
			if (dynamic_cast<const NewtonIntegrator*>(e)) break;
			if (e->getClassName() == "TbbmBondEngine")
				std::cerr << "TbbmPlaneEngine: TbbmBondEngine runs after it and would read the carried bodies' velocities of the coming "
				             "move instead of those the step starts with: put TbbmPlaneEngine after TbbmBondEngine" << std::endl;
		}
	}
	// a sphere-wall functor in an InteractionLoop would add a second platen force
	for (const auto& e : scene->engines)
		if (const auto* loop = dynamic_cast<const InteractionLoop*>(e.get()))
			for (const auto& f : loop->geomDispatcher->functors)
				if (f && f->getClassName().find("Wall") != std::string::npos)
					std::cerr << "TbbmPlaneEngine: the InteractionLoop has " << f->getClassName()
					          << ": walls of this engine would get a second contact force there; remove it (or the walls' bounds)" << std::endl;
}

void TbbmPlaneEngine::setUpLaws()
{
	// one law per (wall, particle material); a few flops each, so every step (attributes may change)
	const std::size_t W = walls.size(), M = rt.particleMats.size();
	rt.laws.assign(W * M, tbbm::PlaneContact {});
	for (std::size_t k = 0; k < W; ++k)
		for (std::size_t j = 0; j < M; ++j) {
			const ElastMat*     pm = rt.particleMats[j];
			tbbm::PlaneMaterial m { double(pm->young), double(pm->poisson), double(young[k]), double(poisson[k]), double(friction[k]),
				                restitution.empty() ? 1.0 : double(restitution[k]) };
			try {
				rt.laws[k * M + j].setup(m);
			} catch (const tbbm::ParameterError& e) {
				const std::size_t s = std::size_t(std::find(rt.kind.begin(), rt.kind.end(), int(j)) - rt.kind.begin());
				refuseParameter(e, k, s < rt.spheres.size() ? rt.spheres[s] : -1);
			}
			rt.laws[k * M + j].starting();
		}
}

// ================================================================ candidate lists
//
// Wall k (axis a, sense sigma, point p) and sphere s (centre x, radius r): the core finds them in
// contact when r - sigma (x_a - p_a) > 0, i.e. when the gap g = sigma (x_a - p_a) - r is below 0.
// A rebuild lists the pairs with g < skin. Since then g changed by sigma dx_a - sigma dp_a, so
//     g_now >= skin - (max over ALL spheres of -sigma dx_a) - sigma dp_a
// for a pair left out: while  max_s(-sigma dx_a) + sigma dp_a < skin - margin  (the largest
// displacement of any sphere towards the wall plus the wall's travel towards the spheres) no
// pair left out can touch, and the core's results are those of calling it for every pair.

bool TbbmPlaneEngine::rebuildList()
{
	// false: a sphere was erased or given another material (the runtime is stale; nothing changed)
	const auto&       bodies = *scene->bodies;
	const std::size_t n = rt.spheres.size(), W = walls.size();
	const double      want = double(skin) < 0 ? 0.5 * rt.rmin : double(skin);
	rt.pairs.clear();
	if (!(want > 0)) {
		for (std::size_t s = 0; s < n; ++s)
			for (std::size_t k = 0; k < W; ++k)
				rt.pairs.push_back(Pair { std::uint32_t(s), std::uint32_t(k) });
	} else {
		rt.refPos.resize(3 * n);
		double extent = want; // the largest |coordinate| + radius, for the round-off allowance
		for (std::size_t s = 0; s < n; ++s) {
			const shared_ptr<Body>& b = bodies[rt.spheres[s]];
			if (!b || b->material.get() != rt.material[s]) return false;
			for (int c = 0; c < 3; ++c) {
				rt.refPos[3 * s + std::size_t(c)] = double(b->state->pos[c]);
				extent = std::max(extent, std::abs(double(b->state->pos[c])) + rt.radius[s]);
			}
		}
		rt.refPoint.resize(W);
		rt.refNormal.resize(W);
		std::vector<int> axis(W);
		for (std::size_t k = 0; k < W; ++k) {
			const tbbm::Plane& p = rt.planes[k];
			axis[k]              = p.normal[0] != 0 ? 0 : p.normal[1] != 0 ? 1 : 2;
			rt.refPoint[k]       = p.point[axis[k]];
			rt.refNormal[k]      = 2 * axis[k] + (p.normal[axis[k]] > 0 ? 1 : 0);
			extent               = std::max(extent, std::abs(p.point[axis[k]]));
		}
		for (std::size_t s = 0; s < n; ++s)
			for (std::size_t k = 0; k < W; ++k) {
				const int     a = axis[k];
				const double  g = (rt.refPos[3 * s + std::size_t(a)] - rt.planes[k].point[a]) * rt.planes[k].normal[a] - rt.radius[s]; // the core's height, less r
				const Real*   f = shearForce.data() + (k * n + s) * S;
				// a tangential force left over (even -0) is the core's to reset: the pair stays a candidate
				const bool    left = f[0] != 0 || f[1] != 0 || f[2] != 0 || std::signbit(f[0]) || std::signbit(f[1]) || std::signbit(f[2]);
				if (!(g >= want) || left) rt.pairs.push_back(Pair { std::uint32_t(s), std::uint32_t(k) });
			}
		// the rounding of the subtractions above and in the criterion, a few ulps of the coordinates
		rt.margin = 16 * DBL_EPSILON * (extent + want);
		++rebuilds;
	}
	rt.skin     = want;
	rt.skinAttr = double(skin);
	rt.results.resize(rt.pairs.size());
	rt.touching.assign(rt.pairs.size(), 0);
	rt.listed = true;
	return true;
}

bool TbbmPlaneEngine::criterionHolds(const double lo[3], const double hi[3]) const
{
	// lo, hi: the extreme displacements of the spheres per axis since the rebuild [m]
	for (std::size_t k = 0; k < walls.size(); ++k) {
		const tbbm::Plane& p    = rt.planes[k];
		const int          a    = p.normal[0] != 0 ? 0 : p.normal[1] != 0 ? 1 : 2;
		const bool         up   = p.normal[a] > 0;
		if (rt.refNormal[k] != 2 * a + (up ? 1 : 0)) return false; // the wall turned
		const double towards = up ? -lo[a] : hi[a];                            // largest sphere displacement towards the wall
		const double travel  = (p.point[a] - rt.refPoint[k]) * p.normal[a];   // the wall's travel towards the spheres
		if (!(towards + travel < rt.skin - rt.margin)) return false;
	}
	return true;
}

void TbbmPlaneEngine::pairStep(std::size_t pi, double dt, bool& stale)
{
	const auto&             bodies = *scene->bodies;
	const std::size_t       n = rt.spheres.size(), M = rt.particleMats.size();
	const Pair&             q = rt.pairs[pi];
	const std::size_t       s = q.s, k = q.k;
	const shared_ptr<Body>& b = bodies[rt.spheres[s]];
	if (!b || b->material.get() != rt.material[s]) {
		stale = true;
		return;
	}
	const State&      st = *b->state;
	tbbm::ElementData e;
	e.id     = long(b->id);
	e.radius = rt.radius[s];
	e.mass   = double(st.mass);
	for (int c = 0; c < 3; ++c) {
		e.position[c]         = double(st.pos[c]);
		e.velocity[c]         = double(st.vel[c]);
		e.angular_velocity[c] = double(st.angVel[c]);
	}
	const std::size_t              slot = k * n + s;
	const tbbm::PlaneContactResult r    = rt.laws[k * M + std::size_t(rt.kind[s])].calculateForce(e, rt.planes[k], dt, shearForce.data() + slot * S);
	rt.touching[pi]                     = r.in_contact ? 1 : 0;
	if (r.in_contact) rt.results[pi] = r;
}

bool TbbmPlaneEngine::computePairs(double dt)
{
	// false: a sphere was erased or given another material
	const std::size_t P     = rt.pairs.size();
	bool              stale = false;
#ifdef YADE_OPENMP
// a few hundred pairs take microseconds: threads would cost more than they save
#pragma omp parallel for schedule(static) reduction(|| : stale) if (P >= kParallelPairs)
#endif
	for (long pi = 0; pi < long(P); ++pi)
		pairStep(std::size_t(pi), dt, stale);
	return !stale;
}

bool TbbmPlaneEngine::scanAndCompute(double dt, bool& stale)
{
	// The criterion's pass over every sphere and the core calls for the listed pairs in one parallel
	// region (each fork and join waits for a preempted thread on a busy machine): the pairs are
	// computed before the criterion is known, their tangential forces saved first and put back if the
	// list turns out stale (a rebuild, rarely), so nothing changes then. The pass also checks that no
	// sphere was erased or given another material, as the core calls would find.
	const auto&       bodies = *scene->bodies;
	const std::size_t n = rt.spheres.size(), P = rt.pairs.size();
	rt.saved.resize(P * S);
	double lo0 = 0, lo1 = 0, lo2 = 0, hi0 = 0, hi1 = 0, hi2 = 0; // extreme displacements per axis [m]
	bool   bad = false, gone = false, goneInPairs = false;
#ifdef YADE_OPENMP
#pragma omp parallel if (n >= kParallelScan || P >= kParallelPairs)
#endif
	{
#ifdef YADE_OPENMP
#pragma omp for schedule(static) nowait reduction(min : lo0, lo1, lo2) reduction(max : hi0, hi1, hi2) reduction(|| : gone, bad)
#endif
		for (long si = 0; si < long(n); ++si) {
			const std::size_t s = std::size_t(si);
			// bodies and states lie scattered on the heap, one pointer after the other: fetch them ahead
			if (s + 16 < n)
				if (const Body* ahead = bodies[rt.spheres[s + 16]].get()) __builtin_prefetch(ahead);
			if (s + 8 < n)
				if (const Body* ahead = bodies[rt.spheres[s + 8]].get()) __builtin_prefetch(&ahead->state->pos);
			const shared_ptr<Body>& b = bodies[rt.spheres[s]];
			if (!b || b->material.get() != rt.material[s]) {
				gone = true;
				continue;
			}
			const Vector3r& x  = b->state->pos;
			const double    d0 = double(x[0]) - rt.refPos[3 * s], d1 = double(x[1]) - rt.refPos[3 * s + 1], d2 = double(x[2]) - rt.refPos[3 * s + 2];
			if (!std::isfinite(d0 + d1 + d2)) bad = true; // a NaN would slip through min and max
			lo0 = std::min(lo0, d0);
			lo1 = std::min(lo1, d1);
			lo2 = std::min(lo2, d2);
			hi0 = std::max(hi0, d0);
			hi1 = std::max(hi1, d1);
			hi2 = std::max(hi2, d2);
		}
#ifdef YADE_OPENMP
#pragma omp for schedule(static) nowait reduction(|| : goneInPairs)
#endif
		for (long pi = 0; pi < long(P); ++pi) {
			const Pair& q = rt.pairs[std::size_t(pi)];
			const Real* f = shearForce.data() + (q.k * n + q.s) * S;
			std::copy(f, f + S, rt.saved.begin() + std::ptrdiff_t(std::size_t(pi) * S));
			pairStep(std::size_t(pi), dt, goneInPairs);
		}
	}
	// the reductions are complete after the region's join
	const double lo[3] = { lo0, lo1, lo2 }, hi[3] = { hi0, hi1, hi2 };
	stale = gone || goneInPairs;
	if (!stale && !bad && criterionHolds(lo, hi)) return true;
	for (std::size_t pi = 0; pi < P; ++pi) {
		Real* f = shearForce.data() + (rt.pairs[pi].k * n + rt.pairs[pi].s) * S;
		std::copy(rt.saved.begin() + std::ptrdiff_t(pi * S), rt.saved.begin() + std::ptrdiff_t((pi + 1) * S), f);
	}
	return false;
}

void TbbmPlaneEngine::pyValidate()
{
	scene = Omega::instance().getScene().get(); // the current scene (an engine keeps the one it was made in until it runs)
	checkEngineOrder();
	checkWalls();
	buildRuntime();
	setUpLaws();
}

void TbbmPlaneEngine::postLoad(TbbmPlaneEngine&)
{
	// on construction with attributes and after O.load: the per-wall values alone (the bodies are
	// checked at the first step: while loading, the scene is not yet the current one)
	if (shearForce.size() != stateWalls.size() * stateSpheres.size() * S)
		refuse("shearForce: inconsistent saved state (" + std::to_string(shearForce.size()) + " values for " + std::to_string(stateWalls.size())
		       + " walls and " + std::to_string(stateSpheres.size()) + " spheres)");
	checkMaterials();
	rt.ready = false;
}

// ================================================================ run time

void TbbmPlaneEngine::action()
{
	checkEngineOrder();
	checkWalls();
	const auto& bodies = *scene->bodies;
	if (!rt.ready || rt.walls != walls || rt.ids != ids || rt.carried != carried || rt.nBodies != bodies.size()) buildRuntime();
	const std::size_t W = walls.size();
	const double      dt = double(scene->dt);
	for (int pass = 0; pass < 2; ++pass) {
		setUpLaws();
		bool stale = false; // a sphere erased or given another material since the runtime was built
		// the common step: the list built for this skin, checked by the criterion in the same pass
		const bool listed = rt.listed && double(skin) == rt.skinAttr;
		if (listed && rt.skin > 0 && scanAndCompute(dt, stale)) break;
		if (!stale) {
			if (!listed || rt.skin > 0) stale = !rebuildList(); // (skin 0: every pair is listed)
			if (!stale) stale = !computePairs(dt);
		}
		if (!stale) break;
		if (pass == 1) refuse("ids: the spheres changed while the step ran");
		buildRuntime(); // nothing was applied yet; the state of the pairs that stay is carried over
	}
	// loads in a fixed order: spheres in increasing id (walls in list order for each: the pairs'
	// order), then each wall's reaction summed in increasing sphere id, added from this thread
	const std::size_t P = rt.pairs.size();
	wallForces.assign(W, Vector3r::Zero());
	nContacts.assign(W, 0);
	Real energy = 0;
	for (std::size_t p = 0; p < P;) {
		const std::size_t s = rt.pairs[p].s;
		Vector3r          f = Vector3r::Zero(), m = Vector3r::Zero();
		bool              any = false;
		for (; p < P && rt.pairs[p].s == s; ++p) {
			if (!rt.touching[p]) continue;
			const std::size_t               k = rt.pairs[p].k;
			const tbbm::PlaneContactResult& r = rt.results[p];
			const Vector3r                  fs(
                                r.particle.force[0] + r.particle.dissipative_force[0], r.particle.force[1] + r.particle.dissipative_force[1],
                                r.particle.force[2] + r.particle.dissipative_force[2]);
			const Vector3r ms(
			        r.particle.torque[0] + r.particle.dissipative_torque[0], r.particle.torque[1] + r.particle.dissipative_torque[1],
			        r.particle.torque[2] + r.particle.dissipative_torque[2]);
			if (any) {
				f += fs;
				m += ms;
			} else {
				f = fs;
				m = ms;
			}
			any = true;
			wallForces[k] += Vector3r(r.plane_force[0], r.plane_force[1], r.plane_force[2]);
			++nContacts[k];
		}
		if (!any) continue;
		scene->forces.addForce(rt.spheres[s], f);
		scene->forces.addTorque(rt.spheres[s], m);
	}
	moveWalls(dt, rt.moving);
	for (std::size_t k = 0; k < W; ++k) {
		if (nContacts[k]) scene->forces.addForce(walls[k], wallForces[k]);
		// the wall's push on the spheres along its path in this step: external work for the energy balance
		const tbbm::Vec3& v = rt.moving[k];
		work -= (wallForces[k][0] * v[0] + wallForces[k][1] * v[1] + wallForces[k][2] * v[2]) * dt;
		for (std::size_t p = 0; p < P; ++p)
			if (rt.touching[p] && rt.pairs[p].k == k) energy += rt.results[p].elastic_energy;
	}
	lastEnergy = energy;
}

// ================================================================ force-driven walls, carried bodies

void TbbmPlaneEngine::moveWalls(double dt, std::vector<tbbm::Vec3>& moving)
{
	const auto&       bodies = *scene->bodies;
	const std::size_t W      = walls.size();
	moving.assign(rt.planes.size(), tbbm::Vec3 {});
	for (std::size_t k = 0; k < W; ++k)
		moving[k] = rt.planes[k].velocity; // a prescribed wall moves as its contacts saw it
	if (!force.empty()) {
		if (speed.size() != W) speed.assign(W, Real(0)); // empty: from rest (checkMotion refused other sizes)
		// the start of the step as the reference counts it: O.time, a running sum of the dt's, drifts off iter dt by rounding
		const double t = double(scene->iter) * dt;
		for (std::size_t k = 0; k < W; ++k) {
			if (!forceDriven(k)) continue;
			const tbbm::Vec3& n = rt.planes[k].normal;
			tbbm::Vec3        v {};
			if (!forceUntil.empty() && !(t < double(forceUntil[k]))) {
				if (!thenVel.empty())
					for (int c = 0; c < 3; ++c)
						v[c] = double(thenVel[k][c]);
			} else {
				// the operations in the reference's order (wall_velocity_step), for the same bits up to the force's sum
				const Vector3r& f    = wallForces[k];
				const double    push = -(double(f[0]) * n[0] + double(f[1]) * n[1] + double(f[2]) * n[2]);
				const double    mass = double(wallMass[k]);
				const double    ramp = forceRamp.empty() ? 0.0 : double(forceRamp[k]);
				double          r    = double(force[k]) * tbbm::rampFactor(t, ramp) - push;
				double          u    = double(speed[k]);
				if (double(damping) > 0 && t < double(dampingUntil)) {
					const double predicted = u + 0.5 * dt * r / mass;
					const double x         = r * predicted;
					r                      = r * (1.0 - double(damping) * double((x > 0) - (x < 0)));
				}
				u        = u + dt * r / mass;
				speed[k] = Real(u);
				for (int c = 0; c < 3; ++c)
					v[c] = u * n[c];
			}
			bodies[walls[k]]->state->vel = Vector3r(v[0], v[1], v[2]);
			moving[k]                    = v;
		}
	}
	// sealed to the wall along its axis (that DOF blocked): NewtonIntegrator moves it by the wall's vel dt
	for (std::size_t j = 0; j < carried.size(); ++j) {
		const std::size_t k = std::size_t(carriedBy[j]);
		const int         a = rt.planes[k].normal[0] != 0 ? 0 : rt.planes[k].normal[1] != 0 ? 1 : 2;
		bodies[carried[j]]->state->vel[a] = Real(moving[k][a]);
	}
}

// ================================================================ Python

std::size_t TbbmPlaneEngine::wallIndex(long k, const char* caller) const
{
	const long n = long(walls.size());
	if (k < 0) k += n;
	if (k < 0 || k >= n) {
		PyErr_SetString(
		        PyExc_IndexError, ("TbbmPlaneEngine." + std::string(caller) + ": wall index " + std::to_string(k) + " out of range (" + std::to_string(n) + " walls)").c_str());
		boost::python::throw_error_already_set();
	}
	return std::size_t(k);
}

Vector3r TbbmPlaneEngine::pyWallForce(long k) const
{
	const std::size_t i = wallIndex(k, "wallForce");
	return i < wallForces.size() ? wallForces[i] : Vector3r::Zero();
}

boost::python::dict TbbmPlaneEngine::pyContacts(long k) const
{
	const std::size_t         w = wallIndex(k, "contacts");
	const std::size_t         n = rt.spheres.size();
	std::vector<std::int32_t> id;
	std::vector<double>       overlap, fn, shear, tang, force, energy;
	std::vector<unsigned char> sliding;
	if (rt.ready && rt.listed && w < rt.walls.size() && rt.touching.size() == rt.pairs.size())
		for (std::size_t p = 0; p < rt.pairs.size(); ++p) {
			if (rt.pairs[p].k != w || !rt.touching[p]) continue;
			const std::size_t               slot = w * n + rt.pairs[p].s;
			const tbbm::PlaneContactResult& r    = rt.results[p];
			id.push_back(std::int32_t(rt.spheres[rt.pairs[p].s]));
			overlap.push_back(r.overlap);
			fn.push_back(r.normal_force);
			energy.push_back(r.elastic_energy);
			sliding.push_back(r.sliding ? 1 : 0);
			const tbbm::Vec3& nrm = rt.planes.size() > w ? rt.planes[w].normal : tbbm::Vec3 { 0, 0, 1 };
			double            ftot[3], along = 0;
			for (int c = 0; c < 3; ++c) {
				ftot[c] = r.particle.force[c] + r.particle.dissipative_force[c];
				along += ftot[c] * nrm[c];
			}
			for (int c = 0; c < 3; ++c) {
				shear.push_back(double(shearForce[slot * S + std::size_t(c)]));
				tang.push_back(ftot[c] - along * nrm[c]);
				force.push_back(ftot[c]);
			}
		}
	boost::python::dict d;
	const std::size_t   m  = id.size();
	d["id"]              = tbbm_numpy::array(id.data(), m, 1, "int32");
	d["overlap"]         = tbbm_numpy::array(overlap.data(), m, 1, "float64");
	d["normalForce"]     = tbbm_numpy::array(fn.data(), m, 1, "float64");
	d["shearForce"]      = tbbm_numpy::array(shear.data(), m, 3, "float64");
	d["tangentialForce"] = tbbm_numpy::array(tang.data(), m, 3, "float64");
	d["force"]           = tbbm_numpy::array(force.data(), m, 3, "float64");
	d["energy"]          = tbbm_numpy::array(energy.data(), m, 1, "float64");
	d["sliding"]         = tbbm_numpy::array(sliding.data(), m, 1, "bool");
	return d;
}

} // namespace yade
