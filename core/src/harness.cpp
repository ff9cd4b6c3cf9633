// The hosts' harness in C++: see include/tbbm/harness.hpp. Built with -ffp-contract=off (core
// Makefile): no fused multiply-add, so the results are those of the same expressions in NumPy and
// do not depend on the processor the library was built for.
#include "tbbm/harness.hpp"

#include <algorithm>
#include <cmath>

namespace tbbm {

namespace {
inline double sgn(double v) { return (v > 0) - (v < 0); }
}  // namespace

double nonViscousDamping(double load, double rate, double alpha) noexcept {
    return load * (1.0 - alpha * sgn(load * rate));
}

void leapfrogSphere(double x[3], double v[3], double w[3], double q[4], const double force[3], const double moment[3],
                    const double ext_force[3], const double ext_moment[3], double mass, double inertia, int blocked,
                    const double gravity[3], double alpha, double dt, StepPower& power) noexcept {
    const double im = 1.0 / mass, iI = 1.0 / inertia;
    double Fd[3], Md[3];
    // section 4: damping per component, the rate at mid-step of the undamped load
    for (int c = 0; c < 3; c++) {
        if (alpha > 0) {
            Fd[c] = nonViscousDamping(force[c], v[c] + 0.5 * dt * force[c] * im, alpha);
            Md[c] = nonViscousDamping(moment[c], w[c] + 0.5 * dt * moment[c] * iI, alpha);
        } else {
            Fd[c] = force[c];
            Md[c] = moment[c];
        }
    }
    // gravity after damping, blocked components keep their velocity; work and damping loss on v_mid
    double vn[3], wn[3];
    for (int c = 0; c < 3; c++) {
        const double freet = (blocked & (1 << c)) ? 0.0 : 1.0;
        const double freer = (blocked & (1 << (3 + c))) ? 0.0 : 1.0;
        const double a = (Fd[c] * im + gravity[c]) * freet;
        const double b = Md[c] * iI * freer;
        vn[c] = v[c] + a * dt;
        wn[c] = w[c] + b * dt;
        const double vm = 0.5 * (v[c] + vn[c]), wm = 0.5 * (w[c] + wn[c]);
        // a blocked component never feels its damped load: no loss there, also when it moves (a
        // node carried by a wall), as the reference counts it
        const double lost_f = (Fd[c] - force[c]) * freet, lost_m = (Md[c] - moment[c]) * freer;
        power.work += (ext_force[c] * vm + ext_moment[c] * wm + mass * gravity[c] * vm) * dt;
        power.dissipated -= (lost_f * vm + lost_m * wm) * dt;
        power.work_ahead += 0.5 * dt * (ext_force[c] * vn[c] + ext_moment[c] * wn[c] + mass * gravity[c] * vn[c]);
        power.dissipated_ahead -= 0.5 * dt * (lost_f * vn[c] + lost_m * wn[c]);
    }
    power.kinetic += kineticEnergyWholeStep(mass, inertia, v, vn, w, wn);
    for (int c = 0; c < 3; c++) {
        v[c] = vn[c];
        w[c] = wn[c];
        x[c] = x[c] + v[c] * dt;
    }
    if (!q) return;
    // q <- quat(|w| dt about w) q, normalised
    const double angle = std::sqrt(wn[0] * wn[0] + wn[1] * wn[1] + wn[2] * wn[2]) * dt;
    if (angle > 0) {
        double dv[3];
        const double s = std::sin(0.5 * angle), dw = std::cos(0.5 * angle);
        for (int c = 0; c < 3; c++) dv[c] = wn[c] * dt / angle * s;
        const double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
        double n0 = dw * q0 - (dv[0] * q1 + dv[1] * q2 + dv[2] * q3);
        double n1 = dw * q1 + q0 * dv[0] + (dv[1] * q3 - dv[2] * q2);
        double n2 = dw * q2 + q0 * dv[1] + (dv[2] * q1 - dv[0] * q3);
        double n3 = dw * q3 + q0 * dv[2] + (dv[0] * q2 - dv[1] * q1);
        const double nn = std::sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3);
        q[0] = n0 / nn;
        q[1] = n1 / nn;
        q[2] = n2 / nn;
        q[3] = n3 / nn;
    }
}

double kineticEnergy(double mass, double inertia, const double v[3], const double w[3]) noexcept {
    return 0.5 * (mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
}

double kineticEnergyWholeStep(double mass, double inertia, const double v_before[3], const double v_after[3],
                              const double w_before[3], const double w_after[3]) noexcept {
    double vm[3], wm[3];
    for (int c = 0; c < 3; c++) {
        vm[c] = 0.5 * (v_before[c] + v_after[c]);
        wm[c] = 0.5 * (w_before[c] + w_after[c]);
    }
    return kineticEnergy(mass, inertia, vm, wm);
}

double kineticEnergy(std::size_t n, const double* mass, const double* inertia, const double* v, const double* w) noexcept {
    double sum = 0.0;
    for (std::size_t k = 0; k < n; k++) sum += kineticEnergy(mass[k], inertia[k], v + 3 * k, w + 3 * k);
    return sum;
}

double leapfrogWork(std::size_t n, const double* load, const double* dx, const double* dv, double dt) noexcept {
    double work = 0.0;
    for (std::size_t k = 0; k < 3 * n; k++) work += load[k] * (dx[k] - 0.5 * dt * dv[k]);
    return work;
}

void UnbalancedForce::addParticle(const double force[3], double mass, const double gravity[3], int blocked) noexcept {
    bool any_free = false;
    double r2 = 0.0;
    for (int c = 0; c < 3; c++) {
        if (blocked & (1 << c)) continue;
        any_free = true;
        const double net = force[c] + mass * gravity[c];
        r2 += net * net;
    }
    if (any_free) {
        movable += 1.0;
        residual_sum += std::sqrt(r2);
    }
}

double UnbalancedForce::ratio() const noexcept {
    if (scale_count == 0 || movable == 0) return 0.0;
    return (residual_sum / movable) / std::max(scale_sum / scale_count, 1e-300);
}

void UnbalancedLoad::addParticle(const double force[3], const double moment[3], double mass, const double gravity[3],
                                 int blocked, double length) noexcept {
    if ((blocked & (kBlockedTranslation | kBlockedRotation)) == (kBlockedTranslation | kBlockedRotation)) return;
    double f2 = 0.0, m2 = 0.0;
    for (int c = 0; c < 3; c++) {
        if (!(blocked & (1 << c))) {
            const double net = force[c] + mass * gravity[c];
            f2 += net * net;
        }
        if (!(blocked & (8 << c))) m2 += moment[c] * moment[c];
    }
    movable += 1.0;
    residual_sum += std::sqrt(f2) + std::sqrt(m2) / length;
}

double UnbalancedLoad::ratio(double length) const noexcept {
    if (scale_count == 0 || movable == 0) return 0.0;
    return (residual_sum / movable) / std::max((scale_sum + moment_scale_sum / length) / scale_count, 1e-300);
}

}  // namespace tbbm
