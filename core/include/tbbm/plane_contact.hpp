// Hertz-Mindlin contact of a sphere on a moving plane (a platen), with an incremental tangential
// force: the particle-platen law of the uniaxial compression test, the law YADE's own functors give a
// Wall (Ig2_Wall_Sphere_ScGeom(hertzian=True), Ip2_FrictMat_FrictMat_MindlinPhys with
// betan = betas = sqrt(5/6)|beta(e)|, Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=False)), written
// once so that every host (YADE's TbbmPlaneEngine, LIGGGHTS's fix tbbm/plane) runs the same platens. Formulas: docs/bond-algorithm.md section 7. Same life cycle as HertzMindlinContact.
#pragma once

#include <string>
#include <vector>

#include "tbbm/common.hpp"

namespace tbbm {

// The two materials of a particle-plane contact.
struct PlaneMaterial {
    double particle_young;    // Pa
    double particle_poisson;  // -
    double plane_young;       // Pa
    double plane_poisson;     // -
    double friction;          // -, mu: |elastic tangential force| <= mu F_n
    double restitution = 1;   // -, e in (0, 1]: damping ratio sqrt(5/6) |restitutionBeta(e)|, normal and tangential
};

// A plane that translates without turning; particles touch it on the side `normal` points to.
struct Plane {
    Vec3 point{};             // m, a point of the plane at step n
    Vec3 normal{0, 0, 1};     // -, unit vector towards the particles (the host normalises it)
    Vec3 velocity{};          // m/s
};

struct PlaneContactResult {
    ElementForces particle;   // on the particle
    Vec3 plane_force{};       // N, on the plane: minus the particle's total force
    double overlap = 0;       // m, delta = r - (x - point) . normal
    double normal_force = 0;  // N, F_n >= 0 (elastic plus damping)
    double elastic_energy = 0;  // J, (8/15) E* sqrt(r) delta^(5/2) + |F_s|^2 / (2 k_s), after this step's
                                // update and Coulomb cap, k_s the current tangent stiffness; 0 apart
    bool in_contact = false;
    bool sliding = false;
};

class PlaneContact {
public:
    static constexpr int kShearForce = 0;  // 3: elastic tangential force F_s, global [N]
    static constexpr int kPropertySize = 3;

    void setup(const PlaneMaterial& material);  // throws ParameterError ("plane.particle_young" ...)
    void starting();
    void stopping() noexcept;
    bool isSetUp() const noexcept { return set_up_; }
    const PlaneMaterial& material() const noexcept { return m_; }

    static const std::vector<PropertyDeclaration>& contactProperties();
    static int propertySize() noexcept { return kPropertySize; }
    static int offset(const std::string& name);  // throws std::out_of_range

    // One step of one particle against the plane. particle.mass (kg) scales the damping (0: none);
    // the plane is not moved by it. Mutates only props; thread-safe for distinct props.
    PlaneContactResult calculateForce(const ElementData& particle, const Plane& plane, double dt,
                                      double* props) const noexcept;

private:
    PlaneMaterial m_{1.0, 0.0, 1.0, 0.0, 0.0};
    double estar_ = 0;       // Pa, 1/E* = (1 - nu_p^2)/E_p + (1 - nu_w^2)/E_w
    double shear_coef_ = 0;  // Pa, 4 G/(2 - nu) with G, nu the means of the two materials' values
    double zeta_ = 0;        // -, damping ratio sqrt(5/6) |beta(e)|
    bool set_up_ = false;
    bool running_ = false;
};

}  // namespace tbbm
