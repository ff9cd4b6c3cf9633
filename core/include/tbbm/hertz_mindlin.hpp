// Hertz-Mindlin no-slip contact, EDEM's form, with an elastic-plastic rolling spring on the pair's
// relative rolling (Ai et al. 2011 type C; bond-algorithm.md section 6), for particles that touch
// without an intact bond. Same life cycle and property mechanism as TimoshenkoBeamBond.
#pragma once

#include <string>
#include <vector>

#include "tbbm/common.hpp"

namespace tbbm {

// One particle material: both particles of a contact share it (setup(m)), or each has its own (setup(a, b)).
struct ContactMaterial {
    double density;               // kg/m^3 (mass when ElementData::mass is 0)
    double young;                 // Pa
    double poisson;               // -
    double friction;              // -, sliding friction mu
    double rolling_friction = 0;  // -, mu_r
    double restitution = 1;       // -, e in (0, 1]
};

// EDEM's damping term of a restitution coefficient e in (0, 1]: beta = ln e / sqrt(ln^2 e + pi^2)
// (<= 0; 0 for e = 1). The normal dashpot is -2 sqrt(5/6) beta sqrt(S_n m*), i.e. a damping ratio of
// sqrt(5/6) |beta| of the critical 2 sqrt(S_n m*). Shared by HertzMindlinContact and PlaneContact.
double restitutionBeta(double restitution) noexcept;

struct HertzMindlinResult {
    ElementForces element1;  // on the first element as passed by the host
    ElementForces element2;  // on the second element as passed by the host
    double overlap = 0;      // m, delta = r_i + r_j - d - delta0
    double normal_force = 0; // N, Fn >= 0 (elastic plus damping)
    double rolling_stiffness = 0;  // N m/rad, k_r = 2.25 S_n mu_r^2 R*^2 (0 without rolling friction)
    bool in_contact = false;
    bool sliding = false;
    bool rolling_sliding = false;  // the rolling moment is at its cap mu_r R* F_n
};

class HertzMindlinContact {
public:
    static constexpr int kShearDisplacement = 0;  // 3: global tangential spring s
    static constexpr int kOverlap0 = 3;           // 1: delta0 (copy the bond's overlap0 when a bond broke)
    static constexpr int kRollingMoment = 4;      // 3: global elastic rolling moment on the smaller id, N m
    static constexpr int kPropertySize = 7;
    // Properties per contact before the rolling moment (shear displacement, overlap0): a saved state of
    // that size is this one with a zero rolling moment, appended last so the old offsets hold.
    static constexpr int kPropertySizeBeforeRolling = 4;

    void setup(const ContactMaterial& material);  // throws ParameterError ("contact.young" ...)
    // Two materials: a is the first element's as passed to calculateForce, b the second's. 1/E* and 1/G*
    // sum the two particles' terms; friction, rolling friction and restitution are the smaller of the two
    // (YADE's rule for the friction angle). Equal materials: exactly setup(a). Keys "contact.young" ...
    // for a, "contact2.young" ... for b.
    void setup(const ContactMaterial& a, const ContactMaterial& b);
    void starting();
    void stopping() noexcept;
    bool isSetUp() const noexcept { return set_up_; }
    const ContactMaterial& material() const noexcept { return m_; }          // a (the only one when one material)
    const ContactMaterial& secondMaterial() const noexcept { return mb_; }   // b (= a when one material)
    bool mixed() const noexcept { return mixed_; }
    // Pair values of a two-material model (Pa, Pa, -, -, -): E*, G* and the smaller coefficients.
    double effectiveYoung() const noexcept { return estar_; }
    double effectiveShear() const noexcept { return gstar_; }
    double friction() const noexcept { return friction_; }
    double rollingFriction() const noexcept { return rolling_; }
    double restitution() const noexcept { return restitution_; }

    static const std::vector<PropertyDeclaration>& contactProperties();
    static int propertySize() noexcept { return kPropertySize; }
    static int offset(const std::string& name);  // throws std::out_of_range

    // Rolling stiffness (N m/rad) k_r = 2.25 S_n mu_r^2 R*^2 with S_n = 2 E* sqrt(R* delta) (Wensrich &
    // Katterfeld 2012, LIGGGHTS's epsd2), for a host's stored energy |M_r|^2 / (2 k_r).
    static double rollingStiffness(double estar, double rstar, double delta, double mu_r) noexcept;

    // One step of one pair. Mutates only props; thread-safe for distinct props.
    HertzMindlinResult calculateForce(const ElementData& a, const ElementData& b, double dt, double* props) const noexcept;

private:
    static void check(const ContactMaterial& m, const char* prefix);
    ContactMaterial m_{1.0, 1.0, 0.0, 0.0};
    ContactMaterial mb_{1.0, 1.0, 0.0, 0.0};
    bool mixed_ = false;
    double estar_ = 0, gstar_ = 0;  // mixed pair only; one material keeps its own arithmetic in the step
    double friction_ = 0, rolling_ = 0, restitution_ = 1;
    double beta_ = 0;
    bool set_up_ = false;
    bool running_ = false;
};

}  // namespace tbbm
