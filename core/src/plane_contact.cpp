#include "tbbm/plane_contact.hpp"

#include <cmath>
#include <stdexcept>

#include "tbbm/hertz_mindlin.hpp"
#include "vec3.hpp"

namespace tbbm {

using namespace detail;

void PlaneContact::setup(const PlaneMaterial& m) {
    if (running_) throw std::logic_error("PlaneContact::setup called between starting() and stopping()");
    auto positive = [](const char* key, double v) {
        if (!(v > 0) || !std::isfinite(v)) throw ParameterError(key, v, "must be > 0 and finite");
    };
    auto poisson = [](const char* key, double v) {
        if (!(v >= 0 && v < 0.5)) throw ParameterError(key, v, "must be in [0, 0.5)");
    };
    positive("plane.particle_young", m.particle_young);
    poisson("plane.particle_poisson", m.particle_poisson);
    positive("plane.plane_young", m.plane_young);
    poisson("plane.plane_poisson", m.plane_poisson);
    if (!(m.friction >= 0) || !std::isfinite(m.friction))
        throw ParameterError("plane.friction", m.friction, "must be >= 0 and finite");
    if (!(m.restitution > 0 && m.restitution <= 1))
        throw ParameterError("plane.restitution", m.restitution, "must be in (0, 1]");
    m_ = m;
    const double Ep = m.particle_young, np = m.particle_poisson, Ew = m.plane_young, nw = m.plane_poisson;
    estar_ = 1.0 / ((1.0 - np * np) / Ep + (1.0 - nw * nw) / Ew);
    const double G = 0.5 * (Ep / (2.0 * (1.0 + np)) + Ew / (2.0 * (1.0 + nw)));
    shear_coef_ = 4.0 * G / (2.0 - 0.5 * (np + nw));
    zeta_ = -std::sqrt(5.0 / 6.0) * restitutionBeta(m.restitution);
    set_up_ = true;
}

void PlaneContact::starting() {
    if (!set_up_) throw std::logic_error("PlaneContact::starting called before setup");
    running_ = true;
}

void PlaneContact::stopping() noexcept { running_ = false; }

const std::vector<PropertyDeclaration>& PlaneContact::contactProperties() {
    static const std::vector<PropertyDeclaration> props = {
        {"shear_force", 3, "N", 0.0},
    };
    return props;
}

int PlaneContact::offset(const std::string& name) {
    int off = 0;
    for (const auto& d : contactProperties()) {
        if (d.name == name) return off;
        off += d.elements;
    }
    throw std::out_of_range("PlaneContact: unknown contact property '" + name + "'");
}

PlaneContactResult PlaneContact::calculateForce(const ElementData& p, const Plane& w, double dt,
                                                double* props) const noexcept {
    PlaneContactResult out;
    double* sf = props + kShearForce;
    const Vec3& n = w.normal;
    const double h = dot(sub(p.position, w.point), n);  // centre height above the plane
    const double delta = p.radius - h;
    out.overlap = delta;
    if (!(delta > 0)) {  // apart: the tangential history ends with the contact
        sf[0] = sf[1] = sf[2] = 0.0;
        return out;
    }
    out.in_contact = true;

    // Hertz sphere on a plane (R* = r): secant normal force, tangent normal and shear stiffness.
    const double sRd = std::sqrt(p.radius * delta);
    const double Fe = (4.0 / 3.0) * estar_ * sRd * delta;
    const double kn = 2.0 * estar_ * sRd;
    const double ks = shear_coef_ * sRd;
    const double m = p.mass > 0 ? p.mass : 0.0;  // the plane does not move in response: m* = m
    const double cn = 2.0 * zeta_ * std::sqrt(m * kn), cs = 2.0 * zeta_ * std::sqrt(m * ks);

    // Velocity of the particle relative to the plane: normal part at the centre; tangential part
    // at the contact with the spin's lever r (the contact kinematics free of granular ratcheting).
    const Vec3 vr = sub(p.velocity, w.velocity);
    const double un = dot(vr, n);  // > 0 separating
    const Vec3 slip = sub(vr, scale(cross(p.angular_velocity, n), p.radius));
    const Vec3 ut = sub(slip, scale(n, dot(slip, n)));

    // Elastic tangential force, incremental: turned with half a step of the particle's spin about
    // n (first order; the plane's normal does not turn), then F_s <- F_s - k_s u_t dt.
    Vec3 Fs{sf[0], sf[1], sf[2]};
    const Vec3 twist = scale(n, 0.5 * dt * dot(p.angular_velocity, n));
    Fs = sub(Fs, cross(Fs, twist));
    Fs = sub(Fs, scale(ut, ks * dt));

    // Normal: Hertz plus dashpot, no pull.
    double Fn = Fe - cn * un;
    if (!(Fn > 0)) Fn = 0.0;
    out.normal_force = Fn;

    // Coulomb on the elastic part: sliding keeps the limit force and drops the tangential dashpot.
    Vec3 Fd{0.0, 0.0, 0.0};
    const double limit = m_.friction * Fn;
    if (dot(Fs, Fs) > limit * limit) {
        Fs = scale(Fs, limit / norm(Fs));
        out.sliding = true;
    } else {
        Fd = scale(ut, -cs);
    }
    sf[0] = Fs[0]; sf[1] = Fs[1]; sf[2] = Fs[2];

    // Stored elastic energy: the Hertz normal potential (integral of F_hertz over delta) and the
    // tangential spring's |F_s|^2 / (2 k_s) with the capped force and the current stiffness.
    out.elastic_energy = (8.0 / 15.0) * estar_ * sRd * delta * delta;
    if (ks > 0) out.elastic_energy += dot(Fs, Fs) / (2.0 * ks);

    // Loads on the particle, applied at the centre's projection onto the plane (lever h).
    const Vec3 arm = scale(n, -h);
    out.particle.force = add(scale(n, Fe), Fs);
    out.particle.dissipative_force = add(scale(n, Fn - Fe), Fd);
    out.particle.torque = cross(arm, Fs);
    out.particle.dissipative_torque = cross(arm, Fd);
    out.plane_force = neg(add(out.particle.force, out.particle.dissipative_force));
    return out;
}

}  // namespace tbbm
