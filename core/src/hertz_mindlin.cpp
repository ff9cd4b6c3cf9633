#include "tbbm/hertz_mindlin.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vec3.hpp"

namespace tbbm {

using namespace detail;

double restitutionBeta(double e) noexcept {
    if (e == 1.0) return 0.0;
    const double le = std::log(e);
    return le / std::sqrt(le * le + M_PI * M_PI);
}

void HertzMindlinContact::check(const ContactMaterial& m, const char* prefix) {
    const std::string p(prefix);
    auto positive = [&](const char* key, double v) {
        if (!(v > 0) || !std::isfinite(v)) throw ParameterError(p + key, v, "must be > 0 and finite");
    };
    auto nonNegative = [&](const char* key, double v) {
        if (!(v >= 0) || !std::isfinite(v)) throw ParameterError(p + key, v, "must be >= 0 and finite");
    };
    positive("density", m.density);
    positive("young", m.young);
    if (!(m.poisson >= 0 && m.poisson < 0.5)) throw ParameterError(p + "poisson", m.poisson, "must be in [0, 0.5)");
    nonNegative("friction", m.friction);
    nonNegative("rolling_friction", m.rolling_friction);
    if (!(m.restitution > 0 && m.restitution <= 1))
        throw ParameterError(p + "restitution", m.restitution, "must be in (0, 1]");
}

void HertzMindlinContact::setup(const ContactMaterial& m) {
    if (running_) throw std::logic_error("HertzMindlinContact::setup called between starting() and stopping()");
    check(m, "contact.");
    m_ = mb_ = m;
    mixed_ = false;
    const double E = m.young, nu = m.poisson;  // for effectiveYoung/Shear only: the step has its own
    estar_ = 1.0 / ((1.0 - nu * nu) / E + (1.0 - nu * nu) / E);
    gstar_ = 1.0 / (2.0 * (2.0 - nu) * (1.0 + nu) / E + 2.0 * (2.0 - nu) * (1.0 + nu) / E);
    friction_ = m.friction;
    rolling_ = m.rolling_friction;
    restitution_ = m.restitution;
    beta_ = restitutionBeta(m.restitution);  // EDEM damping ratio term
    set_up_ = true;
}

void HertzMindlinContact::setup(const ContactMaterial& a, const ContactMaterial& b) {
    if (running_) throw std::logic_error("HertzMindlinContact::setup called between starting() and stopping()");
    check(a, "contact.");
    check(b, "contact2.");
    if (a.density == b.density && a.young == b.young && a.poisson == b.poisson && a.friction == b.friction &&
        a.rolling_friction == b.rolling_friction && a.restitution == b.restitution) {
        setup(a);  // one material: the one-material arithmetic, bit for bit
        return;
    }
    m_ = a;
    mb_ = b;
    mixed_ = true;
    // EDEM's two-material moduli (bond-algorithm.md section 6): the two particles' compliances add
    estar_ = 1.0 / ((1.0 - a.poisson * a.poisson) / a.young + (1.0 - b.poisson * b.poisson) / b.young);
    gstar_ = 1.0 / (2.0 * (2.0 - a.poisson) * (1.0 + a.poisson) / a.young +
                    2.0 * (2.0 - b.poisson) * (1.0 + b.poisson) / b.young);
    // the smaller coefficient of the two surfaces governs (YADE takes the smaller friction angle)
    friction_ = std::min(a.friction, b.friction);
    rolling_ = std::min(a.rolling_friction, b.rolling_friction);
    restitution_ = std::min(a.restitution, b.restitution);
    beta_ = restitutionBeta(restitution_);
    set_up_ = true;
}

void HertzMindlinContact::starting() {
    if (!set_up_) throw std::logic_error("HertzMindlinContact::starting called before setup");
    running_ = true;
}

void HertzMindlinContact::stopping() noexcept { running_ = false; }

const std::vector<PropertyDeclaration>& HertzMindlinContact::contactProperties() {
    static const std::vector<PropertyDeclaration> props = {
        {"shear_displacement", 3, "m", 0.0},
        {"overlap0", 1, "m", 0.0},
        {"rolling_moment", 3, "N m", 0.0},
    };
    return props;
}

int HertzMindlinContact::offset(const std::string& name) {
    int off = 0;
    for (const auto& d : contactProperties()) {
        if (d.name == name) return off;
        off += d.elements;
    }
    throw std::out_of_range("HertzMindlinContact: unknown contact property '" + name + "'");
}

double HertzMindlinContact::rollingStiffness(double estar, double rstar, double delta, double mu_r) noexcept {
    // Wensrich & Katterfeld (2012) eq. for k_r as LIGGGHTS's epsd2 uses it, with k_n the Hertz tangent stiffness S_n
    const double Sn = 2.0 * estar * std::sqrt(rstar * delta);
    return 2.25 * Sn * mu_r * mu_r * rstar * rstar;
}

namespace {

// A stored tangent-plane vector carried with the pair: into the new tangent plane keeping its length,
// then turned about n by phi, the pair's spin about n times dt (YADE's ScGeom twist term, here an exact
// rotation so a rigid spin about n turns it without stretching it).
Vec3 carry(const Vec3& v, const Vec3& n, double cphi, double sphi) {
    const double len = norm(v);
    const Vec3 proj = sub(v, scale(n, dot(v, n)));
    const double plen = norm(proj);
    if (!(plen > 0)) return {0.0, 0.0, 0.0};
    const Vec3 p = scale(proj, len / plen);
    return add(scale(p, cphi), scale(cross(n, p), sphi));
}

}  // namespace

HertzMindlinResult HertzMindlinContact::calculateForce(const ElementData& a_in, const ElementData& b_in, double dt,
                                                       double* props) const noexcept {
    HertzMindlinResult out;
    const bool swapped = a_in.id > b_in.id;  // canonical: i = smaller id
    const ElementData& pi = swapped ? b_in : a_in;
    const ElementData& pj = swapped ? a_in : b_in;
    double* sp = props + kShearDisplacement;

    const Vec3 dx = sub(pj.position, pi.position);
    const double d = norm(dx);
    const double delta = pi.radius + pj.radius - d - props[kOverlap0];
    out.overlap = delta;
    double* mr = props + kRollingMoment;
    if (!(delta > 0) || !(d > 0)) {  // no contact: the tangential and rolling history ends with it
        sp[0] = sp[1] = sp[2] = 0.0;
        mr[0] = mr[1] = mr[2] = 0.0;
        return out;
    }
    out.in_contact = true;
    const Vec3 n = scale(dx, 1.0 / d);

    const double E = m_.young, nu = m_.poisson;  // one material: i and j terms are equal
    const double Estar = mixed_ ? estar_ : 1.0 / ((1.0 - nu * nu) / E + (1.0 - nu * nu) / E);
    const double Gstar = mixed_ ? gstar_ : 1.0 / (2.0 * (2.0 - nu) * (1.0 + nu) / E + 2.0 * (2.0 - nu) * (1.0 + nu) / E);
    const double Rstar = 1.0 / (1.0 / pi.radius + 1.0 / pj.radius);
    auto massOf = [&](const ElementData& e, double density) {
        return e.mass > 0 ? e.mass : density * 4.0 / 3.0 * M_PI * e.radius * e.radius * e.radius;
    };
    // materials follow the elements as passed: a is a_in's, b is b_in's
    const double mstar = 1.0 / (1.0 / massOf(pi, swapped ? mb_.density : m_.density) +
                                1.0 / massOf(pj, swapped ? m_.density : mb_.density));
    const double sqrtRd = std::sqrt(Rstar * delta);
    const double Sn = 2.0 * Estar * sqrtRd, St = 8.0 * Gstar * sqrtRd;
    const double cn = -2.0 * std::sqrt(5.0 / 6.0) * beta_ * std::sqrt(Sn * mstar);  // >= 0
    const double ct = -2.0 * std::sqrt(5.0 / 6.0) * beta_ * std::sqrt(St * mstar);  // >= 0

    // Relative velocity of j with respect to i at the contact point.
    const double li = pi.radius - delta / 2.0, lj = pj.radius - delta / 2.0;
    const Vec3 u = sub(sub(pj.velocity, scale(cross(pj.angular_velocity, n), lj)),
                       add(pi.velocity, scale(cross(pi.angular_velocity, n), li)));
    const double un = dot(u, n);  // > 0 separating
    const Vec3 ut = sub(u, scale(n, un));

    // Normal: Hertz spring plus damping, no pull (choice).
    const double Fe = (4.0 / 3.0) * Estar * std::sqrt(Rstar) * delta * std::sqrt(delta);
    const double Fn = std::max(0.0, Fe - cn * un);
    out.normal_force = Fn;

    // The pair's rotation about n in this step: the mean spin of the two particles about n (ScGeom's rule).
    const double phi = 0.5 * dot(add(pi.angular_velocity, pj.angular_velocity), n) * dt;
    const double cphi = std::cos(phi), sphi = std::sin(phi);

    // Tangential: carry the stored spring with the pair (new tangent plane, turned about n), then add u_t dt.
    Vec3 s = carry(Vec3{sp[0], sp[1], sp[2]}, n, cphi, sphi);
    s = add(s, scale(ut, dt));
    Vec3 Ft_el = scale(s, -St), Ft_d = scale(ut, -ct);
    const Vec3 Ft = add(Ft_el, Ft_d);
    const double Ftn = norm(Ft);
    if (Ftn > friction_ * Fn) {  // Coulomb: slide, the spring holds the limit force (no damping while sliding)
        Ft_el = scale(Ft, friction_ * Fn / Ftn);
        Ft_d = {0.0, 0.0, 0.0};
        s = scale(Ft_el, -1.0 / St);
        out.sliding = true;
    }
    sp[0] = s[0]; sp[1] = s[1]; sp[2] = s[2];

    // Forces: on j Fn n + Ft, on i the opposite; torques about each centre.
    ElementForces fi, fj;
    fj.force = add(scale(n, Fe), Ft_el);
    fj.dissipative_force = add(scale(n, Fn - Fe), Ft_d);
    fi.force = neg(fj.force);
    fi.dissipative_force = neg(fj.dissipative_force);
    fi.torque = cross(scale(n, li), neg(Ft_el));
    fi.dissipative_torque = cross(scale(n, li), neg(Ft_d));
    fj.torque = cross(scale(n, -lj), Ft_el);
    fj.dissipative_torque = cross(scale(n, -lj), Ft_d);
    // Rolling resistance, Ai et al. (2011) type C on the relative rolling w_r = (w_i - w_j)_t: a spring
    // M_r -= k_r w_r dt carried with the pair, a dashpot -c_r w_r, the sum capped at mu_r R* F_n.
    Vec3 M{0.0, 0.0, 0.0};
    if (rolling_ > 0) {
        const Vec3 wrel = sub(pi.angular_velocity, pj.angular_velocity);
        const Vec3 wr = sub(wrel, scale(n, dot(wrel, n)));  // the twist part is not rolling
        const double kr = rollingStiffness(Estar, Rstar, delta, rolling_);
        out.rolling_stiffness = kr;
        // Ai et al. (2011): inertia of the relative rolling, 1/I_r = 1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2),
        // with the solid sphere's I = 2/5 m r^2 (the core knows masses, not the host's inertia)
        const double mi = massOf(pi, swapped ? mb_.density : m_.density), mj = massOf(pj, swapped ? m_.density : mb_.density);
        const double Ii = 1.4 * mi * pi.radius * pi.radius, Ij = 1.4 * mj * pj.radius * pj.radius;
        const double Ir = Ii * Ij / (Ii + Ij);
        // the damping ratio of the normal and tangential dashpots, sqrt(5/6) |beta| (0 for e = 1)
        const double cr = -2.0 * std::sqrt(5.0 / 6.0) * beta_ * std::sqrt(kr * Ir);
        M = sub(carry(Vec3{mr[0], mr[1], mr[2]}, n, cphi, sphi), scale(wr, kr * dt));
        Vec3 Md = scale(wr, -cr);
        const Vec3 Mt = add(M, Md);
        const double Mtn = norm(Mt), cap = rolling_ * Rstar * Fn;
        if (Mtn > cap) {  // full mobilisation: the spring holds the cap, no damping (Ai's f = 0)
            M = Mtn > 0 ? scale(Mt, cap / Mtn) : Vec3{0.0, 0.0, 0.0};
            Md = {0.0, 0.0, 0.0};
            out.rolling_sliding = true;
        }
        // equal and opposite on the pair: M on i, -M on j
        fi.torque = add(fi.torque, M);
        fj.torque = sub(fj.torque, M);
        fi.dissipative_torque = add(fi.dissipative_torque, Md);
        fj.dissipative_torque = sub(fj.dissipative_torque, Md);
    }
    mr[0] = M[0]; mr[1] = M[1]; mr[2] = M[2];
    out.element1 = swapped ? fj : fi;
    out.element2 = swapped ? fi : fj;
    return out;
}

}  // namespace tbbm
