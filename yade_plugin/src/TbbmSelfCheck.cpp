// Layout self-check of the TBBM YADE plugin, and the one symbol Debian's yade 2023.02a lacks.
#include "TbbmSelfCheck.hpp"

#include <core/Body.hpp>
#include <core/Cell.hpp>
#include <core/Interaction.hpp>
#include <core/Omega.hpp>
#include <core/State.hpp>
#include <pkg/common/Sphere.hpp>
#include <pkg/dem/ScGeom.hpp>

#include <omp.h>

namespace yade {

// The 2025.2.0 Cell.hpp declares this method and Cell's inline Python registration references
// it; the 2023.02a libraries do not export it. A weak definition lets the plugin load; a strong
// definition elsewhere (a newer libyade) takes precedence.
__attribute__((weak)) Vector3r Cell::bodyFluctuationVelPy(const shared_ptr<Body>& b)
{
	return bodyFluctuationVel(b->state->pos, b->state->vel, prevVelGrad);
}

void TbbmLayoutProbe::put(const std::string& key, Real value)
{
	keys.push_back(key);
	values.push_back(value);
}

void TbbmLayoutProbe::capture(const Scene* sc)
{
	keys.clear();
	values.clear();
	if (!sc) return;
	put("dt", sc->dt);
	put("iter", Real(sc->iter));
	put("time", sc->time);
	put("nThreads", Real(omp_get_max_threads()));
	if (level < 1) return; // level 0: scene scalars only, no pointer is followed
	put("nBodies", Real(sc->bodies->size()));
	Scene* msc = const_cast<Scene*>(sc);
	if (level >= 2) msc->forces.sync();
	int nb = 0;
	for (const auto& b : *sc->bodies) {
		if (!b) continue;
		if (nb++ >= maxBodies) break;
		const std::string p = "b" + std::to_string(b->id) + ".";
		const State&      s = *b->state;
		for (int k = 0; k < 3; ++k) {
			const std::string c(1, "xyz"[k]);
			put(p + "pos." + c, s.pos[k]);
			put(p + "vel." + c, s.vel[k]);
			put(p + "angVel." + c, s.angVel[k]);
			put(p + "inertia." + c, s.inertia[k]);
			if (level >= 2) {
				put(p + "force." + c, msc->forces.getForce(b->id)[k]);
				put(p + "torque." + c, msc->forces.getTorque(b->id)[k]);
			}
		}
		put(p + "mass", s.mass);
		put(p + "blockedDOFs", Real(s.blockedDOFs));
		put(p + "materialId", Real(b->material ? b->material->id : -999));
		const Sphere* sph = dynamic_cast<const Sphere*>(b->shape.get());
		put(p + "radius", sph ? sph->radius : Real(-1));
	}
	if (level < 2) return;
	int ni = 0;
	for (const auto& I : *sc->interactions) {
		if (!I || !I->isReal()) continue;
		if (ni >= maxBodies) break;
		const std::string p = "i" + std::to_string(ni++) + ".";
		put(p + "id1", Real(I->getId1()));
		put(p + "id2", Real(I->getId2()));
		put(p + "iterMadeReal", Real(I->iterMadeReal));
		const ScGeom* g = dynamic_cast<const ScGeom*>(I->geom.get());
		put(p + "penetrationDepth", g ? g->penetrationDepth : Real(-1));
		for (int k = 0; k < 3; ++k)
			put(p + "normal." + std::string(1, "xyz"[k]), g ? g->normal[k] : Real(0));
	}
	put("nRealInteractions", Real(ni));
}

void TbbmLayoutProbe::action()
{
	capture(scene);
	++nCaptured;
}

boost::python::dict TbbmLayoutProbe::capturedPy() const
{
	boost::python::dict d;
	for (size_t i = 0; i < keys.size(); ++i)
		d[keys[i]] = double(values[i]);
	return d;
}

boost::python::dict TbbmLayoutProbe::probeNowPy()
{
	capture(Omega::instance().getScene().get());
	return capturedPy();
}

boost::python::dict TbbmLayoutProbe::sizesPy()
{
	boost::python::dict d;
	d["Scene"]       = sizeof(Scene);
	d["Body"]        = sizeof(Body);
	d["State"]       = sizeof(State);
	d["Interaction"] = sizeof(Interaction);
	d["ScGeom"]      = sizeof(ScGeom);
	d["ScGeom6D"]    = sizeof(ScGeom6D);
	d["Sphere"]      = sizeof(Sphere);
	return d;
}

YADE_PLUGIN((TbbmLayoutProbe));

} // namespace yade
